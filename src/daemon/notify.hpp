// systemd notify for `hatchd run` (docs/deployment.md "The unit").
//
// hatchd.service is Type=notify with WatchdogSec=: systemd considers the daemon started when it
// says READY=1, shows its STATUS= line in `systemctl status`, restarts it when the WATCHDOG=1
// pings stop, and knows a stop is on purpose from STOPPING=1. This class is the daemon's side of
// that protocol, over libsystemd's sd_notify and sd_watchdog_enabled.
//
// Use from the loop thread (the one io_context thread that runs the data path):
//
//     hatch::daemon::Notifier notify;                    // reads the environment once
//     ...config loaded, JSON socket listening, sources started...
//     notify.Ready("waiting for the M8 and the PT");      // do not wait for the links: they
//                                                         // reconnect by themselves
//     WatchdogPinger pinger(io, notify);                  // WATCHDOG=1 from a timer on the loop
//     pinger.Start();                                     // (a no-op without WatchdogSec=)
//     notify.Status("cycle 12 found, T2 0.31 ms");         // as often as you like: rate-limited
//     ...SIGTERM: pinger.Stop(); notify.Stopping("stopping"); close the sockets, return...
//
// Pinging from a timer on the same io_context as the data path is the point: when the loop is
// stuck (a blocking call, a livelock), the pings stop and systemd restarts the service.
//
// Outside systemd (NOTIFY_SOCKET unset: a shell, the tests, a container) every call is a no-op
// that returns NotifyResult::kDisabled after one branch. Errors (the socket went away, a full
// buffer) are returned and counted, never thrown: notify is on the data path.
#pragma once

// Boost 1.74 asio uses std::exchange without including <utility> under C++20.
#include <utility>

#include "hatch/enum_table.hpp"

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace hatch::daemon {

struct NotifyConfig {
    /// STATUS= lines closer together than this are coalesced: the latest text waits and goes
    /// out with the next Status/Watchdog call after the interval (systemd logs nothing for
    /// STATUS, but every datagram wakes PID 1). 0 disables the limit.
    double status_min_interval_s = 1.0;
    /// A longer status text is cut (at a UTF-8 character boundary): `systemctl status` shows
    /// one line, and the datagram stays small.
    std::size_t status_max_bytes = 256;
};

enum class NotifyResult {
    kSent,      ///< the datagram was handed to the notify socket
    kDisabled,  ///< NOTIFY_SOCKET is unset: nothing to do
    kDeferred,  ///< STATUS only: rate-limited, kept as pending, sent later
    kFailed,    ///< sd_notify returned an error (counted, see NotifyStats::last_errno)
};

inline constexpr auto kNotifyResultNames = std::to_array<EnumName<NotifyResult>>({
    {NotifyResult::kSent, "sent"},
    {NotifyResult::kDisabled, "disabled"},
    {NotifyResult::kDeferred, "deferred"},
    {NotifyResult::kFailed, "failed"},
});
constexpr std::string_view ToString(NotifyResult result) {
    return NameOf(kNotifyResultNames, result, "unknown");
}

struct NotifyStats {
    uint64_t sent = 0;      ///< datagrams sent
    uint64_t deferred = 0;  ///< STATUS texts held back by the rate limit (the latest is kept)
    uint64_t failed = 0;    ///< sd_notify errors
    int last_errno = 0;     ///< the errno of the last failure (positive), 0 if none
};

class Notifier {
  public:
    using Clock = std::chrono::steady_clock;

    /// Reads NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID once.
    /// @throw std::invalid_argument naming the NotifyConfig field that is out of range.
    explicit Notifier(const NotifyConfig& config = {});

    /// True when NOTIFY_SOCKET was set at construction.
    bool Enabled() const { return enabled_; }

    /// READY=1 (with STATUS= when `status` is not empty), in one datagram.
    NotifyResult Ready(std::string_view status = {});
    /// STATUS=<text>, newlines and other control characters made spaces, cut to
    /// status_max_bytes. Rate-limited per status_min_interval_s (kDeferred: sent later).
    NotifyResult Status(std::string_view text) {
        return enabled_ ? Status(text, Clock::now()) : NotifyResult::kDisabled;
    }
    NotifyResult Status(std::string_view text, Clock::time_point now);
    /// WATCHDOG=1. Also sends a STATUS that the rate limit held back, if its time has come.
    NotifyResult Watchdog() { return enabled_ ? Watchdog(Clock::now()) : NotifyResult::kDisabled; }
    NotifyResult Watchdog(Clock::time_point now);
    /// STOPPING=1 (with STATUS= when `status` is not empty); drops any pending status.
    NotifyResult Stopping(std::string_view status = {});

    /// How often to call Watchdog(): half of WATCHDOG_USEC (sd_watchdog_enabled(3) advises
    /// pinging at half the timeout). Empty when systemd asked for no watchdog, when
    /// WATCHDOG_PID names another process, or when notify is disabled.
    std::optional<std::chrono::nanoseconds> WatchdogInterval() const { return watchdog_interval_; }

    /// The status text waiting for the rate limit, if any.
    const std::optional<std::string>& PendingStatus() const { return pending_status_; }
    const NotifyStats& Stats() const { return stats_; }

  private:
    NotifyResult Send(const std::string& message);
    NotifyResult SendStatus(std::string line, Clock::time_point now);
    std::string CleanStatus(std::string_view text) const;

    NotifyConfig config_;
    Clock::duration status_min_interval_{};
    bool enabled_ = false;
    std::optional<std::chrono::nanoseconds> watchdog_interval_;
    std::optional<Clock::time_point> last_status_at_;
    std::optional<std::string> pending_status_;
    NotifyStats stats_;
};

/// Calls notifier.Watchdog() every WatchdogInterval() from a timer on `io`: the io_context that
/// runs the data path, so a stuck loop stops the pings (see the top of this file). Both objects
/// must outlive the pinger; use it from the loop thread.
class WatchdogPinger {
  public:
    WatchdogPinger(boost::asio::io_context& io, Notifier& notifier);
    ~WatchdogPinger();
    WatchdogPinger(const WatchdogPinger&) = delete;
    WatchdogPinger& operator=(const WatchdogPinger&) = delete;

    /// Pings once now and then every interval. False (and nothing happens) when systemd asked
    /// for no watchdog or notify is disabled.
    bool Start();
    /// Cancels the timer; no ping after this returns.
    void Stop();
    bool Running() const { return *running_; }
    /// Pings sent by the timer (not counting the one in Start).
    uint64_t TimerPings() const { return timer_pings_; }

  private:
    void Arm();

    boost::asio::steady_timer timer_;
    Notifier& notifier_;
    // Shared with the pending wait: a completion already queued when the pinger is stopped or
    // destroyed sees false and returns without touching the pinger.
    std::shared_ptr<bool> running_ = std::make_shared<bool>(false);
    uint64_t timer_pings_ = 0;
};

}  // namespace hatch::daemon
