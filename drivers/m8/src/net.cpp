#include "hatch/m8/net.hpp"

#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace hatch::m8 {

namespace asio = boost::asio;
using asio::ip::tcp;
using asio::ip::udp;

int64_t HostMonotonicNs() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

namespace {

void RequirePositive(int v, const char* field) {
    if (v <= 0) {
        throw std::invalid_argument(std::string("m8 net: ") + field + " must be > 0, got " +
                                    std::to_string(v));
    }
}

}  // namespace

void RateMeter::Update(int64_t now_ns, uint64_t bytes, uint64_t packets) {
    if (t0_ns == 0) {
        t0_ns = now_ns;
        bytes0 = bytes;
        packets0 = packets;
        return;
    }
    const int64_t dt = now_ns - t0_ns;
    if (dt < 1'000'000'000) {
        return;
    }
    const double s = static_cast<double>(dt) * 1e-9;
    bytes_per_s = static_cast<double>(bytes - bytes0) / s;
    packets_per_s = static_cast<double>(packets - packets0) / s;
    t0_ns = now_ns;
    bytes0 = bytes;
    packets0 = packets;
}

// ---------------------------------------------------------------- TCP

std::shared_ptr<TcpClient> TcpClient::Create(asio::io_context& io,
                                             const TcpClientConfig& config,
                                             PacketHandler on_packet,
                                             LinkHandler on_link) {
    if (config.host.empty()) {
        throw std::invalid_argument("m8 net: host must not be empty");
    }
    if (config.port == 0) {
        throw std::invalid_argument("m8 net: port must be 1-65535");
    }
    RequirePositive(config.connect_timeout_ms, "connect_timeout_ms");
    RequirePositive(config.silence_timeout_ms, "silence_timeout_ms");
    RequirePositive(config.backoff_initial_ms, "backoff_initial_ms");
    if (config.backoff_max_ms < config.backoff_initial_ms) {
        throw std::invalid_argument("m8 net: backoff_max_ms must be >= backoff_initial_ms");
    }
    if (config.read_chunk_bytes < 1024 || config.read_chunk_bytes > (16 << 20)) {
        throw std::invalid_argument("m8 net: read_chunk_bytes must be in [1024, 16 MiB]");
    }
    if (config.receive_buffer_bytes < 0) {
        throw std::invalid_argument("m8 net: receive_buffer_bytes must be >= 0");
    }
    if (!on_packet) {
        throw std::invalid_argument("m8 net: a packet handler is required");
    }
    return std::make_shared<TcpClient>(Tag{}, io, config, std::move(on_packet), std::move(on_link));
}

TcpClient::TcpClient(Tag,
                     asio::io_context& io,
                     const TcpClientConfig& config,
                     PacketHandler on_packet,
                     LinkHandler on_link)
    : config_(config),
      on_packet_(std::move(on_packet)),
      on_link_(std::move(on_link)),
      resolver_(io),
      socket_(io),
      timer_(io),
      watchdog_(io),
      buf_(static_cast<std::size_t>(config.read_chunk_bytes)) {}

TcpClient::~TcpClient() {
    boost::system::error_code ignored;
    socket_.close(ignored);
}

TcpClientStatus TcpClient::status() const {
    TcpClientStatus s = status_;
    s.framer = framer_.stats();
    s.bytes_per_s = rate_.bytes_per_s;
    s.packets_per_s = rate_.packets_per_s;
    return s;
}

void TcpClient::SetState(LinkState s) {
    if (status_.state != s) {
        status_.state = s;
        if (on_link_) {
            on_link_(s);
        }
    }
}

void TcpClient::Start() {
    if (running_) {
        return;
    }
    running_ = true;
    backoff_ms_ = config_.backoff_initial_ms;
    Connect();
}

void TcpClient::Stop() {
    running_ = false;
    ++epoch_;
    boost::system::error_code ignored;
    resolver_.cancel();
    timer_.cancel();
    watchdog_.cancel();
    socket_.close(ignored);
    SetState(LinkState::kStopped);
}

