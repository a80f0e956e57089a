// The PT poller: one thread that owns the libmodbus context, reads the register map at a fixed
// rate, stamps each sample on CLOCK_MONOTONIC, recovers from timeouts and link loss by itself,
// and sends queued writes between polls (drivers/pt/README.md "Rules the code keeps", "Timestamps
// and sample checks").
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "hatch/enum_table.hpp"
#include "hatch/pt/angle_track.hpp"
#include "hatch/pt/register_map.hpp"

namespace hatch::pt {

enum class LinkKind : std::uint8_t { kTcp, kRtu };
/// The words of the config key pt.link.
inline constexpr auto kLinkKindNames =
    std::to_array<EnumName<LinkKind>>({{LinkKind::kTcp, "tcp"}, {LinkKind::kRtu, "rtu"}});

struct TcpLinkConfig {
    std::string host = "127.0.0.1";  ///< name or address (resolved by libmodbus, IPv6 too)
    int port = 502;
};

struct RtuLinkConfig {
    std::string device = "/dev/ttyUSB0";
    int baud = 19200;
    char parity = 'N';  ///< 'N', 'E' or 'O'
    int data_bits = 8;
    int stop_bits = 1;
    bool rs485 = false;  ///< TIOCSRS485 direction control (fails with ENOTTY on a pty)
};

struct PollerConfig {
    LinkKind link = LinkKind::kTcp;
    TcpLinkConfig tcp;
    RtuLinkConfig rtu;
    int unit_id = 1;             ///< RTU 1..247; TCP 0..255 (gateways need the real id)
    double poll_rate_hz = 50.0;  ///< absolute-time pacing; a late poll catches up one slot at most
    std::int64_t response_timeout_ns = 100'000'000;  ///< covers the whole reply (byte timeout 0)
    std::uint32_t max_consecutive_timeouts = 3;      ///< then close and reconnect
    std::int64_t reconnect_min_ns = 50'000'000;      ///< first backoff
    std::int64_t reconnect_max_ns = 500'000'000;     ///< backoff cap (doubling)
    std::int64_t stale_after_ns = 200'000'000;       ///< no sample for this long: stale
    std::uint32_t frozen_polls = 10;  ///< raw angles unchanged this many polls while moving
    double slow_rtt_factor = 3.0;     ///< slow: RTT > factor × running median ...
    std::int64_t slow_rtt_floor_ns = 2'000'000;  ///< ... and above this floor
    /// RTU: a reply faster than this fraction of the wire time of request + response was
    /// already waiting in the buffer, so it answers an earlier request (the one-poll-behind
    /// cascade of drivers/pt/README.md "Rules the code keeps"): it is dropped and the line drained.
    /// A real line can never beat its wire time; the margin covers baud-rate tolerance. Set 0 on a
    /// pty whose peer does not emulate wire time.
    double rtu_min_rtt_fraction = 0.95;
    std::size_t command_queue_capacity = 16;
    std::size_t rtt_window = 1024;  ///< RTTs kept for the percentiles
};

enum class LinkState : std::uint8_t { kDisconnected, kConnected, kStale, kFrozen };
inline constexpr auto kLinkStateNames = std::to_array<EnumName<LinkState>>({
    {LinkState::kDisconnected, "disconnected"},
    {LinkState::kConnected, "connected"},
    {LinkState::kStale, "stale"},
    {LinkState::kFrozen, "frozen"},
});
constexpr std::string_view LinkStateName(LinkState s) {
    return NameOf(kLinkStateNames, s);
}

/// Counters for `status` (tools/hatchctl/README.md, docs/json-schema/).
struct PollerStats {
    LinkState state = LinkState::kDisconnected;
    std::uint64_t polls = 0;
    std::uint64_t samples = 0;
    std::uint64_t timeouts = 0;
    std::array<std::uint64_t, 12> exceptions{};  ///< by Modbus exception code 1..11; [0] other
    std::uint64_t protocol_errors = 0;       ///< bad CRC, bad data (TCP transaction id), bad slave
    std::uint64_t link_errors = 0;           ///< reset, broken pipe, EIO, ...
    std::uint64_t decode_errors = 0;         ///< a reply without pan and tilt, or a NaN float
    std::uint64_t stale_replies = 0;         ///< RTU replies too fast to be the answer (dropped)
    std::uint64_t late_replies_dropped = 0;  ///< replies flushed after a timeout
    std::uint64_t connects = 0;              ///< successful connects (the first one included)
    std::uint64_t connect_failures = 0;
    std::uint64_t overruns = 0;  ///< poll slots skipped because a poll ran late
    std::uint64_t slow_rtt = 0;
    std::uint64_t frozen_samples = 0;
    std::uint64_t writes_ok = 0;
    std::uint64_t writes_failed = 0;
    std::uint64_t commands_dropped = 0;  ///< queue full
    std::int64_t rtt_p50_ns = 0;
    std::int64_t rtt_p99_ns = 0;
    std::int64_t rtt_max_ns = 0;
    std::int64_t last_sample_ns = 0;  ///< CLOCK_MONOTONIC of the newest sample
    std::int64_t thread_cpu_ns = 0;   ///< CPU time of the poller thread
    int last_errno = 0;
    std::uint64_t reconnects() const { return connects > 0 ? connects - 1 : 0; }
};

/// A batch of writes for one command, sent between two polls as FC16 requests.
struct PtCommand {
    std::uint64_t id = 0;
    std::vector<RegisterWrite> writes;
    /// Motion is expected from now on (frozen detection without a moving bit); false clears it.
    bool expect_motion = false;
};

/// Called on the poller thread: keep it short (the daemon posts into its Asio loop).
using SampleCallback = std::function<void(const PtSample&, const PtReading&)>;
/// Called on the poller thread after a command was sent (ok) or failed (errno-like code).
using CommandCallback = std::function<void(std::uint64_t id, bool ok, int error)>;

/// One successful register read as it crossed the link (for `hatchd record`: what replay needs
/// to rebuild the very sample the poller made). Words of holding/input tables only.
struct ReadExchange {
    Table table = Table::kHolding;
    std::uint16_t start = 0;
    std::span<const std::uint16_t> words;  ///< valid during the call
    std::int64_t request_ns = 0;           ///< CLOCK_MONOTONIC before the request was sent
    std::int64_t response_ns = 0;          ///< and after the response was read
};
/// Called on the poller thread for every good read, before its sample is made.
using ExchangeCallback = std::function<void(const ReadExchange&)>;

std::int64_t MonotonicNowNs();

class Poller {
  public:
    /// @throw std::invalid_argument naming the field (rate, unit id, timeouts, RTU settings).
    Poller(RegisterMap map,
           PollerConfig config,
           SampleCallback on_sample,
           CommandCallback on_command = {});
    ~Poller();
    Poller(const Poller&) = delete;
    Poller& operator=(const Poller&) = delete;

    /// Optional; set before Start().
    void SetExchangeCallback(ExchangeCallback on_exchange);

    void Start();
    /// Prompt from any state: at most one response timeout (a blocked libmodbus call).
    void Stop();

    /// Thread-safe. False when the queue is full (counted).
    bool Submit(PtCommand command);
    /// Thread-safe snapshot.
    PollerStats Stats() const;
    /// The kernel thread id of the poller thread (for /proc/self/task/<tid>/stat), 0 before Start.
    int thread_id() const { return tid_.load(); }

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::thread thread_;
    std::atomic<int> tid_{0};
};

}  // namespace hatch::pt
