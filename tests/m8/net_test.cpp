// Live transport tests on loopback with ephemeral ports: a fake M8 (started and stopped by the
// test, on its own thread) streams, drops the connection mid-packet, stalls and comes back; the
// TCP client reconnects and loses exactly what was lost. UDP: framing, wrong lengths, the
// SO_RCVBUF read-back and SO_RXQ_OVFL drop counting. No sleeps as synchronisation: the tests
// wait on conditions with generous deadlines.
#include "hatch/m8/net.hpp"

#include "../core/enum_table_check.hpp"

#include <gtest/gtest.h>
#include <poll.h>

#include <atomic>
#include <condition_variable>
#include <future>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include "hatch/m8/encoder.hpp"
#include "test_packets.hpp"

namespace hatch::m8 {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;
using asio::ip::udp;
using Bytes = std::vector<uint8_t>;
using namespace std::chrono_literals;

std::vector<Bytes> MakePackets(int n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::vector<Bytes> out;
    for (int i = 0; i < n; ++i) {
        out.push_back(testing::Encode(
            testing::RandomSpec(rng, i % 4 == 3 ? kTypeM8Reduced : kTypeM8Full, 5, 0)));
    }
    return out;
}

// Runs an io_context on a thread; Call() runs a function on it and waits for the result.
class IoThread {
  public:
    IoThread() : guard_(asio::make_work_guard(io_)), thread_([this] { io_.run(); }) {}
    // Returns once every handler has run: the objects under test must be stopped first
    // (StopOnExit below), so nothing is left holding the io_context when it goes.
    ~IoThread() {
        guard_.reset();
        thread_.join();
    }
    asio::io_context& io() { return io_; }
    template <class F>
    auto Call(F f) -> decltype(f()) {
        std::packaged_task<decltype(f())()> task(std::move(f));
        auto fut = task.get_future();
        asio::post(io_, [&task] { task(); });
        return fut.get();
    }

  private:
    asio::io_context io_;
    asio::executor_work_guard<asio::io_context::executor_type> guard_;
    std::thread thread_;
};

// Stops a transport on its io thread when the test leaves, pass or fail.
template <class T>
struct StopOnExit {
    IoThread& io;
    std::shared_ptr<T>& obj;
    ~StopOnExit() {
        io.Call([this] { obj->Stop(); });
    }
};

// Packets seen by a handler, with a condition to wait on.
struct Sink {
    std::mutex m;
    std::condition_variable cv;
    std::vector<Bytes> packets;
    void Add(std::span<const uint8_t> p) {
        std::lock_guard lock(m);
        packets.emplace_back(p.begin(), p.end());
        cv.notify_all();
    }
    bool WaitFor(std::size_t n, std::chrono::milliseconds timeout) {
        std::unique_lock lock(m);
        return cv.wait_for(lock, timeout, [&] { return packets.size() >= n; });
    }
    std::vector<Bytes> Snapshot() {
        std::lock_guard lock(m);
        return packets;
    }
};

// A fake sensor: accepts one connection per script, runs the script on it, closes it. All
// blocking waits poll a stop flag, so the test can always end it.
class FakeSensor {
  public:
    using Script = std::function<void(FakeSensor&, tcp::socket&)>;

    explicit FakeSensor(std::vector<Script> scripts)
        : acceptor_(io_, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)),
          scripts_(std::move(scripts)),
          thread_([this] { Run(); }) {}
    ~FakeSensor() {
        stop_ = true;
        thread_.join();
    }
    uint16_t port() const { return acceptor_.local_endpoint().port(); }
    int accepted() const { return accepted_; }

    // Writes `data` in chunks of 1..max_chunk bytes (seeded), as TCP may deliver them.
    void WriteChunked(tcp::socket& s, const Bytes& data, std::size_t max_chunk = 1500) {
        std::uniform_int_distribution<std::size_t> len(1, max_chunk);
        std::size_t pos = 0;
        while (pos < data.size() && !stop_) {
            const std::size_t n = std::min(len(rng_), data.size() - pos);
            asio::write(s, asio::buffer(data.data() + pos, n));
            pos += n;
        }
    }
    // Waits (sending nothing: a stall) until the peer closes or the test stops us.
    void WaitForPeerClose(tcp::socket& s) {
        std::array<uint8_t, 64> b{};
        while (!stop_) {
            if (!Readable(s.native_handle()))
                continue;
            boost::system::error_code ec;
            s.read_some(asio::buffer(b), ec);
            if (ec)
                return;
        }
    }