void TcpClient::Connect() {
    const uint64_t epoch = ++epoch_;
    SetState(LinkState::kConnecting);
    auto self = shared_from_this();
    // One deadline covers resolve and connect; on expiry closing the socket aborts them.
    timer_.expires_after(std::chrono::milliseconds(config_.connect_timeout_ms));
    timer_.async_wait([this, self, epoch](const boost::system::error_code& ec) {
        if (ec || epoch != epoch_ || !running_) {
            return;
        }
        Fail(asio::error::timed_out, false);
    });
    resolver_.async_resolve(
        config_.host, std::to_string(config_.port),
        [this, self, epoch](const boost::system::error_code& ec, tcp::resolver::results_type res) {
            if (epoch != epoch_ || !running_) {
                return;
            }
            if (ec) {
                Fail(ec, false);
                return;
            }
            asio::async_connect(
                socket_, res,
                [this, self, epoch](const boost::system::error_code& cec, const tcp::endpoint&) {
                    if (epoch != epoch_ || !running_) {
                        return;
                    }
                    if (cec) {
                        Fail(cec, false);
                        return;
                    }
                    OnConnected();
                });
        });
}

void TcpClient::OnConnected() {
    timer_.cancel();
    boost::system::error_code ignored;
    socket_.set_option(asio::socket_base::keep_alive(true), ignored);
    if (config_.receive_buffer_bytes > 0) {
        socket_.set_option(asio::socket_base::receive_buffer_size(config_.receive_buffer_bytes),
                           ignored);
    }
    ++status_.connects;
    backoff_ms_ = config_.backoff_initial_ms;
    // A new connection starts at a packet boundary: drop any partial packet of the last.
    framer_.Reset();
    status_.last_rx_host_ns = HostMonotonicNs();
    SetState(LinkState::kConnected);
    Read();
    Watchdog();
}

void TcpClient::Read() {
    const uint64_t epoch = epoch_;
    auto self = shared_from_this();
    socket_.async_read_some(
        asio::buffer(buf_),
        [this, self, epoch](const boost::system::error_code& ec, std::size_t n) {
            if (epoch != epoch_ || !running_) {
                return;
            }
            if (ec) {
                Fail(ec, true);
                return;
            }
            const int64_t rx = HostMonotonicNs();
            status_.last_rx_host_ns = rx;
            status_.bytes += n;
            framer_.Feed(std::span<const uint8_t>(buf_.data(), n),
                         [this, rx, epoch](std::span<const uint8_t> packet) {
                             if (epoch != epoch_ || !running_) {
                                 return;  // stopped from inside the handler
                             }
                             ++status_.packets;
                             on_packet_(packet, rx);
                         });
            if (epoch == epoch_ && running_) {  // the handler may have stopped us
                Read();
            }
        });
}

void TcpClient::Watchdog() {
    const uint64_t epoch = epoch_;
    auto self = shared_from_this();
    // Check a few times per timeout rather than re-arming a timer on every read.
    const int tick_ms = std::max(1, std::min(config_.silence_timeout_ms / 4, 250));
    watchdog_.expires_after(std::chrono::milliseconds(tick_ms));
    watchdog_.async_wait([this, self, epoch](const boost::system::error_code& ec) {
        if (ec || epoch != epoch_ || !running_) {
            return;
        }
        const int64_t now = HostMonotonicNs();
        rate_.Update(now, status_.bytes, status_.packets);
        const int64_t silent_ns = now - status_.last_rx_host_ns;
        if (silent_ns > int64_t{config_.silence_timeout_ms} * 1'000'000) {
            ++status_.silence_timeouts;
            Fail(asio::error::timed_out, true);
            return;
        }
        Watchdog();
    });
}

void TcpClient::Fail(const boost::system::error_code& ec, bool was_connected) {
    status_.last_error = ec.value();
    if (was_connected) {
        ++status_.disconnects;
    } else {
        ++status_.connect_failures;
    }
    ++epoch_;  // everything pending on the old socket is now stale
    boost::system::error_code ignored;
    resolver_.cancel();
    watchdog_.cancel();
    socket_.close(ignored);
    framer_.Reset();
    ScheduleReconnect();
}

void TcpClient::ScheduleReconnect() {
    SetState(LinkState::kBackoff);
    const uint64_t epoch = epoch_;
    auto self = shared_from_this();
    timer_.expires_after(std::chrono::milliseconds(backoff_ms_));
    backoff_ms_ = std::min(backoff_ms_ * 2, config_.backoff_max_ms);
    timer_.async_wait([this, self, epoch](const boost::system::error_code& ec) {
        if (ec || epoch != epoch_ || !running_) {
            return;
        }
        Connect();
    });
}

