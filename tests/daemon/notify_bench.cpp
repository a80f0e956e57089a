// What the loop pays per notify call (docs/deployment.md): disabled (no
// NOTIFY_SOCKET, every shell and test run), a rate-limited STATUS (the common case when called
// once per cycle), and a datagram really sent to an AF_UNIX socket in a temp dir.
#include "notify.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

namespace {

using hatch::daemon::Notifier;
using hatch::daemon::NotifyConfig;

/// A bound datagram socket named by NOTIFY_SOCKET for the benchmark's lifetime; drained by
/// recv after each sent datagram so the queue never fills.
class Receiver {
  public:
    Receiver() {
        std::string pattern = std::filesystem::temp_directory_path() / "notify_bench.XXXXXX";
        if (mkdtemp(pattern.data()) == nullptr) {
            return;
        }
        dir_ = pattern;
        const std::string path = dir_ + "/notify";
        sockaddr_un addr{};
        if (path.size() >= sizeof(addr.sun_path)) {
            return;
        }
        addr.sun_family = AF_UNIX;
        std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
        fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        if (fd_ < 0 || bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
            return;
        }
        setenv("NOTIFY_SOCKET", path.c_str(), 1);
        ok_ = true;
    }
    ~Receiver() {
        unsetenv("NOTIFY_SOCKET");
        if (fd_ >= 0) {
            close(fd_);
        }
        std::error_code ec;
        std::filesystem::remove_all(dir_, ec);
    }
    bool ok() const { return ok_; }
    void Drain() {
        char buf[512];
        (void)recv(fd_, buf, sizeof(buf), MSG_DONTWAIT);
    }

  private:
    std::string dir_;
    int fd_ = -1;
    bool ok_ = false;
};

void BM_StatusDisabled(benchmark::State& state) {
    unsetenv("NOTIFY_SOCKET");
    Notifier notify;
    for (auto _ : state) {
        benchmark::DoNotOptimize(notify.Status("cycle 12 found, T2 0.31 ms"));
    }
}
BENCHMARK(BM_StatusDisabled);

void BM_StatusRateLimited(benchmark::State& state) {
    Receiver rx;
    if (!rx.ok()) {
        state.SkipWithError("no notify socket");
        return;
    }
    NotifyConfig config;
    config.status_min_interval_s = 3600.0;  // after the first, every call is coalesced
    Notifier notify(config);
    (void)notify.Status("first");
    rx.Drain();
    for (auto _ : state) {
        benchmark::DoNotOptimize(notify.Status("cycle 12 found, T2 0.31 ms"));
    }
}
BENCHMARK(BM_StatusRateLimited);

void BM_WatchdogSent(benchmark::State& state) {
    Receiver rx;
    if (!rx.ok()) {
        state.SkipWithError("no notify socket");
        return;
    }
    Notifier notify;
    for (auto _ : state) {
        benchmark::DoNotOptimize(notify.Watchdog());
        rx.Drain();
    }
}
BENCHMARK(BM_WatchdogSent);

}  // namespace

BENCHMARK_MAIN();
