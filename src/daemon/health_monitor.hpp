// The live daemon's health monitor: at every tick each source's counters (the scan engine, the
// M8 TCP client, the PT poller, the recorder) are compared with what the previous check saw, and
// an increase is logged as a rate-limited warning. Plain status values in, log lines out, so the
// checks are tested against structs filled by hand (health_monitor_test.cpp), without a socket or
// a thread; live.cpp only gathers the structs.
#pragma once

#include "hatch/m8/net.hpp"
#include "hatch/pt/poller.hpp"

#include <spdlog/spdlog.h>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace hatch::daemon {

struct ScanEngineStatus;
struct RecorderStats;

/// The same warning at most once per interval; how many were held back is said next time.
/// Keyed by the caller's name for the warning; the time is the caller's (`now_ns`), so the
/// limit holds for any clock and is tested without one.
class WarnLimiter {
  public:
    explicit WarnLimiter(double interval_s)
        : interval_ns_(static_cast<int64_t>(interval_s * 1e9)) {}
    template <typename... Args>
    void Warn(const std::string& key, int64_t now_ns, fmt::format_string<Args...> f, Args&&... a) {
        Log(spdlog::level::warn, key, now_ns, f, std::forward<Args>(a)...);
    }
    /// Info lines that a flapping peer could repeat many times a second (a sensor that accepts
    /// and closes while it reboots): the same limit as warnings.
    template <typename... Args>
    void Info(const std::string& key, int64_t now_ns, fmt::format_string<Args...> f, Args&&... a) {
        Log(spdlog::level::info, key, now_ns, f, std::forward<Args>(a)...);
    }

  private:
    template <typename... Args>
    void Log(spdlog::level::level_enum level,
             const std::string& key,
             int64_t now_ns,
             fmt::format_string<Args...> f,
             Args&&... a) {
        Entry& e = entries_[key];
        if (e.last_ns != INT64_MIN && now_ns - e.last_ns < interval_ns_) {
            ++e.suppressed;
            return;
        }
        const std::string text = fmt::format(f, std::forward<Args>(a)...);
        if (e.suppressed > 0) {
            spdlog::log(level, "{} (and {} more like it)", text, e.suppressed);
        } else {
            spdlog::log(level, "{}", text);
        }
        e.last_ns = now_ns;
        e.suppressed = 0;
    }

    struct Entry {
        int64_t last_ns = INT64_MIN;
        uint64_t suppressed = 0;
    };
    int64_t interval_ns_;
    std::map<std::string, Entry> entries_;
};

/// The M8 TCP client's status, and the endpoint its warning names (lidar.tcp as configured).
struct M8TcpHealth {
    m8::TcpClientStatus status;
    std::string_view host;
    uint16_t port = 0;
};

/// Warnings only on increases: each check remembers the counters it saw, and the next one
/// logs what rose since (the difference and the total), each warning under its own rate limit.
class HealthMonitor {
  public:
    /// `warn_interval_s`: log.warn_interval_s, the least time between two lines of one kind.
    explicit HealthMonitor(double warn_interval_s) : warn_(warn_interval_s) {}

    /// Compares the sources' status with the previous check's and logs what changed.
    /// `m8_tcp`: nothing when the M8 comes over UDP; `recorder`: null when nothing is recorded.
    /// A failed recorder is logged once, as an error.
    /// @return true when the PT link's state changed (the caller's status line changed with it),
    ///         whether or not its warning was held back by the rate limit.
    [[nodiscard]] bool Check(int64_t now_ns,
                             const ScanEngineStatus& engine,
                             const std::optional<M8TcpHealth>& m8_tcp,
                             const pt::PollerStats& poller,
                             const RecorderStats* recorder);

  private:
    WarnLimiter warn_;
    // Counters seen by the previous check (warnings only on increases).
    uint64_t seen_dropped_pt_ = 0, seen_overflow_ = 0, seen_rejects_ = 0, seen_gaps_ = 0;
    uint64_t seen_pt_timeouts_ = 0, seen_pt_exceptions_ = 0, seen_connect_failures_ = 0;
    pt::LinkState seen_pt_state_ = pt::LinkState::kDisconnected;
    bool recorder_failure_logged_ = false;
};

}  // namespace hatch::daemon
