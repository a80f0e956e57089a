// Modbus/TCP in captures: MBAP framing of each direction's reassembled
// byte stream, and request/response matching by transaction id and unit id (Modbus Messaging
// on TCP/IP Implementation Guide v1.0b, §3.1.3; Modbus Application Protocol v1.1b3 §6).
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "hatch/capture/handoff.hpp"

namespace hatch::capture {

struct ModbusMatchConfig {
    uint32_t max_pending = 256;  ///< requests awaiting a response, per connection
    int64_t request_timeout_ns =
        5'000'000'000;  ///< an unanswered request is then counted unmatched
};

struct ModbusStats {
    uint64_t requests = 0;
    uint64_t responses = 0;
    uint64_t exchanges = 0;  ///< handed over (exceptions included)
    uint64_t exceptions = 0;
    uint64_t unmatched_requests = 0;    ///< no response within the timeout, or superseded
    uint64_t unmatched_responses = 0;   ///< no pending request with that transaction and unit id
    uint64_t malformed = 0;             ///< bad MBAP header, PDU length, byte count or echo
    uint64_t unsupported_function = 0;  ///< function codes other than 3, 4, 6, 16
    uint64_t resyncs = 0;               ///< partial frames dropped at a stream hole
};

/// Splits one direction's byte stream into Modbus/TCP ADUs. MBAP has no signature, so after a
/// hole or a bad header it waits for the next segment boundary (clients send one ADU per
/// segment) rather than guessing inside the bytes.
class MbapFramer {
  public:
    /// (time of the ADU's last segment, transaction id, unit id, PDU: function code + data)
    using AduSink = std::function<void(int64_t, uint16_t, uint8_t, std::span<const uint8_t>)>;

    explicit MbapFramer(ModbusStats* stats) : stats_(stats) {}

    /// Bytes of one segment in stream order.
    void Add(int64_t time_ns, std::span<const uint8_t> bytes, const AduSink& sink);
    /// The stream lost bytes: a partial ADU is dropped.
    void Hole();

  private:
    ModbusStats* stats_;
    std::vector<uint8_t> buffer_;
};

/// Matches the requests and responses of one Modbus/TCP connection.
class ModbusMatcher {
  public:
    using ExchangeSink = std::function<void(const ModbusExchange&)>;

    ModbusMatcher(const ModbusMatchConfig& config, ModbusStats* stats);

    void OnRequest(int64_t time_ns, uint16_t tid, uint8_t unit, std::span<const uint8_t> pdu);
    void OnResponse(int64_t time_ns,
                    uint16_t tid,
                    uint8_t unit,
                    std::span<const uint8_t> pdu,
                    const ExchangeSink& sink);
    /// Counts requests unanswered for longer than the timeout; call with the capture clock.
    void Expire(int64_t now_ns);
    /// End of capture: every pending request is unmatched.
    void Finish();

    size_t pending() const { return pending_.size(); }

  private:
    struct Pending {
        uint16_t tid;
        uint8_t unit;
        uint8_t function_code;
        uint16_t start_address;
        uint16_t quantity;
        int64_t time_ns;
        std::vector<uint16_t> values;  ///< FC06/FC16 written words
    };

    ModbusMatchConfig cfg_;
    ModbusStats* stats_;
    std::vector<Pending> pending_;
};

}  // namespace hatch::capture
