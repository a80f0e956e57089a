#include "sweep_segmenter.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace hatch::daemon {

namespace {
constexpr std::size_t kHistory = 8;

// Shortest signed difference for the pan axis, which may wrap; plain difference for tilt.
double Delta(ScanAxis axis, double from, double to) {
    double d = to - from;
    if (axis == ScanAxis::kPan) {
        d = std::remainder(d, 360.0);
    }
    return d;
}
}  // namespace

void SweepSegmenterConfig::Validate() const {
    auto bad = [](const char* field, const char* why) {
        throw std::invalid_argument(std::string("scan.") + field + ": " + why);
    };
    if (!(start_speed_deg_s > 0.0)) {
        bad("start_speed_deg_s", "must be > 0");
    }
    if (!(stop_speed_deg_s >= 0.0 && stop_speed_deg_s < start_speed_deg_s)) {
        bad("stop_speed_deg_s", "must be >= 0 and below start_speed_deg_s");
    }
    if (confirm_samples < 1 || confirm_samples > 100) {
        bad("confirm_samples", "must be in [1, 100]");
    }
    if (!(min_sweep_deg > 0.0)) {
        bad("min_sweep_deg", "must be > 0");
    }
    if (!(max_scan_s > 0.0)) {
        bad("max_scan_s", "must be > 0");
    }
    if (!(max_sample_gap_s > 0.0)) {
        bad("max_sample_gap_s", "must be > 0");
    }
    if (!(expected_speed_deg_s >= 0.0)) {
        bad("expected_speed_deg_s", "must be >= 0");
    }
    if (!(speed_tolerance > 0.0 && speed_tolerance < 1.0)) {
        bad("speed_tolerance", "must be in (0, 1)");
    }
}

SweepSegmenter::SweepSegmenter(const SweepSegmenterConfig& config) : config_(config) {
    config_.Validate();
}

std::optional<SweepSegmenter::Event> SweepSegmenter::Close(int64_t t_ns,
                                                           double angle_deg,
                                                           const char* why_not) {
    if (!open_) {
        return std::nullopt;
    }
    ScanInterval s = *open_;
    open_.reset();
    s.open = false;
    s.end_ns = t_ns;
    s.to_deg = angle_deg;
    const double sweep = std::abs(Delta(config_.axis, s.from_deg, s.to_deg));
    const double duration_s = static_cast<double>(s.end_ns - s.start_ns) * 1e-9;
    std::ostringstream os;
    os.precision(4);
    if (why_not != nullptr) {
        os << why_not;
    } else if (sweep < config_.min_sweep_deg) {
        os << "sweep of " << sweep << " deg is shorter than min_sweep_deg "
           << config_.min_sweep_deg;
    } else if (duration_s > config_.max_scan_s) {
        os << "sweep lasted " << duration_s << " s, over max_scan_s " << config_.max_scan_s;
    } else if (config_.expected_speed_deg_s > 0.0 && duration_s > 0.0 &&
               std::abs(sweep / duration_s - config_.expected_speed_deg_s) >
                   config_.speed_tolerance * config_.expected_speed_deg_s) {
        os << "sweep at " << sweep / duration_s << " deg/s is travel, not a scan at "
           << config_.expected_speed_deg_s << " deg/s";
    }
    s.reason = os.str();
    s.accepted = s.reason.empty();
    ++(s.accepted ? counters_.scans_accepted : counters_.scans_rejected);
    closed_.push_back(s);
    if (closed_.size() > kHistory) {
        closed_.pop_front();
    }
    return Event{Event::Kind::kClosed, s};
}

std::deque<SweepSegmenter::Event> SweepSegmenter::OnSample(int64_t t_ns,
                                                           double pan_deg,
                                                           double tilt_deg) {
    std::deque<Event> events;
    const double angle = config_.axis == ScanAxis::kTilt ? tilt_deg : pan_deg;
    if (have_last_ && t_ns <= last_t_ns_) {
        ++counters_.out_of_order;
        return events;
    }
    ++counters_.samples;
    if (!have_last_) {
        have_last_ = true;
        last_t_ns_ = t_ns;
        last_angle_deg_ = angle;
        return events;
    }
    const double dt_s = static_cast<double>(t_ns - last_t_ns_) * 1e-9;
    const double v = Delta(config_.axis, last_angle_deg_, angle) / dt_s;
    const int sign = v > config_.start_speed_deg_s ? 1 : (v < -config_.start_speed_deg_s ? -1 : 0);
    const bool slow = std::abs(v) < config_.stop_speed_deg_s;

    if (dt_s > config_.max_sample_gap_s && open_) {
        if (auto e = Close(last_t_ns_, last_angle_deg_, "PT samples stopped mid-sweep")) {
            events.push_back(*e);
        }
        pending_sign_ = pending_count_ = stop_count_ = 0;
    }

    if (open_) {
        const bool reversed = sign != 0 && sign != open_->direction;
        stop_count_ = (slow || reversed) ? stop_count_ + 1 : 0;
        if (stop_count_ >= config_.confirm_samples) {
            if (auto e = Close(t_ns, angle, nullptr)) {
                events.push_back(*e);
            }
            stop_count_ = 0;
            pending_sign_ = reversed ? sign : 0;
            pending_count_ = reversed ? config_.confirm_samples : 0;
        } else if (static_cast<double>(t_ns - open_->start_ns) * 1e-9 > config_.max_scan_s) {
            if (auto e = Close(t_ns, angle, "sweep exceeded max_scan_s")) {
                events.push_back(*e);
            }
            pending_sign_ = pending_count_ = 0;
        }
    } else if (sign != 0) {
        pending_count_ = sign == pending_sign_ ? pending_count_ + 1 : 1;
        pending_sign_ = sign;
    } else {
        pending_sign_ = pending_count_ = 0;
    }

    if (!open_ && pending_sign_ != 0 && pending_count_ >= config_.confirm_samples) {
        ScanInterval s;
        s.id = next_id_++;
        s.start_ns = t_ns;
        s.end_ns = std::numeric_limits<int64_t>::max();
        s.from_deg = angle;
        s.direction = pending_sign_;
        open_ = s;
        ++counters_.scans_opened;
        events.push_back(Event{Event::Kind::kOpened, s});
        pending_sign_ = pending_count_ = stop_count_ = 0;
    }
    last_t_ns_ = t_ns;
    last_angle_deg_ = angle;
    return events;
}

std::optional<ScanInterval> SweepSegmenter::CloseAtEnd() {
    if (auto e = Close(last_t_ns_, last_angle_deg_, nullptr)) {
        return e->scan;
    }
    return std::nullopt;
}

const ScanInterval* SweepSegmenter::ScanAt(int64_t t_ns) const {
    if (open_ && t_ns >= open_->start_ns) {
        return &*open_;
    }
    for (auto it = closed_.rbegin(); it != closed_.rend(); ++it) {
        if (t_ns >= it->start_ns && t_ns <= it->end_ns) {
            return &*it;
        }
        if (t_ns > it->end_ns) {
            break;
        }
    }
    return nullptr;
}

}  // namespace hatch::daemon
