// PT simulator: answers an independent client (mbpoll, drivers/pt/README.md "Testing without
// hardware") with the register map, follows written targets with the trapezoidal motion model, and
// injects exceptions.
#include "hatch/pt/pt_sim.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <string>

#include "child_process.hpp"
#include "hatch/pt/bounded_queue.hpp"

namespace hatch::pt {
namespace {

using std::chrono::milliseconds;
using testing::ChildProcess;

/// Runs mbpoll to completion and returns its stdout, then its stderr lines.
std::vector<std::string> Mbpoll(const std::vector<std::string>& args) {
    ChildProcess p;
    std::vector<std::string> argv = {"mbpoll"};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<std::string> lines;
    if (!p.Start(argv))
        return lines;
    while (auto line = p.ReadLine(milliseconds(5000)))
        lines.push_back(*line);
    while (auto line = p.ReadLine(milliseconds(5000), true))  // errors go to stderr
        lines.push_back(*line);
    return lines;
}

bool Contains(const std::vector<std::string>& lines, const std::string& needle) {
    for (const auto& l : lines) {
        if (l.find(needle) != std::string::npos)
            return true;
    }
    return false;
}

TEST(PtSim, MbpollWriteOfTargetsMovesTheAxes) {
    PtSimConfig sc;
    sc.pan0_deg = 0.0;
    sc.tilt0_deg = 0.0;
    PtSimServer sim(sc);
    sim.Start();
    const std::string port = std::to_string(sim.port());
    // FC16 of pan 90.00 and tilt −15.00 deg (int32, high word first: -B).
    const auto w = Mbpoll({"-m", "tcp", "-p", port, "-a", "1", "-0", "-r", "10", "-t", "4:int",
                           "-B", "127.0.0.1", "--", "9000", "-1500"});
    ASSERT_TRUE(Contains(w, "Written 2 references")) << (w.empty() ? "no output" : w.back());
    // The motion model now ends at the written targets (at the default 8 deg/s).
    const std::int64_t far = MonotonicNowNs() + 60'000'000'000;
    EXPECT_NEAR(sim.PanAt(far).pos, 90.0, 1e-9);
    EXPECT_NEAR(sim.TiltAt(far).pos, -15.0, 1e-9);
    EXPECT_FALSE(sim.PanAt(MonotonicNowNs()).done);
    // The moving bit (holding 4, bit 0) is up while the axes move.
    const auto st = Mbpoll({"-m", "tcp", "-p", port, "-a", "1", "-0", "-r", "4", "-c", "1", "-t",
                            "4", "-1", "127.0.0.1"});
    EXPECT_TRUE(Contains(st, "[4]: \t1")) << (st.empty() ? "no output" : st.back());
    EXPECT_EQ(sim.Stats().writes, 1u);
}

TEST(PtSim, InjectedExceptionReachesTheClient) {
    PtSimServer sim(PtSimConfig{});
    sim.Start();
    sim.InjectExceptions(1, 2);
    const auto r = Mbpoll({"-m", "tcp", "-p", std::to_string(sim.port()), "-a", "1", "-0", "-r",
                           "0", "-c", "2", "-t", "4:int", "-B", "-1", "127.0.0.1"});
    EXPECT_TRUE(Contains(r, "Illegal data address")) << (r.empty() ? "no output" : r.back());
    EXPECT_EQ(sim.Stats().exceptions_sent, 1u);
}

TEST(PtSim, BindFailureIsAConstructionError) {
    PtSimServer first(PtSimConfig{});
    PtSimConfig sc;
    sc.tcp_port = first.port();  // already bound, not yet accepting
    EXPECT_THROW(PtSimServer{sc}, std::runtime_error);
}

TEST(BoundedQueue, DropsWhenFullAndWaitsWithTimeout) {
    BoundedQueue<int> q(2);
    EXPECT_TRUE(q.TryPush(1));
    EXPECT_TRUE(q.TryPush(2));
    EXPECT_FALSE(q.TryPush(3));
    EXPECT_EQ(q.dropped(), 1u);
    EXPECT_EQ(q.TryPop(), 1);
    EXPECT_EQ(q.WaitPop(milliseconds(1)), 2);
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_FALSE(q.WaitPop(milliseconds(20)).has_value());
    EXPECT_GE(std::chrono::steady_clock::now() - t0, milliseconds(20));
}

}  // namespace
}  // namespace hatch::pt
