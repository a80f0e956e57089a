// systemd notify for `hatchd run`; see notify.hpp for the protocol and use.
#include "notify.hpp"

#include <systemd/sd-daemon.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <utility>

namespace hatch::daemon {

Notifier::Notifier(const NotifyConfig& config) : config_(config) {
    // A day is far beyond any useful status interval; the bound keeps the duration cast finite.
    if (!std::isfinite(config_.status_min_interval_s) || config_.status_min_interval_s < 0.0 ||
        config_.status_min_interval_s > 86400.0) {
        throw std::invalid_argument("notify.status_min_interval_s must be in [0, 86400] s");
    }
    if (config_.status_max_bytes < 16 || config_.status_max_bytes > 4096) {
        throw std::invalid_argument("notify.status_max_bytes must be in [16, 4096]");
    }
    status_min_interval_ = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(config_.status_min_interval_s));

    const char* socket = std::getenv("NOTIFY_SOCKET");
    enabled_ = socket != nullptr && socket[0] != '\0';
    if (!enabled_) {
        return;
    }
    // sd_watchdog_enabled checks WATCHDOG_PID against getpid() itself and parses WATCHDOG_USEC;
    // a malformed value is an error (< 0), which we count and treat as "no watchdog".
    uint64_t usec = 0;
    const int r = sd_watchdog_enabled(0, &usec);
    if (r > 0 && usec > 0) {
        watchdog_interval_ =
            std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::microseconds(usec)) /
            2;
    } else if (r < 0) {
        ++stats_.failed;
        stats_.last_errno = -r;
    }
}

NotifyResult Notifier::Send(const std::string& message) {
    if (!enabled_) {
        return NotifyResult::kDisabled;
    }
    // unset_environment = 0: the environment stays as systemd gave it (nothing we start reads it,
    // and a test or a later Notifier may want it).
    const int r = sd_notify(0, message.c_str());
    if (r > 0) {
        ++stats_.sent;
        return NotifyResult::kSent;
    }
    if (r == 0) {
        // NOTIFY_SOCKET vanished from the environment after construction: nothing to talk to.
        return NotifyResult::kDisabled;
    }
    ++stats_.failed;
    stats_.last_errno = -r;
    return NotifyResult::kFailed;
}

std::string Notifier::CleanStatus(std::string_view text) const {
    // The notify message is newline-separated VAR=value assignments: a newline inside the text
    // would start a new assignment (e.g. "READY=1"), so every control character becomes a space.
    std::string out;
    out.reserve(std::min(text.size(), config_.status_max_bytes));
    for (const char c : text) {
        const auto u = static_cast<unsigned char>(c);
        out.push_back(u < 0x20 || u == 0x7f ? ' ' : c);
    }
    if (out.size() > config_.status_max_bytes) {
        std::size_t cut = config_.status_max_bytes;
        // Back up over UTF-8 continuation bytes (10xxxxxx) so no character is split.
        while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xC0U) == 0x80U) {
            --cut;
        }
        out.resize(cut);
    }
    return out;
}

NotifyResult Notifier::SendStatus(std::string line, Clock::time_point now) {
    const NotifyResult r = Send("STATUS=" + line);
    if (r == NotifyResult::kSent) {
        last_status_at_ = now;
        pending_status_.reset();
    } else if (r == NotifyResult::kFailed) {
        // Keep it: the next Watchdog() tries again.
        pending_status_ = std::move(line);
    }
    return r;
}

NotifyResult Notifier::Ready(std::string_view status) {
    if (!enabled_) {
        return NotifyResult::kDisabled;
    }
    if (status.empty()) {
        return Send("READY=1");
    }
    const NotifyResult r = Send("READY=1\nSTATUS=" + CleanStatus(status));
    if (r == NotifyResult::kSent) {
        last_status_at_ = Clock::now();
        pending_status_.reset();
    }
    return r;
}

NotifyResult Notifier::Status(std::string_view text, Clock::time_point now) {
    if (!enabled_) {
        return NotifyResult::kDisabled;
    }
    std::string line = CleanStatus(text);
    if (last_status_at_ && now - *last_status_at_ < status_min_interval_) {
        pending_status_ = std::move(line);
        ++stats_.deferred;
        return NotifyResult::kDeferred;
    }
    return SendStatus(std::move(line), now);
}

NotifyResult Notifier::Watchdog(Clock::time_point now) {
    if (!enabled_) {
        return NotifyResult::kDisabled;
    }
    const NotifyResult r = Send("WATCHDOG=1");
    if (pending_status_ && (!last_status_at_ || now - *last_status_at_ >= status_min_interval_)) {
        std::string line = std::move(*pending_status_);
        pending_status_.reset();
        (void)SendStatus(std::move(line), now);
    }
    return r;
}

NotifyResult Notifier::Stopping(std::string_view status) {
    if (!enabled_) {
        return NotifyResult::kDisabled;
    }
    pending_status_.reset();
    if (status.empty()) {
        return Send("STOPPING=1");
    }
    return Send("STOPPING=1\nSTATUS=" + CleanStatus(status));
}

WatchdogPinger::WatchdogPinger(boost::asio::io_context& io, Notifier& notifier)
    : timer_(io), notifier_(notifier) {}

WatchdogPinger::~WatchdogPinger() {
    Stop();
}

bool WatchdogPinger::Start() {
    if (*running_ || !notifier_.WatchdogInterval()) {
        return *running_;
    }
    // A fresh flag: a completion left over from before a Stop() keeps seeing the old one, false.
    running_ = std::make_shared<bool>(true);
    (void)notifier_.Watchdog();
    Arm();
    return true;
}

void WatchdogPinger::Stop() {
    *running_ = false;
    timer_.cancel();
}

void WatchdogPinger::Arm() {
    // Re-armed from the expiry, not at a fixed rate: a loop that was late pings late, which is
    // what the watchdog is there to see. The interval is half the timeout, so one late ping is
    // tolerated.
    timer_.expires_after(std::chrono::duration_cast<boost::asio::steady_timer::duration>(
        *notifier_.WatchdogInterval()));
    timer_.async_wait([this, running = running_](const boost::system::error_code& ec) {
        // A cancelled wait (Stop, or the pinger destroyed) must not touch *this.
        if (ec || !*running) {
            return;
        }
        ++timer_pings_;
        (void)notifier_.Watchdog();
        Arm();
    });
}

}  // namespace hatch::daemon
