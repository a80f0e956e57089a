// Live M8 transports on Boost.Asio, for the daemon's one loop: a TCP client for sensor:4141
// (docs/m8-wire.md "Transport") that reconnects by itself, and a UDP receiver for forwarded or
// UDP-capable feeds. Both frame the bytes (framer.hpp) and hand out whole packets with their
// host receive time; decoding stays with the caller. No logging: problems are returned or
// counted in the status structs. Everything runs on the caller's io_context thread.
#pragma once

// Boost 1.74 asio uses std::exchange without including <utility> under C++20.
#include <utility>

#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "hatch/enum_table.hpp"
#include "hatch/m8/device_info.hpp"
#include "hatch/m8/framer.hpp"

namespace hatch::m8 {

/// Host monotonic time in ns (the clock every firing is stamped on, docs/frames.md "Time").
int64_t HostMonotonicNs();

/// Called for each framed packet; the span is valid only during the call.
using PacketHandler = std::function<void(std::span<const uint8_t> packet, int64_t host_rx_ns)>;

/// Bytes/s and packets/s over windows of at least one second.
struct RateMeter {
    int64_t t0_ns = 0;
    uint64_t bytes0 = 0, packets0 = 0;
    double bytes_per_s = 0.0, packets_per_s = 0.0;

    void Update(int64_t now_ns, uint64_t bytes, uint64_t packets);
};

// ---------------------------------------------------------------- TCP

struct TcpClientConfig {
    std::string host = "127.0.0.1";  ///< the sensor's address or name
    uint16_t port = 4141;            ///< the sensor serves its stream on 4141
    int connect_timeout_ms = 2000;   ///< resolve + connect must finish within this
    int silence_timeout_ms = 1000;   ///< no byte for this long: drop and reconnect (~1000 pkt/s)
    int backoff_initial_ms = 100;    ///< first wait before reconnecting
    int backoff_max_ms = 5000;       ///< the wait doubles up to this
    int read_chunk_bytes = 65536;    ///< one read's buffer (allocated once)
    int receive_buffer_bytes = 0;    ///< SO_RCVBUF; 0 keeps the kernel default
};

enum class LinkState : uint8_t { kStopped, kConnecting, kConnected, kBackoff };
inline constexpr auto kLinkStateNames = std::to_array<EnumName<LinkState>>({
    {LinkState::kStopped, "stopped"},
    {LinkState::kConnecting, "connecting"},
    {LinkState::kConnected, "connected"},
    {LinkState::kBackoff, "backoff"},
});
constexpr const char* LinkStateName(LinkState s) {
    return NameOf(kLinkStateNames, s);
}

struct TcpClientStatus {
    LinkState state = LinkState::kStopped;
    uint64_t connects = 0;          ///< successful connections
    uint64_t connect_failures = 0;  ///< resolve/connect errors and connect timeouts
    uint64_t disconnects = 0;       ///< established connections lost (error, EOF or silence)
    uint64_t silence_timeouts = 0;  ///< of which: no data for silence_timeout_ms
    uint64_t bytes = 0;             ///< bytes received, all connections
    uint64_t packets = 0;           ///< packets handed to the handler
    int64_t last_rx_host_ns = 0;    ///< host time of the latest read, 0 before any
    double bytes_per_s = 0.0;       ///< over the last second or so (updated by the watchdog)
    double packets_per_s = 0.0;
    int last_error = 0;  ///< errno-style value of the latest failure, 0 if none
    FramerStats framer;  ///< framing rejects by reason, resyncs, truncated packets
};

/// Optional notice of link changes, so the caller can reset its decoder and loss tracker
/// (a reconnect is a gap the transport already counted).
using LinkHandler = std::function<void(LinkState state)>;

class TcpClient : public std::enable_shared_from_this<TcpClient> {
  public:
    /// @throw std::invalid_argument naming the field when a config value is out of range.
    static std::shared_ptr<TcpClient> Create(boost::asio::io_context& io,
                                             const TcpClientConfig& config,
                                             PacketHandler on_packet,
                                             LinkHandler on_link = {});
    ~TcpClient();

    /// Begin connecting (and keep reconnecting until Stop). Call on the io_context thread.
    void Start();
    /// Close and stop reconnecting. Pending handlers finish harmlessly.
    void Stop();

    TcpClientStatus status() const;

  private:
    struct Tag {};

  public:
    TcpClient(Tag,
              boost::asio::io_context& io,
              const TcpClientConfig& config,
              PacketHandler on_packet,
              LinkHandler on_link);

