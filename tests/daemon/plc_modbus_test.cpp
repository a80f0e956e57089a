// The PLC's Modbus/TCP server (plc_modbus) serving the register block, against real
// clients on loopback: pymodbus (tests/daemon/plc_client.py, its own decoder of docs/plc.md's
// map) and mbpoll, as a PLC programmer would try them. The server runs in this process; every
// client is a child process or a socket of the test, with bounded counts and timeouts.
#include "plc_modbus.hpp"
#include "plc_registers.hpp"

#include "plc_sample_cycle.hpp"
#include "shell.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace hatch::daemon {
namespace {

using ::hatch::test::SampleCycle;
using nlohmann::json;
namespace p = plc;

const std::string kClient = std::string(HATCH_SOURCE_DIR) + "/tests/daemon/plc_client.py";

std::pair<std::string, int> Shell(const std::string& cmd) {
    return ::hatch::test::Shell(cmd, ::hatch::test::Stderr::kDropped);
}
using ::hatch::test::HavePymodbus;

bool HaveMbpoll() {
    return Shell("command -v mbpoll").second == 0;
}

json Python(const std::string& args) {
    const auto [out, code] = Shell("/usr/bin/python3 " + kClient + " " + args);
    EXPECT_EQ(code, 0) << args << "\n" << out;
    json j = json::parse(out, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << out;
    return j;
}

// ---------------------------------------------------------------- the server

class PlcServer : public ::testing::Test {
  protected:
    void Open(bool allow_control, uint16_t unit = 1) {
        PlcModbusConfig c;
        c.port = 0;
        c.unit_id = unit;
        c.allow_control = allow_control;
        c.max_clients = 4;
        c.frame_timeout_s = 0.3;
        server_ = std::make_unique<PlcModbusServer>(c, [this](const PlcCommand& cmd) {
            const std::lock_guard<std::mutex> lock(mu_);
            commands_.push_back(cmd);
            cv_.notify_all();
        });
        server_->Start();
    }
    std::string Port() const { return std::to_string(server_->port()); }

    std::unique_ptr<PlcModbusServer> server_;
    std::mutex mu_;
    std::condition_variable cv_;
    std::vector<PlcCommand> commands_;
};

TEST_F(PlcServer, PymodbusAndMbpollReadWhatWasPublished) {
    if (!HavePymodbus() || !HaveMbpoll()) {
        GTEST_SKIP() << "python3-pymodbus or mbpoll is not installed (tools/install-deps.sh)";
    }
    Open(false);
    p::RegisterImage img;
    p::EncodeCycle(SampleCycle(42, true), 77, p::WordOrder::kBig, img);
    p::EncodeHeader({5, p::kRunning | p::kM8Ok, 2, 77, 12}, p::WordOrder::kBig, img);
    server_->Publish(img);
    const json r = Python("read --port " + Port());
    EXPECT_EQ(r["header"]["version"], p::kMapVersion);
    EXPECT_EQ(r["header"]["heartbeat"], 5);
    EXPECT_EQ(r["header"]["run_id"], 77);
    EXPECT_EQ(r["header"]["seq"], 42);
    EXPECT_EQ(r["int"]["seq"], 42);
    EXPECT_EQ(r["int"]["corners_w_mm"][0], json({90000, 195000}));
    EXPECT_EQ(r["int"]["corners_p_mm"][1], json({10000, -5000}));
    EXPECT_EQ(r["int"]["walls"]["y_min"], "inferred");
    EXPECT_NEAR(r["float"]["corners_w_m"][2][1].get<double>(), 205.0, 1e-4);
    EXPECT_NEAR(r["float"]["yaw_deg"].get<double>(), -1.25, 1e-6);
    // mbpoll (its own libmodbus client): the seq as one big-endian int32 at 18.
    const auto [out, code] =
        Shell("mbpoll -m tcp -p " + Port() + " -a 1 -0 -r 18 -c 1 -t 4:int -B -1 127.0.0.1");
    EXPECT_EQ(code, 0) << out;
    EXPECT_NE(out.find("[18]: \t42"), std::string::npos) << out;
    // The same image in little word order, as the config's other choice gives it.
    p::RegisterImage little;
    p::EncodeCycle(SampleCycle(43, true), 77, p::WordOrder::kLittle, little);
    server_->Publish(little);
    const json rl = Python("read --port " + Port() + " --order little");
    EXPECT_EQ(rl["int"]["seq"], 43);
    EXPECT_EQ(rl["int"]["corners_w_mm"][0], json({90000, 195000}));
    const auto [lo, lcode] =
        Shell("mbpoll -m tcp -p " + Port() + " -a 1 -0 -r 136 -c 1 -t 4:float -1 127.0.0.1");
    EXPECT_EQ(lcode, 0) << lo;
    EXPECT_NE(lo.find("[136]: \t90"), std::string::npos) << lo;  // mbpoll: low word first
}

// Read-only registers, a wrong unit, addresses past the map, too many registers: exceptions,
// and the next request is served.
TEST_F(PlcServer, BadRequestsGetExceptionsAndTheServerServesOn) {
    if (!HavePymodbus() || !HaveMbpoll()) {
        GTEST_SKIP() << "python3-pymodbus or mbpoll is not installed";
    }
    Open(true);
    const json r = Python("bad --port " + Port());
    EXPECT_EQ(r["wrong_unit"], 0x0B) << r.dump();  // gateway target failed to respond
    EXPECT_EQ(r["out_of_range"], 2);               // illegal data address
    EXPECT_EQ(r["too_many"], 3);                   // illegal data value
    EXPECT_EQ(r["write_read_only"], 2);
    EXPECT_EQ(r["write_echo"], 2);
    EXPECT_EQ(r["coils"], 1);  // illegal function: the map has no coils
    EXPECT_EQ(r["after"], p::kIntBlockLength);
    // mbpoll writing a result register is refused too.
    const auto [out, code] =
        Shell("mbpoll -m tcp -p " + Port() + " -a 1 -0 -r 20 -t 4 -1 127.0.0.1 -- 5");
    EXPECT_NE(code, 0) << out;
    const PlcModbusStats st = server_->stats();
    EXPECT_EQ(st.wrong_unit, 1U);
    EXPECT_GE(st.writes_refused, 3U);
    EXPECT_EQ(st.commands, 0U);
}

TEST_F(PlcServer, ControlWritesAreRefusedUnlessAllowed) {
    if (!HavePymodbus() || !HaveMbpoll()) {
        GTEST_SKIP() << "python3-pymodbus or mbpoll is not installed";
    }
    Open(false);
    const auto [out, code] =
        Shell("mbpoll -m tcp -p " + Port() + " -a 1 -0 -r 240 -t 4 -1 127.0.0.1 -- 1 1");
    EXPECT_NE(code, 0) << out;
    const json r = Python("command --port " + Port() + " --word 1 --seq 1");
    EXPECT_EQ(r["written"], false);
    EXPECT_EQ(r["exception"], 1);  // illegal function
    EXPECT_TRUE(commands_.empty());
    EXPECT_EQ(server_->stats().writes_refused, 2U);
}

// A write of the command word and a new sequence reaches the daemon once; its answer (echo,
// result) is what the PLC then reads.
TEST_F(PlcServer, ACommandIsHandedOverOnceAndTheAnswerRead) {
    if (!HaveMbpoll()) {
        GTEST_SKIP() << "mbpoll is not installed";
    }
    Open(true);
    const std::string write =
        "mbpoll -m tcp -p " + Port() + " -a 1 -0 -r 240 -t 4 -1 127.0.0.1 -- ";
    EXPECT_EQ(Shell(write + "2 7").second, 0);
    EXPECT_EQ(Shell(write + "2 7").second, 0);  // the same sequence again: nothing new
    {
        std::unique_lock<std::mutex> lock(mu_);
        ASSERT_TRUE(
            cv_.wait_for(lock, std::chrono::seconds(10), [&] { return !commands_.empty(); }));
        ASSERT_EQ(commands_.size(), 1U);
        EXPECT_EQ(commands_[0].word, p::kCmdStop);
        EXPECT_EQ(commands_[0].seq, 7);
    }
    p::RegisterImage img;
    p::EncodeCommandDone(7, p::CommandResult::kOk, img);
    server_->Publish(img);
    const auto [out, code] =
        Shell("mbpoll -m tcp -p " + Port() + " -a 1 -0 -r 240 -c 4 -t 4 -1 127.0.0.1");
    EXPECT_EQ(code, 0);
    // The PLC's own registers keep what it wrote; the daemon's answer is beside them.
    EXPECT_NE(out.find("[240]: \t2"), std::string::npos) << out;
    EXPECT_NE(out.find("[241]: \t7"), std::string::npos) << out;
    EXPECT_NE(out.find("[242]: \t7"), std::string::npos) << out;
    EXPECT_NE(out.find("[243]: \t1"), std::string::npos) << out;
    EXPECT_EQ(Shell(write + "8 8").second, 0);
    std::unique_lock<std::mutex> lock(mu_);
    ASSERT_TRUE(
        cv_.wait_for(lock, std::chrono::seconds(10), [&] { return commands_.size() == 2; }));
    EXPECT_EQ(commands_[1].word, p::kCmdAck);
}

// Images change thousands of times a second while pymodbus reads the whole block: every read is
// one image (seq at both ends, every corner from that seq).
TEST_F(PlcServer, AWholeBlockReadIsNeverTorn) {
    if (!HavePymodbus()) {
        GTEST_SKIP() << "python3-pymodbus is not installed";
    }
    Open(false);
    std::atomic<bool> done{false};
    std::atomic<uint32_t> published{0};
    std::thread publisher([&] {
        p::RegisterImage img;
        for (uint32_t seq = 1; !done.load() && seq < 50'000'000; ++seq) {
            p::Put32(img, p::kISeq, seq, p::WordOrder::kBig);
            for (uint16_t k = 0; k < 16; ++k) {
                p::Put32(img, static_cast<uint16_t>(p::kICornersW + 2 * k),
                         static_cast<uint32_t>(seq * 10 + k), p::WordOrder::kBig);
            }
            p::Put32(img, p::kISeqEnd, seq, p::WordOrder::kBig);
            server_->Publish(img);
            published = seq;
        }
    });
    const json r = Python("torn --port " + Port() + " --reads 3000");
    done = true;
    publisher.join();
    EXPECT_EQ(r["reads"], 3000);
    EXPECT_EQ(r["torn"], 0) << r.dump();
    // Enough images changed under the reads for a torn one to show. How many depends on how
    // much of a core the publisher gets: on a loaded 2-core machine 80 of 3000 reads differed.
    EXPECT_GT(r["distinct_seqs"].get<int>(), 20) << "the images did not change under the reads";
    EXPECT_GT(published.load(), 3000U);
}

// A client that sends half a frame, one that sends garbage, and one too many cannot stop the
// server from answering a good client at once.
TEST_F(PlcServer, SlowGarbageAndExtraClientsCostOnlyThemselves) {
    if (!HavePymodbus()) {
        GTEST_SKIP() << "python3-pymodbus is not installed";
    }
    Open(false);
    auto connect = [this] {
        const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(server_->port());
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
        return fd;
    };
    auto closed_within = [](int fd, int ms) {
        pollfd pf{fd, POLLIN, 0};
        char b[16];
        return ::poll(&pf, 1, ms) == 1 && ::recv(fd, b, sizeof b, 0) == 0;
    };
    const int slow = connect();
    const uint8_t half[] = {0x00, 0x01, 0x00, 0x00, 0x00, 0x06, 0x01};  // header, no PDU
    ASSERT_EQ(::send(slow, half, sizeof half, MSG_NOSIGNAL), 7);
    const int garbage = connect();
    const uint8_t junk[] = {0xDE, 0xAD, 0xBE, 0xEF, 0xFF, 0xFF, 0x01, 0x03};  // protocol 0xBEEF
    ASSERT_EQ(::send(garbage, junk, sizeof junk, MSG_NOSIGNAL), 8);
    EXPECT_TRUE(closed_within(garbage, 5000));
    // The good client is served while `slow` still holds half a frame.
    const json r = Python("torn --port " + Port() + " --reads 10");  // a fresh image: seq 0
    EXPECT_EQ(r["reads"], 10);
    // The half frame is given up after frame_timeout_s.
    EXPECT_TRUE(closed_within(slow, 5000));
    // Four clients fill the server; a fifth is closed at once, the four stay.
    std::vector<int> four;
    for (int i = 0; i < 4; ++i) {
        four.push_back(connect());
    }
    const int extra = connect();
    EXPECT_TRUE(closed_within(extra, 5000)) << "a fifth client was kept (max_clients 4)";
    const uint8_t read_seq[] = {0x00, 0x09, 0x00, 0x00, 0x00, 0x06, 0x01, 0x03, 0x00, 18, 0x00, 2};
    ASSERT_EQ(::send(four[3], read_seq, sizeof read_seq, MSG_NOSIGNAL), 12);
    pollfd pf{four[3], POLLIN, 0};
    ASSERT_EQ(::poll(&pf, 1, 5000), 1);
    uint8_t reply[64];
    EXPECT_EQ(::recv(four[3], reply, sizeof reply, 0), 9 + 4);  // MBAP, fc, count, 2 registers
    EXPECT_EQ(reply[7], 0x03);
    const PlcModbusStats st = server_->stats();
    EXPECT_EQ(st.bad_frames, 1U);
    EXPECT_GE(st.timeouts, 1U);
    EXPECT_GE(st.refused, 1U);
    for (const int fd : {slow, garbage, extra, four[0], four[1], four[2], four[3]}) {
        ::close(fd);
    }
}

}  // namespace
}  // namespace hatch::daemon