  private:
    bool Readable(int fd) {
        pollfd p{fd, POLLIN, 0};
        return ::poll(&p, 1, 50) > 0;
    }
    void Run() {
        for (auto& script : scripts_) {
            while (!stop_ && !Readable(acceptor_.native_handle())) {
            }
            if (stop_)
                return;
            tcp::socket s(io_);
            acceptor_.accept(s);
            ++accepted_;
            try {
                script(*this, s);
            } catch (const std::exception&) {
                // the client went away mid-write: that ends this connection's script
            }
            boost::system::error_code ec;
            s.close(ec);
        }
    }

    asio::io_context io_;
    tcp::acceptor acceptor_;
    std::vector<Script> scripts_;
    std::mt19937 rng_{99};
    std::atomic<bool> stop_{false};
    std::atomic<int> accepted_{0};
    std::thread thread_;
};

TEST(M8Net, TcpClientReconnectsAndLosesOnlyWhatWasLost) {
    const auto pk = MakePackets(30, 1);
    FakeSensor sensor({
        // 1: ten packets, then half of packet 10, then the connection drops.
        [&](FakeSensor& f, tcp::socket& s) {
            for (int i = 0; i < 10; ++i)
                f.WriteChunked(s, pk[static_cast<std::size_t>(i)]);
            f.WriteChunked(s, Bytes(pk[10].begin(), pk[10].begin() + 3000));
        },
        // 2: nine packets, then a stall until the client's silence timeout closes it.
        [&](FakeSensor& f, tcp::socket& s) {
            for (int i = 11; i < 20; ++i)
                f.WriteChunked(s, pk[static_cast<std::size_t>(i)]);
            f.WriteChunked(s, Bytes(pk[20].begin(), pk[20].begin() + 10));  // mid-header
            f.WaitForPeerClose(s);
        },
        // 3: back again with the rest.
        [&](FakeSensor& f, tcp::socket& s) {
            for (int i = 20; i < 30; ++i)
                f.WriteChunked(s, pk[static_cast<std::size_t>(i)]);
            f.WaitForPeerClose(s);
        },
    });
    Sink sink;
    std::vector<LinkState> links;
    IoThread io;
    TcpClientConfig cfg;
    cfg.port = sensor.port();
    cfg.silence_timeout_ms = 300;
    cfg.backoff_initial_ms = 20;
    cfg.backoff_max_ms = 100;
    auto client = TcpClient::Create(
        io.io(), cfg, [&](std::span<const uint8_t> p, int64_t) { sink.Add(p); },
        [&](LinkState s) { links.push_back(s); });
    StopOnExit<TcpClient> stop{io, client};
    io.Call([&] { client->Start(); });
    ASSERT_TRUE(sink.WaitFor(29, 20s)) << sink.Snapshot().size();

    std::vector<Bytes> want(pk.begin(), pk.begin() + 10);
    want.insert(want.end(), pk.begin() + 11, pk.end());
    EXPECT_EQ(sink.Snapshot(), want);
    const TcpClientStatus st = io.Call([&] { return client->status(); });
    EXPECT_EQ(st.state, LinkState::kConnected);
    EXPECT_EQ(st.connects, 3u);
    EXPECT_EQ(st.disconnects, 2u);
    EXPECT_EQ(st.silence_timeouts, 1u);
    EXPECT_EQ(st.packets, 29u);
    EXPECT_EQ(st.framer.rejects[Reject::kTruncatedByGap], 2u);  // half packet 10, header of 20
    EXPECT_EQ(st.framer.rejects[Reject::kGarbage], 0u);
    io.Call([&] { client->Stop(); });  // StopOnExit calls it again: harmless
    const auto seen = io.Call([&] { return links; });
    ASSERT_GE(seen.size(), 3u);
    EXPECT_EQ(seen.front(), LinkState::kConnecting);
    EXPECT_EQ(seen.back(), LinkState::kStopped);
}

