#include "web_wiring.hpp"

#include "record.hpp"
#include "version.hpp"
#include "web/scan_view.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <ctime>
#include <exception>

namespace hatch::daemon {

using nlohmann::json;

namespace {

web::ActionReply ToAction(const ControlReply& r) {
    return web::ActionReply{r.ok, r.code, r.message, r.data};
}

double MiB(uint64_t bytes) {
    return static_cast<double>(bytes) / (1 << 20);
}

}  // namespace

std::string RingSaveName(const std::string& prefix, int64_t unix_ns) {
    const auto secs = static_cast<std::time_t>(unix_ns / 1'000'000'000);
    std::tm tm{};
    gmtime_r(&secs, &tm);
    char when[32];
    (void)std::strftime(when, sizeof when, "%Y%m%dT%H%M%SZ", &tm);
    return prefix + "-" + when;
}

WebWiring::WebWiring(boost::asio::io_context& io, const DaemonConfig& config, WebMode mode)
    : cfg_(config),
      mode_(mode),
      now_([] {
          return std::chrono::duration_cast<std::chrono::nanoseconds>(
                     std::chrono::system_clock::now().time_since_epoch())
              .count();
      }),
      view_build_s_(web::TimeBucketsS()) {
    if (cfg_.http.enabled) {
        http_ = std::make_unique<web::HttpServer>(io, cfg_.http);
        http_->SetJsonProvider("status", [this] { return FullStatus(); });
        http_->SetJsonProvider("config", [this] {
            // The resolved values, and the line of each key the file sets (the page marks the
            // others as defaults).
            return json{{"yaml", DescribeConfig(cfg_)},
                        {"source", cfg_.source},
                        {"lines", cfg_.source_lines}};
        });
        http_->SetJsonProvider("history", [this] { return history_.Json(); });
        http_->SetJsonProvider("cycle", [this] { return last_cycle_; });
        http_->SetJsonProvider("view", [this] { return last_view_; });
        http_->SetJsonProvider("ring", [this] {
            if (!ring_) {
                return json{{"enabled", false}};
            }
            return json{
                {"enabled", true}, {"stats", ring_->StatsJson()}, {"saved", ring_->SavedJson()}};
        });
        http_->SetMetricsProvider([this] { return Metrics(); });
        http_->SetAction("save_ring",
                         [this](const json& body) { return ToAction(SaveRing(body, now_())); });
    }
    if (mode_ == WebMode::kRun && cfg_.record.ring.enabled) {
        ring_ = std::make_unique<web::RecordRing>(cfg_.record.ring, RecordFlowsFrom(cfg_));
    }
}

WebWiring::~WebWiring() {
    try {
        Stop(now_());
    } catch (...) {  // a destructor must not throw; Stop's failures were logged
    }
}

void WebWiring::SetStatus(StatusFn status) {
    status_ = std::move(status);
}

void WebWiring::SetClock(std::function<int64_t()> now_ns) {
    now_ = std::move(now_ns);
}

void WebWiring::SetCommand(const std::string& action, CommandFn command) {
    if (http_) {
        http_->SetAction(action, [command = std::move(command)](const json& body) {
            return ToAction(command(body));
        });
    }
}

void WebWiring::Start() {
    if (http_) {
        http_->Start();
    }
}

void WebWiring::Stop(int64_t now_ns) {
    if (stopped_) {
        return;
    }
    stopped_ = true;
    if (http_) {
        http_->Stop();
    }
    if (ring_) {
        ring_->Close(now_ns);
        const web::RecordRingStats& s = ring_->stats();
        spdlog::info("record.ring: {} segment(s), {:.1f} MiB in {}/ring/; {} set(s) saved this run",
                     s.segments, MiB(s.bytes), cfg_.record.ring.dir, s.saves);
    }
}

uint16_t WebWiring::http_port() const {
    return http_ ? http_->port() : 0;
}

void WebWiring::OnCycle(const json& cycle,
                        const HatchPipeline& pipeline,
                        const CycleResult& result,
                        const CycleContext& context,
                        int64_t now_ns) {
    if (ring_ && !cycle.value("found", false)) {
        ring_->Trigger(web::RingTrigger::kNotFound, now_ns);
        NoteRing(now_ns);
    }
    if (!http_) {
        return;
    }
    const auto t0 = std::chrono::steady_clock::now();
    last_cycle_ = cycle;
    // The cycle first: a page shows the new answer before its drawing is ready.
    http_->Publish("cycle", cycle);
    history_.Add(cycle);
    cycle_metrics_.Account(cycle);
    try {
        web::ScanViewInput in;
        in.pipeline = &pipeline;
        in.measurement = &result;
        in.result = context.result ? &*context.result : nullptr;
        in.tracked = context.tracked ? &*context.tracked : nullptr;
        in.seq = context.seq;
        in.scan_end_unix_s = context.scan_end_unix_s;
        last_view_ = web::MakeScanView(in, cfg_.http_view);
        http_->Publish("view", last_view_);
        view_cost_.last_bytes = last_view_.dump().size();
        view_cost_.max_bytes = std::max(view_cost_.max_bytes, view_cost_.last_bytes);
        ++view_cost_.views;
    } catch (const std::exception& e) {
        // The page misses one drawing; the cycle itself has gone out already.
        ++view_cost_.failures;
        last_view_ = {{"type", "view"}, {"seq", context.seq}, {"empty", true}};
        if (view_cost_.failures == 1 || view_cost_.failures % 100 == 0) {
            spdlog::warn("http: the view of cycle {} could not be built ({} so far): {}",
                         context.seq, view_cost_.failures, e.what());
        }
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    view_build_s_.Observe(s);
    view_cost_.last_ms = s * 1e3;
    view_cost_.max_ms = std::max(view_cost_.max_ms, view_cost_.last_ms);
}

void WebWiring::M8Packet(int64_t t_ns, std::span<const uint8_t> packet) {
    if (ring_) {
        ring_->M8Packet(t_ns, packet);
    }
}

void WebWiring::M8Disconnected(int64_t t_ns) {
    if (ring_) {
        ring_->M8Disconnected(t_ns);
    }
}

void WebWiring::PtRead(pt::Table table,
                       uint16_t start,
                       std::span<const uint16_t> words,
                       int64_t request_ns,
                       int64_t response_ns) {
    if (ring_) {
        ring_->PtRead(table, start, words, request_ns, response_ns);
    }
}

void WebWiring::Tick(int64_t now_ns, bool fault) {
    if (!ring_) {
        return;
    }
    if (fault && !fault_) {
        ring_->Trigger(web::RingTrigger::kFault, now_ns);
    }
    fault_ = fault;
    ring_->Tick(now_ns);
    NoteRing(now_ns);
}

// The ring's news in the log: a trigger taken, a set saved, writes failing (at most once a
// minute: a full disk fails every tick).
void WebWiring::NoteRing(int64_t now_ns) {
    const web::RecordRingStats& s = ring_->stats();
    if (s.triggers > logged_triggers_) {
        logged_triggers_ = s.triggers;
        spdlog::info("record.ring: triggered; the ring is saved in {:.0f} s",
                     cfg_.record.ring.trigger_after_s);
    }
    if (s.saves > logged_saves_) {
        logged_saves_ = s.saves;
        const json saved = ring_->SavedJson();
        if (!saved.empty()) {
            const json& last = saved.back();
            spdlog::info("record.ring: saved '{}' ({:.1f} MiB) in {}/saved/",
                         last.value("name", std::string()), MiB(last.value("bytes", uint64_t{0})),
                         cfg_.record.ring.dir);
        }
    }
    if (s.write_failures > logged_write_failures_ &&
        now_ns - last_failure_log_ns_ >= 60'000'000'000) {
        spdlog::error("record.ring: {} write(s) failed, {} bytes dropped in all: {}",
                      s.write_failures, s.bytes_dropped, s.last_error);
        logged_write_failures_ = s.write_failures;
        last_failure_log_ns_ = now_ns;
    }
}

ControlReply WebWiring::SaveRing(const json& request, int64_t now_ns) {
    std::string name;
    if (request.is_object() && request.contains("name")) {
        if (!request["name"].is_string()) {
            return {false, "bad_request", "\"name\" must be a string", json::object()};
        }
        name = request["name"].get<std::string>();
    } else {
        name = RingSaveName("manual", now_ns);
    }
    return SaveRingAs(name, now_ns);
}

ControlReply WebWiring::SaveRingAs(const std::string& name, int64_t now_ns) {
    if (!ring_) {
        return {false, "unavailable",
                mode_ == WebMode::kRun ? "record.ring.enabled is false: there is no ring to save"
                                       : "a replay has no recording ring",
                json::object()};
    }
    const web::RingSaveResult r = ring_->Save(name, now_ns);
    NoteRing(now_ns);
    if (!r.ok) {
        return {false, r.bad_name ? "bad_request" : "failed",
                "save_ring '" + name + "': " + r.error, json::object()};
    }
    ControlReply ok;
    ok.data = {
        {"saved", true}, {"name", r.name}, {"dir", r.dir}, {"files", r.files}, {"bytes", r.bytes}};
    return ok;
}

json WebWiring::FullStatus() const {
    json s = status_ ? status_() : json::object();
    AddStatus(s);
    return s;
}

void WebWiring::AddStatus(json& status) const {
    if (!status.is_object()) {
        status = json::object();
    }
    if (http_) {
        json h = http_->StatsJson();
        h["port"] = http_->port();
        h["view"] = {{"views", view_cost_.views},           {"failures", view_cost_.failures},
                     {"last_ms", view_cost_.last_ms},       {"max_ms", view_cost_.max_ms},
                     {"last_bytes", view_cost_.last_bytes}, {"max_bytes", view_cost_.max_bytes}};
        status["http"] = std::move(h);
    }
    if (ring_) {
        status["record"]["ring"] = ring_->StatsJson();
    }
}

std::string WebWiring::Metrics() const {
    web::MetricsSnapshot m;
    m.version = Version();
    m.build = Build();
    cycle_metrics_.Fill(m);
    web::FillFromStatus(FullStatus(), m);
    m.views_enabled = http_ != nullptr;
    m.view_build_s = view_build_s_;
    m.view_bytes = view_cost_.last_bytes;
    return web::RenderMetrics(m);
}

}  // namespace hatch::daemon
