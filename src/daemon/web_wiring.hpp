// What `hatchd run` and `hatchd replay --serve` show beyond the JSON socket
// (src/daemon/web/README.md): the commissioning page with its server-sent events, /metrics, the
// JSON views and the token-gated actions, and, in `run`, the black-box recording ring. One
// object, owned by the daemon and fed from its loop at the points where the daemon already
// records (packets, PT reads, a lost link), after every cycle and on every tick. The page's
// actions call the daemon's own command handlers, so a button does exactly what the JSON
// command of the same name does.
//
// Cost on the data path: with the page off and the ring off every hook returns at its first
// test. The page's view of a scan is built once per cycle, after T2 was measured and after the
// cycle went to the PLC (Modbus and the JSON socket); how long it takes is measured and shown
// (status "http"."view", /metrics hatchd_view_build_seconds).
#pragma once

// Boost 1.74 asio uses std::exchange without including <utility> under C++20.
#include <utility>

#include "config.hpp"
#include "cycle_json.hpp"
#include "hatch/pipeline.hpp"
#include "json_server.hpp"
#include "web/cycle_history.hpp"
#include "web/http_server.hpp"
#include "web/metrics.hpp"
#include "web/record_ring.hpp"

#include <boost/asio/io_context.hpp>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>

namespace hatch::daemon {

enum class WebMode : uint8_t {
    kRun,     ///< the live daemon: the page, metrics, actions and the ring
    kReplay,  ///< replay --serve: the page and metrics of a capture; no ring, no motion
};

/// What building the page's views has cost (the loop's time, once per cycle).
struct ViewCost {
    uint64_t views = 0;
    uint64_t failures = 0;  ///< views that could not be built (counted; the cycle went out)
    double last_ms = 0.0, max_ms = 0.0;
    uint64_t last_bytes = 0, max_bytes = 0;
};

class WebWiring {
  public:
    using StatusFn = std::function<nlohmann::json()>;
    using CommandFn = std::function<ControlReply(const nlohmann::json& body)>;

    /// Opens the page's socket (config.http.enabled) and, in kRun, the ring
    /// (config.record.ring.enabled). `config` must outlive this object: the page shows it as it
    /// was loaded (what commands change at run time, the platform's pose, is in `status`).
    /// @throw std::invalid_argument naming the key, std::runtime_error naming the address or the
    /// folder that failed: nothing has started then.
    WebWiring(boost::asio::io_context& io, const DaemonConfig& config, WebMode mode);
    ~WebWiring();
    WebWiring(const WebWiring&) = delete;
    WebWiring& operator=(const WebWiring&) = delete;

    /// The daemon's `status` with its "clients" part; "http" and "record"."ring" are added
    /// here. Set before Start.
    void SetStatus(StatusFn status);
    /// The daemon's clock (UNIX ns), for saves the page asks for; the system clock by default.
    void SetClock(std::function<int64_t()> now_ns);
    /// POST /api/actions/<action> runs `command` with the request's body ("scan", "stop", ...).
    void SetCommand(const std::string& action, CommandFn command);

    void Start();
    /// Closes the page's connections and the ring's streams at now_ns. Idempotent.
    void Stop(int64_t now_ns);

    /// After the cycle went to the PLC: the page's cycle and view events, the history, the
    /// metrics, and a not-found trigger for the ring. The pipeline must still hold the scan.
    void OnCycle(const nlohmann::json& cycle,
                 const HatchPipeline& pipeline,
                 const CycleResult& result,
                 const CycleContext& context,
                 int64_t now_ns);

    // The ring's feed: what `hatchd record` records, with the same times.
    bool wants_pt_reads() const { return ring_ != nullptr; }
    void M8Packet(int64_t t_ns, std::span<const uint8_t> packet);
    void M8Disconnected(int64_t t_ns);
    void PtRead(pt::Table table,
                uint16_t start,
                std::span<const uint16_t> words,
                int64_t request_ns,
                int64_t response_ns);
    /// From the loop's tick: writes the ring, and a rising `fault` (the PLC's fault bit: a link
    /// down, sweeps failing) triggers a save.
    void Tick(int64_t now_ns, bool fault);

    /// `save_ring`: {"name": "..."} (optional: "manual-<UTC time>" when absent).
    ControlReply SaveRing(const nlohmann::json& request, int64_t now_ns);
    ControlReply SaveRingAs(const std::string& name, int64_t now_ns);

    /// Adds "http" (with "view") and "record"."ring" to a status object.
    void AddStatus(nlohmann::json& status) const;
    /// GET /metrics.
    std::string Metrics() const;

    bool http_enabled() const { return http_ != nullptr; }
    bool ring_enabled() const { return ring_ != nullptr; }
    uint16_t http_port() const;
    const ViewCost& view_cost() const { return view_cost_; }

  private:
    nlohmann::json FullStatus() const;
    void NoteRing(int64_t now_ns);

    const DaemonConfig& cfg_;
    WebMode mode_;
    std::function<int64_t()> now_;
    std::unique_ptr<web::HttpServer> http_;
    std::unique_ptr<web::RecordRing> ring_;
    StatusFn status_;
    web::CycleHistory history_;
    web::CycleMetrics cycle_metrics_;
    web::Histogram view_build_s_;
    ViewCost view_cost_;
    nlohmann::json last_cycle_, last_view_;
    bool fault_ = true;  // the links are down at start: only a fault after health counts
    bool stopped_ = false;
    // What the log has said of the ring (triggers, saves and failures are logged once each).
    uint64_t logged_saves_ = 0, logged_triggers_ = 0, logged_write_failures_ = 0;
    int64_t last_failure_log_ns_ = 0;
};

/// "<prefix>-<UTC yyyymmddThhmmssZ>" for a UNIX time in ns: a name the ring accepts.
std::string RingSaveName(const std::string& prefix, int64_t unix_ns);

}  // namespace hatch::daemon