// ---------------------------------------------------------------- UDP

std::shared_ptr<UdpReceiver> UdpReceiver::Create(asio::io_context& io,
                                                 const UdpReceiverConfig& config,
                                                 PacketHandler on_packet) {
    boost::system::error_code ec;
    asio::ip::make_address(config.bind_address, ec);
    if (ec) {
        throw std::invalid_argument("m8 net: bind_address '" + config.bind_address +
                                    "' is not an IP address");
    }
    if (config.receive_buffer_bytes < 0) {
        throw std::invalid_argument("m8 net: receive_buffer_bytes must be >= 0");
    }
    if (!on_packet) {
        throw std::invalid_argument("m8 net: a packet handler is required");
    }
    return std::make_shared<UdpReceiver>(Tag{}, io, config, std::move(on_packet));
}

UdpReceiver::UdpReceiver(Tag,
                         asio::io_context& io,
                         const UdpReceiverConfig& config,
                         PacketHandler on_packet)
    : config_(config),
      on_packet_(std::move(on_packet)),
      socket_(io),
      buf_(DatagramFramer::kDatagramBufferBytes) {}

UdpReceiver::~UdpReceiver() {
    boost::system::error_code ignored;
    socket_.close(ignored);
}

UdpOpenStatus UdpReceiver::Open() {
    UdpOpenStatus st;
    const udp::endpoint ep(asio::ip::make_address(config_.bind_address), config_.port);
    boost::system::error_code ec;
    socket_.open(ep.protocol(), ec);
    if (!ec) {
        socket_.set_option(asio::socket_base::reuse_address(true), ec);
    }
    if (!ec && config_.receive_buffer_bytes > 0) {
        // Set before bind so the buffer is in place when the first datagram lands.
        socket_.set_option(asio::socket_base::receive_buffer_size(config_.receive_buffer_bytes),
                           ec);
    }
    if (!ec) {
        socket_.bind(ep, ec);
    }
    if (ec) {
        throw std::runtime_error("m8 net: cannot bind UDP bind_address " + config_.bind_address +
                                 " port " + std::to_string(config_.port) + ": " + ec.message());
    }
    asio::socket_base::receive_buffer_size got;
    socket_.get_option(got, ec);
    st.requested_rcvbuf_bytes = config_.receive_buffer_bytes;
    st.actual_rcvbuf_bytes = ec ? 0 : got.value();
    st.rcvbuf_clamped =
        config_.receive_buffer_bytes > 0 && st.actual_rcvbuf_bytes < config_.receive_buffer_bytes;
    const int one = 1;
    st.drop_counter_enabled =
        ::setsockopt(socket_.native_handle(), SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof(one)) == 0;
    socket_.non_blocking(true, ec);
    st.bound_port = socket_.local_endpoint(ec).port();
    return st;
}

void UdpReceiver::Start() {
    if (running_ || !socket_.is_open()) {
        return;
    }
    running_ = true;
    Wait();
}

void UdpReceiver::Stop() {
    running_ = false;
    boost::system::error_code ignored;
    socket_.cancel(ignored);
    socket_.close(ignored);
}

void UdpReceiver::Wait() {
    auto self = shared_from_this();
    socket_.async_wait(udp::socket::wait_read, [this, self](const boost::system::error_code& ec) {
        if (ec || !running_) {
            return;
        }
        Drain();
        if (running_) {
            Wait();
        }
    });
}

