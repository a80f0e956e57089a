// Link figures for the report: poll rate reached over TCP loopback and over a
// socat pty with RTT median/p99, and the poller thread's CPU at 50 Hz. Each benchmark runs one
// fixed-length session against the project's simulator and reports counters.
#include <benchmark/benchmark.h>

#include <chrono>
#include <memory>

#include "child_process.hpp"
#include "hatch/pt/bounded_queue.hpp"
#include "hatch/pt/poller.hpp"
#include "hatch/pt/pt_sim.hpp"

namespace hatch::pt {
namespace {

struct Session {
    PollerStats stats;
    double seconds = 0.0;
};

Session Run(const PollerConfig& pc, double seconds) {
    std::atomic<std::uint64_t> n{0};
    Poller poller(RegisterMap(DefaultRegisterMapConfig()), pc,
                  [&n](const PtSample&, const PtReading&) { ++n; });
    poller.Start();
    BoundedQueue<int> never(1);
    // Warm-up: wait for the first sample, then measure a fixed wall-clock window.
    const auto warm_end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (n.load() == 0 && std::chrono::steady_clock::now() < warm_end) {
        never.WaitPop(std::chrono::milliseconds(5));
    }
    const PollerStats s0 = poller.Stats();
    const auto t0 = std::chrono::steady_clock::now();
    never.WaitPop(std::chrono::duration<double>(seconds));
    const PollerStats s1 = poller.Stats();
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    poller.Stop();
    Session out;
    out.stats = s1;
    out.stats.samples = s1.samples - s0.samples;
    out.stats.thread_cpu_ns = s1.thread_cpu_ns - s0.thread_cpu_ns;
    out.seconds = dt;
    return out;
}

void Report(benchmark::State& state, const Session& s) {
    state.counters["rate_hz"] = static_cast<double>(s.stats.samples) / s.seconds;
    state.counters["rtt_p50_us"] = static_cast<double>(s.stats.rtt_p50_ns) * 1e-3;
    state.counters["rtt_p99_us"] = static_cast<double>(s.stats.rtt_p99_ns) * 1e-3;
    state.counters["cpu_pct"] =
        100.0 * static_cast<double>(s.stats.thread_cpu_ns) * 1e-9 / s.seconds;
    state.counters["timeouts"] = static_cast<double>(s.stats.timeouts);
}

void TcpSession(benchmark::State& state, double rate_hz, double seconds) {
    PtSimServer sim(PtSimConfig{});
    sim.Start();
    PollerConfig pc;
    pc.tcp.port = sim.port();
    pc.poll_rate_hz = rate_hz;
    for (auto _ : state)
        Report(state, Run(pc, seconds));
}

void BM_TcpLoopbackMaxRate(benchmark::State& state) {
    TcpSession(state, 10000.0, 2.0);
}
BENCHMARK(BM_TcpLoopbackMaxRate)->Iterations(1)->Unit(benchmark::kMillisecond);

void BM_Tcp50HzCpu(benchmark::State& state) {
    TcpSession(state, 50.0, 4.0);
}
BENCHMARK(BM_Tcp50HzCpu)->Iterations(1)->Unit(benchmark::kMillisecond);

void RtuSession(benchmark::State& state, double rate_hz, std::int64_t reply_delay_ns) {
    testing::PtyPair pty;
    if (!pty.Start()) {
        state.SkipWithError(("socat pty pair did not start: " + pty.error()).c_str());
        return;
    }
    PtSimConfig sc;
    sc.link = LinkKind::kRtu;
    sc.rtu.device = pty.b();
    sc.reply_delay_ns = reply_delay_ns;
    PtSimServer sim(sc);
    sim.Start();
    PollerConfig pc;
    pc.link = LinkKind::kRtu;
    pc.rtu.device = pty.a();
    pc.poll_rate_hz = rate_hz;
    if (reply_delay_ns == 0)
        pc.rtu_min_rtt_fraction = 0.0;  // a pty has no wire time
    for (auto _ : state)
        Report(state, Run(pc, 2.0));
}

void BM_PtyMaxRate(benchmark::State& state) {
    RtuSession(state, 10000.0, 0);
}
BENCHMARK(BM_PtyMaxRate)->Iterations(1)->Unit(benchmark::kMillisecond);

// 19200 baud 8N1 emulated: FC03 of 5 registers is 8 + 15 bytes = 12 ms of wire time.
void BM_Pty19200EmulatedMaxRate(benchmark::State& state) {
    RtuSession(state, 10000.0, 12'000'000);
}
BENCHMARK(BM_Pty19200EmulatedMaxRate)->Iterations(1)->Unit(benchmark::kMillisecond);

void BM_Pty50HzCpu(benchmark::State& state) {
    RtuSession(state, 50.0, 0);
}
BENCHMARK(BM_Pty50HzCpu)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hatch::pt

BENCHMARK_MAIN();