TEST(M8Net, TcpConnectFailuresBackOff) {
    uint16_t port = 0;
    {
        asio::io_context tmp;
        tcp::acceptor a(tmp, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
        port = a.local_endpoint().port();
    }  // closed: connecting is refused
    IoThread io;
    TcpClientConfig cfg;
    cfg.port = port;
    cfg.backoff_initial_ms = 10;
    cfg.backoff_max_ms = 40;
    std::mutex m;
    std::condition_variable cv;
    int backoffs = 0;
    auto client = TcpClient::Create(
        io.io(), cfg, [](std::span<const uint8_t>, int64_t) {},
        [&](LinkState s) {
            if (s == LinkState::kBackoff) {
                std::lock_guard lock(m);
                ++backoffs;
                cv.notify_all();
            }
        });
    StopOnExit<TcpClient> stop{io, client};
    io.Call([&] { client->Start(); });
    {
        std::unique_lock lock(m);
        ASSERT_TRUE(cv.wait_for(lock, 10s, [&] { return backoffs >= 4; }));
    }
    const auto st = io.Call([&] { return client->status(); });
    EXPECT_GE(st.connect_failures, 4u);
    EXPECT_EQ(st.connects, 0u);
    EXPECT_EQ(st.packets, 0u);
    EXPECT_NE(st.last_error, 0);
}

TEST(M8Net, RateMeterOverOneSecondWindows) {
    RateMeter r;
    r.Update(1'000'000'000, 100, 1);  // first call only sets the origin
    EXPECT_EQ(r.bytes_per_s, 0.0);
    r.Update(1'500'000'000, 600, 5);  // under a second: not yet
    EXPECT_EQ(r.bytes_per_s, 0.0);
    r.Update(3'000'000'000, 2100, 21);
    EXPECT_DOUBLE_EQ(r.bytes_per_s, 1000.0);
    EXPECT_DOUBLE_EQ(r.packets_per_s, 10.0);
}

TEST(M8Net, FetchDeviceInfoFromFakeHttpServer) {
    const std::string body =
        "<DeviceInfo><model>M8</model><calibration><lasers number=\"8\">"
        "<laser id=\"0\"><v>-0.3</v></laser><laser id=\"1\"><v>-0.25</v></laser>"
        "<laser id=\"2\"><v>-0.2</v></laser><laser id=\"3\"><v>-0.15</v></laser>"
        "<laser id=\"4\"><v>-0.1</v></laser><laser id=\"5\"><v>-0.05</v></laser>"
        "<laser id=\"6\"><v>0</v></laser><laser id=\"7\"><v>0.05</v></laser>"
        "</lasers></calibration></DeviceInfo>";
    std::string request;
    FakeSensor http({[&](FakeSensor&, tcp::socket& s) {
        // Read the request up to its blank line, answer, close (HTTP/1.0).
        asio::streambuf in;
        asio::read_until(s, in, "\r\n\r\n");
        request.assign(asio::buffers_begin(in.data()), asio::buffers_end(in.data()));
        const std::string reply = "HTTP/1.0 200 OK\r\nContent-Type: text/xml\r\n\r\n" + body;
        asio::write(s, asio::buffer(reply));
    }});
    IoThread io;
    DeviceInfoFetchConfig cfg;
    cfg.port = http.port();
    std::promise<DeviceInfoResult> done;
    io.Call([&] { FetchDeviceInfo(io.io(), cfg, [&](DeviceInfoResult r) { done.set_value(r); }); });
    auto fut = done.get_future();
    ASSERT_EQ(fut.wait_for(10s), std::future_status::ready);
    const DeviceInfoResult r = fut.get();
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.info.model, "M8");
    ASSERT_TRUE(r.info.vertical_angles_rad.has_value());
    EXPECT_DOUBLE_EQ((*r.info.vertical_angles_rad)[7], 0.05);
    EXPECT_EQ(request.rfind("GET /PSIA/System/deviceInfo HTTP/1.0\r\n", 0), 0u);
}

TEST(M8Net, FetchDeviceInfoRefusedReportsError) {
    uint16_t port = 0;
    {
        asio::io_context tmp;
        tcp::acceptor a(tmp, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
        port = a.local_endpoint().port();
    }
    IoThread io;
    DeviceInfoFetchConfig cfg;
    cfg.port = port;
    std::promise<DeviceInfoResult> done;
    io.Call([&] { FetchDeviceInfo(io.io(), cfg, [&](DeviceInfoResult r) { done.set_value(r); }); });
    auto fut = done.get_future();
    ASSERT_EQ(fut.wait_for(10s), std::future_status::ready);
    const DeviceInfoResult r = fut.get();
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("deviceInfo 127.0.0.1"), std::string::npos) << r.error;
}

TEST(M8Net, TcpConfigValidated) {
    asio::io_context io;
    TcpClientConfig cfg;
    cfg.silence_timeout_ms = 0;
    auto h = [](std::span<const uint8_t>, int64_t) {};
    EXPECT_THROW(TcpClient::Create(io, cfg, h), std::invalid_argument);
    cfg = {};
    cfg.host = "";
    EXPECT_THROW(TcpClient::Create(io, cfg, h), std::invalid_argument);
    cfg = {};
    EXPECT_THROW(TcpClient::Create(io, cfg, nullptr), std::invalid_argument);
}

TEST(M8Net, UdpReceivesPacketsAndCountsWrongLengths) {
    const auto pk = MakePackets(5, 2);
    IoThread io;
    Sink sink;
    UdpReceiverConfig cfg;
    cfg.bind_address = "127.0.0.1";
    cfg.port = 0;
    cfg.receive_buffer_bytes = 1 << 20;
    auto rx = UdpReceiver::Create(io.io(), cfg, [&](std::span<const uint8_t> p, int64_t t) {
        EXPECT_GT(t, 0);
        sink.Add(p);
    });
    StopOnExit<UdpReceiver> stop{io, rx};
    const UdpOpenStatus open = io.Call([&] { return rx->Open(); });
    ASSERT_NE(open.bound_port, 0);
    EXPECT_GT(open.actual_rcvbuf_bytes, 0);
    EXPECT_EQ(open.rcvbuf_clamped, open.actual_rcvbuf_bytes < cfg.receive_buffer_bytes);
    EXPECT_TRUE(open.drop_counter_enabled);
    io.Call([&] { rx->Start(); });

    asio::io_context tx_io;
    udp::socket tx(tx_io, udp::endpoint(udp::v4(), 0));
    const udp::endpoint to(asio::ip::make_address("127.0.0.1"), open.bound_port);
    Bytes longer = pk[0];
    longer.push_back(0);
    tx.send_to(asio::buffer(longer), to);                          // one byte too long
    tx.send_to(asio::buffer(pk[1].data(), pk[1].size() - 7), to);  // short
    for (const auto& p : pk)
        tx.send_to(asio::buffer(p), to);
    ASSERT_TRUE(sink.WaitFor(5, 10s));
    EXPECT_EQ(sink.Snapshot(), pk);
    const auto st = io.Call([&] { return rx->status(); });
    EXPECT_EQ(st.datagrams, 7u);
    EXPECT_EQ(st.packets, 5u);
    EXPECT_EQ(st.framer.rejects[Reject::kLengthMismatch], 2u);
    EXPECT_EQ(st.kernel_drops, 0u);
}

TEST(M8Net, UdpKernelDropsCounted) {
    const auto pk = MakePackets(1, 3);
    IoThread io;
    std::atomic<int> received{0};
    std::mutex m;
    std::condition_variable cv;
    UdpReceiverConfig cfg;
    cfg.bind_address = "127.0.0.1";
    cfg.port = 0;
    cfg.receive_buffer_bytes = 4096;  // tiny: a burst overflows it
    auto rx = UdpReceiver::Create(io.io(), cfg, [&](std::span<const uint8_t>, int64_t) {
        std::lock_guard lock(m);
        ++received;
        cv.notify_all();
    });
    StopOnExit<UdpReceiver> stop{io, rx};
    const UdpOpenStatus open = io.Call([&] { return rx->Open(); });
    ASSERT_TRUE(open.drop_counter_enabled);
    asio::io_context tx_io;
    udp::socket tx(tx_io, udp::endpoint(udp::v4(), 0));
    const udp::endpoint to(asio::ip::make_address("127.0.0.1"), open.bound_port);
    const int burst = 200;
    for (int i = 0; i < burst; ++i)
        tx.send_to(asio::buffer(pk[0]), to);  // nobody reads yet
    io.Call([&] { rx->Start(); });
    // Send markers until the counts balance: a datagram that arrives after the overflow
    // carries the kernel's drop total (SO_RXQ_OVFL), so received + dropped = sent.
    int sent = burst;
    UdpReceiverStatus st;
    for (int attempt = 0; attempt < 50; ++attempt) {
        const int before = received.load();
        tx.send_to(asio::buffer(pk[0]), to);
        ++sent;
        {
            std::unique_lock lock(m);
            cv.wait_for(lock, 200ms, [&] { return received.load() > before; });
        }
        st = io.Call([&] { return rx->status(); });
        if (st.datagrams + st.kernel_drops == static_cast<uint64_t>(sent))
            break;
    }
    EXPECT_GT(st.kernel_drops, 0u);
    EXPECT_EQ(st.datagrams + st.kernel_drops, static_cast<uint64_t>(sent));
}

TEST(M8Net, LinkStateTableIsComplete) {
    test::ExpectCompleteTable(kLinkStateNames, 4);  // kStopped..kBackoff, by hand
    EXPECT_STREQ(LinkStateName(LinkState::kBackoff), "backoff");
}

}  // namespace
}  // namespace hatch::m8
