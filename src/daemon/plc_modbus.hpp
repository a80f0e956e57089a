// hatchd's Modbus/TCP server for the crane's PLC (docs/plc.md): the register map of
// plc_registers.hpp, served with libmodbus on a thread of its own.
//
// libmodbus blocks and a context is not thread-safe (drivers/pt/README.md "Rules the code
// keeps"), while the data path has one loop. So the daemon's loop never calls libmodbus: it
// hands a whole register image across (Publish: a mutex-protected copy), and the server thread
// hands control writes back (the callback, which posts into the loop). The server thread copies
// the newest image into its mapping between requests, never during one, so a request reading
// the whole result block sees one cycle's values, never half of two.
//
// The thread reads requests itself (non-blocking, framed by their MBAP length) and gives only
// complete frames to modbus_reply: a client that sends half a frame, or nothing, cannot hold
// up the others. Every malformed or refused request gets a Modbus exception or closes its own
// connection, counted; nothing a client sends stops the server.
#pragma once

#include "plc_registers.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

namespace hatch::daemon {

struct PlcModbusConfig {
    bool enabled = false;
    std::string bind = "127.0.0.1";  ///< an IP literal; loopback unless exposed on purpose
    uint16_t port = 1502;            ///< 502 needs CAP_NET_BIND_SERVICE (docs/plc.md)
    uint16_t unit_id = 1;            ///< requests for another unit get exception 0x0B
    plc::WordOrder word_order = plc::WordOrder::kBig;  ///< of every 32-bit value (ABCD / CDAB)
    bool allow_control = false;    ///< false: writes to the control block get exception 0x01
    int max_clients = 8;           ///< more connections are closed at once
    double idle_timeout_s = 60.0;  ///< a client silent this long is closed
    /// A request begun must be complete within this (a slow sender is closed, not waited for).
    double frame_timeout_s = 1.0;

    /// @throw std::invalid_argument naming plc.modbus.* for a value out of range.
    void Validate() const {
        if (unit_id < 1 || unit_id > 255) {
            throw std::invalid_argument("plc.modbus.unit_id: must be in [1, 255]");
        }
        if (max_clients < 1 || max_clients > 64) {
            throw std::invalid_argument("plc.modbus.max_clients: must be in [1, 64]");
        }
        if (!(idle_timeout_s > 0.0 && idle_timeout_s <= 86400.0)) {
            throw std::invalid_argument("plc.modbus.idle_timeout_s: must be in (0, 86400]");
        }
        if (!(frame_timeout_s > 0.0 && frame_timeout_s <= 60.0)) {
            throw std::invalid_argument("plc.modbus.frame_timeout_s: must be in (0, 60]");
        }
    }
};

/// A control write that changed the command sequence: what the PLC asks, from the server
/// thread (the daemon posts it into its loop and answers with EncodeCommandDone).
struct PlcCommand {
    uint16_t seq = 0;
    uint16_t word = 0;
};
using PlcCommandHandler = std::function<void(const PlcCommand&)>;

struct PlcModbusStats {
    uint64_t accepted = 0;
    uint64_t connected = 0;
    uint64_t refused = 0;  ///< over max_clients
    uint64_t requests = 0;
    uint64_t replies = 0;
    uint64_t exceptions = 0;  ///< exception replies, all codes
    uint64_t exception_by_code[12] = {};
    uint64_t wrong_unit = 0;
    uint64_t writes_refused = 0;  ///< control disabled, or a read-only address
    uint64_t commands = 0;
    uint64_t bad_frames = 0;  ///< a protocol id other than 0 or an impossible length: closed
    uint64_t timeouts = 0;    ///< idle or frame timeouts: closed
    uint64_t send_failures = 0;
    uint64_t images = 0;  ///< images published by the daemon
};

class PlcModbusServer {
  public:
    /// Binds and listens (port 0: an ephemeral one, see port()). @throw std::invalid_argument
    /// for a bad config, std::runtime_error when the socket cannot be bound.
    PlcModbusServer(const PlcModbusConfig& config, PlcCommandHandler on_command);
    ~PlcModbusServer();
    PlcModbusServer(const PlcModbusServer&) = delete;
    PlcModbusServer& operator=(const PlcModbusServer&) = delete;

    /// Starts the server thread. Idempotent.
    void Start();
    /// Stops and joins it (within one poll period). Idempotent.
    void Stop();

    /// Any thread: the registers every request from now on reads (but the PLC's own two
    /// control registers, which only the PLC writes).
    void Publish(const plc::RegisterImage& image);

    uint16_t port() const;
    PlcModbusStats stats() const;
    nlohmann::json StatsJson() const;

    struct Impl;

  private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace hatch::daemon