  private:
    void Connect();
    void OnConnected();
    void Read();
    void Watchdog();
    void Fail(const boost::system::error_code& ec, bool was_connected);
    void ScheduleReconnect();
    void SetState(LinkState s);

    TcpClientConfig config_;
    PacketHandler on_packet_;
    LinkHandler on_link_;
    boost::asio::ip::tcp::resolver resolver_;
    boost::asio::ip::tcp::socket socket_;
    boost::asio::steady_timer timer_;     // connect timeout, backoff
    boost::asio::steady_timer watchdog_;  // silence
    std::vector<uint8_t> buf_;
    StreamFramer framer_;
    TcpClientStatus status_;
    RateMeter rate_;
    uint64_t epoch_ = 0;  // bumps on every (re)connect attempt: stale handlers see a mismatch
    int backoff_ms_ = 0;
    bool running_ = false;
};

// ---------------------------------------------------------------- UDP

struct UdpReceiverConfig {
    std::string bind_address = "0.0.0.0";
    uint16_t port = 4141;
    int receive_buffer_bytes = 4 << 20;  ///< SO_RCVBUF wanted; the kernel may clamp it
};

/// What Open() got from the kernel; `rcvbuf_clamped` is the warning the caller should log.
struct UdpOpenStatus {
    uint16_t bound_port = 0;  ///< the actual port (useful with port 0)
    int requested_rcvbuf_bytes = 0;
    int actual_rcvbuf_bytes = 0;        ///< as read back (Linux reports twice what it grants)
    bool rcvbuf_clamped = false;        ///< actual < requested: raise net.core.rmem_max
    bool drop_counter_enabled = false;  ///< SO_RXQ_OVFL available
};

struct UdpReceiverStatus {
    uint64_t datagrams = 0;
    uint64_t packets = 0;       ///< accepted and handed to the handler
    uint64_t truncated = 0;     ///< datagrams longer than any packet (MSG_TRUNC)
    uint64_t kernel_drops = 0;  ///< SO_RXQ_OVFL: dropped by the kernel for lack of buffer
    uint64_t bytes = 0;
    double bytes_per_s = 0.0;  ///< updated as datagrams arrive (stale while silent)
    double packets_per_s = 0.0;
    int last_error = 0;
    FramerStats framer;  ///< wrong length and other rejects by reason
};

class UdpReceiver : public std::enable_shared_from_this<UdpReceiver> {
  public:
    /// @throw std::invalid_argument naming the field on a bad config value.
    static std::shared_ptr<UdpReceiver> Create(boost::asio::io_context& io,
                                               const UdpReceiverConfig& config,
                                               PacketHandler on_packet);
    ~UdpReceiver();

    /// Bind and set the socket options. @throw std::runtime_error naming bind_address/port
    /// when the socket cannot be bound.
    UdpOpenStatus Open();
    /// Start receiving (after Open). Call on the io_context thread.
    void Start();
    void Stop();

    UdpReceiverStatus status() const { return status_; }

  private:
    struct Tag {};

  public:
    UdpReceiver(Tag,
                boost::asio::io_context& io,
                const UdpReceiverConfig& config,
                PacketHandler on_packet);

  private:
    void Wait();
    void Drain();

    UdpReceiverConfig config_;
    PacketHandler on_packet_;
    boost::asio::ip::udp::socket socket_;
    std::vector<uint8_t> buf_;
    DatagramFramer framer_;
    UdpReceiverStatus status_;
    RateMeter rate_;
    bool running_ = false;
};

// ---------------------------------------------------------------- HTTP deviceInfo

struct DeviceInfoFetchConfig {
    std::string host = "127.0.0.1";
    uint16_t port = 7780;                    ///< the sensor's HTTP port
    int timeout_ms = 3000;                   ///< whole exchange: resolve, connect, request, reply
    std::size_t max_reply_bytes = 1u << 20;  ///< a longer reply is refused, not buffered
};

using DeviceInfoHandler = std::function<void(DeviceInfoResult result)>;

/// GET /PSIA/System/deviceInfo (HTTP/1.0, Connection: close), read to EOF, parse. The
/// handler runs exactly once on the io_context thread, with ok = false and the reason on any
/// failure (never throws on the network path).
void FetchDeviceInfo(boost::asio::io_context& io,
                     const DeviceInfoFetchConfig& config,
                     DeviceInfoHandler on_done);

}  // namespace hatch::m8