void UdpReceiver::Drain() {
    // recvmsg directly: Asio does not expose the SO_RXQ_OVFL control message.
    for (int budget = 0; budget < 1024 && running_; ++budget) {
        iovec iov{buf_.data(), buf_.size()};
        alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(uint32_t))> ctrl{};
        msghdr msg{};
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = ctrl.data();
        msg.msg_controllen = ctrl.size();
        const ssize_t n = ::recvmsg(socket_.native_handle(), &msg, MSG_DONTWAIT);
        if (n < 0) {
            if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
                status_.last_error = errno;
            }
            return;
        }
        const int64_t rx = HostMonotonicNs();
        ++status_.datagrams;
        status_.bytes += static_cast<uint64_t>(n);
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
            if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL &&
                c->cmsg_len >= CMSG_LEN(sizeof(uint32_t))) {
                uint32_t drops = 0;
                std::memcpy(&drops, CMSG_DATA(c), sizeof(drops));
                // The kernel reports a running total since the socket was opened.
                status_.kernel_drops = std::max<uint64_t>(status_.kernel_drops, drops);
            }
        }
        if ((msg.msg_flags & MSG_TRUNC) != 0) {
            ++status_.truncated;
        }
        const std::span<const uint8_t> dgram(buf_.data(), static_cast<std::size_t>(n));
        if (framer_.Accept(dgram) == Reject::kNone) {
            ++status_.packets;
            on_packet_(dgram, rx);
        }
        status_.framer = framer_.stats();
        rate_.Update(rx, status_.bytes, status_.packets);
        status_.bytes_per_s = rate_.bytes_per_s;
        status_.packets_per_s = rate_.packets_per_s;
    }
}

// ---------------------------------------------------------------- HTTP deviceInfo

namespace {

struct Fetch : std::enable_shared_from_this<Fetch> {
    Fetch(asio::io_context& io, const DeviceInfoFetchConfig& c, DeviceInfoHandler h)
        : config(c), on_done(std::move(h)), resolver(io), socket(io), timer(io) {}

    void Finish(DeviceInfoResult r) {
        if (done) {
            return;
        }
        done = true;
        boost::system::error_code ignored;
        timer.cancel();
        resolver.cancel();
        socket.close(ignored);
        on_done(std::move(r));
    }
    void Fail(const std::string& what) {
        DeviceInfoResult r;
        r.error = "deviceInfo " + config.host + ":" + std::to_string(config.port) + ": " + what;
        Finish(std::move(r));
    }
    void ReadMore() {
        auto self = shared_from_this();
        socket.async_read_some(asio::buffer(chunk),
                               [self](const boost::system::error_code& ec, std::size_t n) {
                                   if (self->done) {
                                       return;
                                   }
                                   self->reply.append(self->chunk.data(), n);
                                   if (self->reply.size() > self->config.max_reply_bytes) {
                                       self->Fail("reply longer than max_reply_bytes");
                                   } else if (ec == asio::error::eof) {
                                       self->Finish(ParseDeviceInfoHttp(self->reply));
                                   } else if (ec) {
                                       self->Fail(ec.message());
                                   } else {
                                       self->ReadMore();
                                   }
                               });
    }

    DeviceInfoFetchConfig config;
    DeviceInfoHandler on_done;
    tcp::resolver resolver;
    tcp::socket socket;
    asio::steady_timer timer;
    std::string request;
    std::string reply;
    std::array<char, 4096> chunk{};
    bool done = false;
};

}  // namespace

void FetchDeviceInfo(asio::io_context& io,
                     const DeviceInfoFetchConfig& config,
                     DeviceInfoHandler on_done) {
    auto f = std::make_shared<Fetch>(io, config, std::move(on_done));
    f->request = "GET /PSIA/System/deviceInfo HTTP/1.0\r\nHost: " + config.host +
                 "\r\nConnection: close\r\n\r\n";
    f->timer.expires_after(std::chrono::milliseconds(std::max(1, config.timeout_ms)));
    f->timer.async_wait([f](const boost::system::error_code& ec) {
        if (!ec) {
            f->Fail("timed out");
        }
    });
    f->resolver.async_resolve(
        config.host, std::to_string(config.port),
        [f](const boost::system::error_code& ec, tcp::resolver::results_type res) {
            if (f->done) {
                return;
            }
            if (ec) {
                f->Fail(ec.message());
                return;
            }
            asio::async_connect(
                f->socket, res, [f](const boost::system::error_code& cec, const tcp::endpoint&) {
                    if (f->done) {
                        return;
                    }
                    if (cec) {
                        f->Fail(cec.message());
                        return;
                    }
                    asio::async_write(f->socket, asio::buffer(f->request),
                                      [f](const boost::system::error_code& wec, std::size_t) {
                                          if (f->done) {
                                              return;
                                          }
                                          if (wec) {
                                              f->Fail(wec.message());
                                              return;
                                          }
                                          f->ReadMore();
                                      });
                });
        });
}

}  // namespace hatch::m8
