#include "live.hpp"

#include "control_handlers.hpp"
#include "cycle_json.hpp"
#include "engine_config.hpp"
#include "hatch/m8/net.hpp"
#include "hatch/pt/poller.hpp"
#include "health_monitor.hpp"
#include "plc_control.hpp"
#include "plc_modbus.hpp"
#include "plc_registers.hpp"
#include "record.hpp"
#include "scan_controller.hpp"
#include "scan_engine.hpp"
#include "status_json.hpp"
#include "version.hpp"
#include "web_wiring.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <optional>
#include <random>
#include <vector>

namespace hatch::daemon {
namespace asio = boost::asio;
using nlohmann::json;

namespace {

int64_t RealtimeNs() {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

int64_t SteadyNs() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

// A PLC tells a restart from a repeat by this: new at every start, never 0.
uint32_t NewRunId() {
    std::random_device rd;
    uint32_t id = 0;
    while (id == 0) {
        id = static_cast<uint32_t>(rd());
    }
    return id;
}

}  // namespace

struct LiveDaemon::Impl : std::enable_shared_from_this<Impl> {
    Impl(asio::io_context& io_, const DaemonConfig& config, LiveOptions options)
        : io(io_),
          cfg(config),
          opt(std::move(options)),
          offset_ns(RealtimeNs() - pt::MonotonicNowNs()),
          tick(io_),
          warn(config.log.warn_interval_s),
          health(config.log.warn_interval_s),
          run_id(NewRunId()) {}

    int64_t Now() const { return pt::MonotonicNowNs() + offset_ns; }

    void Build();
    void Start();
    void Stop();
    void OnTick();
    void OnPacket(std::span<const uint8_t> p, int64_t host_rx_monotonic_ns);
    void OnM8Link(m8::LinkState s);
    void OnPoll(pt::PtSample s, pt::PtReading reading);
    void OnCycle(const CycleResult& r, const CycleContext& c);
    void Submit(std::optional<pt::PtCommand> command);
    json Status() const;
    void OnPlcCommand(const PlcCommand& c);
    void PublishPlc();
    uint16_t PlcStatusBits() const;
    bool M8Ok() const;
    bool PtOk() const;
    std::string StatusLine() const;

    asio::io_context& io;
    const DaemonConfig cfg;  // as loaded: what commands change lives in `control`
    LiveOptions opt;
    int64_t offset_ns;  // UNIX − CLOCK_MONOTONIC, fixed at start
    // world.platform.source modbus; both fixed at Build, read by the poller thread.
    std::shared_ptr<bool> alive = std::make_shared<bool>(true);

    std::unique_ptr<ScanEngine> engine;
    std::unique_ptr<ScanController> controller;
    std::unique_ptr<pt::Poller> poller;
    std::shared_ptr<m8::TcpClient> tcp;
    std::shared_ptr<m8::UdpReceiver> udp;
    uint16_t udp_port = 0;
    std::unique_ptr<JsonServer> server;
    std::unique_ptr<PlcModbusServer> plc;
    plc::RegisterImage plc_image;  // the loop's master copy; the PLC thread serves copies
    uint16_t heartbeat = 0;
    std::unique_ptr<Recorder> recorder;
    // The page, /metrics and the recording ring (web_wiring.hpp): their state lives there.
    std::unique_ptr<WebWiring> web;
    // What the control commands do (JSON, page, PLC), and the platform pose they set.
    std::unique_ptr<ControlHandlers> control;
    asio::steady_timer tick;
    // The event warnings' limit (a link lost, a queue full); the counters' are the monitor's.
    WarnLimiter warn;
    HealthMonitor health;
    uint32_t run_id;

    bool running = false;
    bool m8_connected = false;
    bool gap_pending = false;  // the next M8 packet starts a new connection
    int64_t last_packet_ns = 0;
    uint64_t seq = 0;
    int64_t started_ns = 0;
    // The newest cycle as published (its age is worked out when status asks: last_cycle_ns).
    LastCycleStatus last_cycle;
    int64_t last_cycle_ns = 0;
};

void LiveDaemon::Impl::Build() {
    engine = std::make_unique<ScanEngine>(
        EngineConfigFrom(cfg),
        [this](const CycleResult& r, const CycleContext& c) { OnCycle(r, c); }, SteadyNs);
    controller = std::make_unique<ScanController>(cfg.pt.registers, cfg.scan, cfg.pt.commander,
                                                  cfg.pt.poller.stale_after_ns);
    if (!opt.record_path.empty()) {
        recorder = std::make_unique<Recorder>(cfg, opt.record_path);
    }
    web = std::make_unique<WebWiring>(io, cfg, WebMode::kRun);
    web->SetClock([this] { return Now(); });
    control = std::make_unique<ControlHandlers>(
        cfg, *engine, *controller, *web, warn,
        ControlHooks{[this] { return Now(); },
                     [this](std::optional<pt::PtCommand> c) { Submit(std::move(c)); },
                     [this] { PublishPlc(); }});

    // The poller thread only posts: everything else happens on the loop (one thread runs the data
    // path).
    std::weak_ptr<bool> alive_w = alive;
    poller = std::make_unique<pt::Poller>(
        pt::RegisterMap(cfg.pt.registers), cfg.pt.poller,
        [this, alive_w](const pt::PtSample& s, const pt::PtReading& reading) {
            asio::post(io, [this, alive_w, s, reading] {
                if (auto a = alive_w.lock(); a && *a) {
                    OnPoll(s, reading);
                }
            });
        },
        [this, alive_w](uint64_t id, bool ok, int error) {
            asio::post(io, [this, alive_w, id, ok, error] {
                if (auto a = alive_w.lock(); a && *a) {
                    controller->OnCommandResult(id, ok, error);
                }
            });
        });
    if (recorder || web->wants_pt_reads()) {
        poller->SetExchangeCallback([this, alive_w](const pt::ReadExchange& x) {
            std::vector<uint16_t> words(x.words.begin(), x.words.end());
            asio::post(io,
                       [this, alive_w, table = x.table, start = x.start, words = std::move(words),
                        t0 = x.request_ns + offset_ns, t1 = x.response_ns + offset_ns] {
                           if (auto a = alive_w.lock(); a && *a) {
                               if (recorder) {
                                   recorder->PtRead(table, start, words, t0, t1);
                               }
                               web->PtRead(table, start, words, t0, t1);
                           }
                       });
        });
    }

    if (cfg.lidar.transport == LidarTransport::kTcp) {
        tcp = m8::TcpClient::Create(
            io, cfg.lidar.tcp, [this](std::span<const uint8_t> p, int64_t t) { OnPacket(p, t); },
            [this](m8::LinkState s) { OnM8Link(s); });
    } else {
        udp = m8::UdpReceiver::Create(
            io, cfg.lidar.udp, [this](std::span<const uint8_t> p, int64_t t) { OnPacket(p, t); });
        const m8::UdpOpenStatus st = udp->Open();
        udp_port = st.bound_port;
        if (st.rcvbuf_clamped) {
            spdlog::warn(
                "lidar.udp: SO_RCVBUF {} bytes asked, {} granted: raise net.core.rmem_max or "
                "packets will be lost under load",
                st.requested_rcvbuf_bytes, st.actual_rcvbuf_bytes);
        }
    }

    if (cfg.server.enabled) {
        server = std::make_unique<JsonServer>(io, cfg.server);
        server->SetStatusProvider([this] { return Status(); });
        // The control commands (control_handlers.hpp): each needs the token when one is set.
        server->SetScanHandler([this](const json&) { return control->Scan(); });
        server->SetPlatformHandler(
            [this](const PlatformUpdate& u) { return control->SetPlatform(u); });
        server->SetCommandHandler(
            "debug_images", [this](const json&) { return control->DebugImages(); }, true);
        server->SetCommandHandler(
            "stop", [this](const json&) { return control->Stop(); }, true);
        server->SetCommandHandler(
            "inhibit", [this](const json&) { return control->Inhibit(); }, true);
        server->SetCommandHandler(
            "resume", [this](const json&) { return control->Resume(); }, true);
        server->SetCommandHandler(
            "save_ring", [this](const json& r) { return control->SaveRing(r); }, true);
        server->SetLogHandler(
            [this](const std::string& line) { warn.Warn("json.auth", Now(), "{}", line); });
    }

    // The page's status is the JSON one, clients included; its buttons are the JSON commands.
    web->SetStatus([this] {
        json s = Status();
        if (server) {
            s["clients"] = server->ClientsJson();
        }
        return s;
    });
    web->SetCommand("scan", [this](const json&) { return control->Scan(); });
    web->SetCommand("stop", [this](const json&) { return control->Stop(); });

    if (cfg.plc.modbus.enabled) {
        // The PLC thread only posts: the command runs on the loop like a JSON one.
        plc =
            std::make_unique<PlcModbusServer>(cfg.plc.modbus, [this, alive_w](const PlcCommand& c) {
                asio::post(io, [this, alive_w, c] {
                    if (auto a = alive_w.lock(); a && *a) {
                        OnPlcCommand(c);
                    }
                });
            });
        plc::EncodeCycle(json::object(), run_id, cfg.plc.modbus.word_order, plc_image);
    }
}

void LiveDaemon::Impl::OnPlcCommand(const PlcCommand& c) {
    plc::EncodeCommandDone(c.seq, control->OnPlcCommand(c), plc_image);
    PublishPlc();
}

bool LiveDaemon::Impl::M8Ok() const {
    if (tcp) {
        return tcp->status().state == m8::LinkState::kConnected;
    }
    return last_packet_ns != 0 && Now() - last_packet_ns < 1'000'000'000;
}

bool LiveDaemon::Impl::PtOk() const {
    return poller->Stats().state == pt::LinkState::kConnected;
}

uint16_t LiveDaemon::Impl::PlcStatusBits() const {
    PlcStatusInputs in;
    in.running = running;
    in.m8_ok = M8Ok();
    in.pt_ok = PtOk();
    in.controller_state = controller->state();
    in.engine_accumulating = engine->accumulating();
    in.last_cycle_valid = last_cycle.valid;
    in.stopped = controller->stopped();
    in.inhibited = controller->inhibited();
    in.allow_control = cfg.plc.modbus.allow_control;
    return daemon::PlcStatusBits(in);
}

void LiveDaemon::Impl::PublishPlc() {
    if (!plc) {
        return;
    }
    plc::HeaderState h;
    h.heartbeat = heartbeat;
    h.status_bits = PlcStatusBits();
    h.controller_state = static_cast<uint16_t>(controller->state());
    h.run_id = run_id;
    h.uptime_s = static_cast<uint32_t>(std::max<int64_t>(0, Now() - started_ns) / 1'000'000'000);
    plc::EncodeHeader(h, cfg.plc.modbus.word_order, plc_image);
    plc->Publish(plc_image);
}

void LiveDaemon::Impl::Start() {
    if (running) {
        return;
    }
    running = true;
    started_ns = Now();
    if (server) {
        server->Start();
    }
    web->Start();
    if (plc) {
        PublishPlc();
        plc->Start();
    }
    if (tcp) {
        tcp->Start();
    }
    if (udp) {
        udp->Start();
    }
    poller->Start();
    OnTick();
}

void LiveDaemon::Impl::Stop() {
    if (!running) {
        return;
    }
    running = false;
    tick.cancel();
    poller->Stop();  // joins: no sample is posted after this
    if (tcp) {
        tcp->Stop();
    }
    if (udp) {
        udp->Stop();
    }
    if (server) {
        server->Stop();
    }
    if (plc) {
        plc->Stop();
    }
    web->Stop(Now());
    if (recorder) {
        recorder->Close(Now());
        const RecorderStats& r = recorder->stats();
        if (r.failed) {
            spdlog::error("record: {}", r.error);
        } else {
            spdlog::info("record: {}: {} M8 packets in {} stream(s), {} PT reads, {} frames",
                         recorder->path(), r.m8_packets, r.m8_streams, r.pt_reads, r.frames);
        }
    }
}

void LiveDaemon::Impl::OnTick() {
    if (!running) {
        return;
    }
    const int64_t now = Now();
    engine->OnTick(now);
    Submit(controller->OnTick(now));
    std::optional<M8TcpHealth> m8_tcp;
    if (tcp) {
        m8_tcp = M8TcpHealth{tcp->status(), cfg.lidar.tcp.host, cfg.lidar.tcp.port};
    }
    const bool pt_state_changed = health.Check(now, engine->status(), m8_tcp, poller->Stats(),
                                               recorder ? &recorder->stats() : nullptr);
    if (pt_state_changed && opt.on_status) {
        opt.on_status(StatusLine());  // the status line names the PT link's state
    }
    // The heartbeat counts loop ticks: it stops when the loop does, not just the PLC thread.
    ++heartbeat;
    PublishPlc();
    // A fault as the PLC's status bit has it (a link down, sweeps failing) saves the ring.
    web->Tick(now, (PlcStatusBits() & plc::kFault) != 0);
    if (recorder) {
        recorder->Flush();
    }
    if (opt.on_tick) {
        opt.on_tick();
    }
    tick.expires_after(std::chrono::milliseconds(opt.tick_ms));
    tick.async_wait(
        [this, alive_w = std::weak_ptr<bool>(alive)](const boost::system::error_code& ec) {
            if (auto a = alive_w.lock(); !ec && a && *a) {
                OnTick();
            }
        });
}

void LiveDaemon::Impl::OnPacket(std::span<const uint8_t> p, int64_t host_rx_monotonic_ns) {
    const int64_t t = host_rx_monotonic_ns + offset_ns;
    last_packet_ns = t;
    if (gap_pending) {
        // A new connection: what the sensor sent in between is lost (replay sees the same gap
        // at the new stream's first packet).
        gap_pending = false;
        engine->OnStreamGap(0, t);
    }
    if (recorder) {
        recorder->M8Packet(t, p);
    }
    web->M8Packet(t, p);
    engine->OnPacket(p, t);
}

void LiveDaemon::Impl::OnM8Link(m8::LinkState s) {
    const bool was = m8_connected;
    m8_connected = s == m8::LinkState::kConnected;
    if (was && !m8_connected) {
        gap_pending = true;
        if (recorder) {
            recorder->M8Disconnected(Now());
        }
        web->M8Disconnected(Now());
        warn.Warn("m8.link", Now(), "m8: connection to {}:{} lost; reconnecting",
                  cfg.lidar.tcp.host, cfg.lidar.tcp.port);
    } else if (!was && m8_connected) {
        warn.Info("m8.connected", Now(), "m8: connected to {}:{}", cfg.lidar.tcp.host,
                  cfg.lidar.tcp.port);
    }
    if (was != m8_connected && opt.on_status) {
        opt.on_status(StatusLine());
    }
}

void LiveDaemon::Impl::OnPoll(pt::PtSample s, pt::PtReading reading) {
    // The poller's CLOCK_MONOTONIC stamps as the daemon's clock, which a recording holds: then
    // into the engine as replay hands a recorded poll over.
    s.t_ns += offset_ns;
    if (reading.platform_t_ns != 0) {
        reading.platform_t_ns += offset_ns;
    }
    (void)FeedPoll(*engine, cfg, reading, s);
    Submit(controller->OnSample(s));
}

void LiveDaemon::Impl::Submit(std::optional<pt::PtCommand> command) {
    if (command && !poller->Submit(std::move(*command))) {
        controller->OnSubmitFailed();
        warn.Warn("pt.queue", Now(), "pt: command queue full; a sweep command was dropped");
    }
}

void LiveDaemon::Impl::OnCycle(const CycleResult& r, const CycleContext& c) {
    CycleContext ctx = c;
    ctx.seq = ++seq;
    control->OnCycle(r, ctx.seq);
    json cycle = CycleToJson(r, ctx);
    // Beside seq: a PLC that sees seq go back to 1 with a new run_id knows hatchd restarted.
    cycle["run_id"] = run_id;
    last_cycle.seq = ctx.seq;
    last_cycle_ns = Now();
    last_cycle.found = cycle.value("found", false);
    last_cycle.reason = cycle.value("reason", std::string());
    last_cycle.valid = ctx.result && ctx.result->valid;
    last_cycle.result_reason = ctx.result ? ctx.result->reason : std::string("no answer");
    // The PLC's registers first, from this very object: by the time the JSON line is on its
    // way the same answer is on Modbus.
    if (plc) {
        plc::EncodeCycle(cycle, run_id, cfg.plc.modbus.word_order, plc_image);
        PublishPlc();
    }
    if (server) {
        server->Publish(cycle);
    }
    // The page after the PLC and the JSON socket: its view costs the loop a few ms.
    web->OnCycle(cycle, engine->pipeline(), r, ctx, Now());
    const std::string answer = last_cycle.valid ? std::string("answer valid")
                                                : "answer not valid: " + last_cycle.result_reason;
    if (last_cycle.found) {
        spdlog::info("cycle {}: found, size {:.2f} x {:.2f} m, t2 {:.3f} ms; {}", ctx.seq,
                     cycle["size_m"][0].get<double>(), cycle["size_m"][1].get<double>(),
                     cycle["t2_ms"].get<double>(), answer);
    } else {
        spdlog::info("cycle {}: not found: {}; {}", ctx.seq, last_cycle.reason, answer);
    }
    if (opt.on_cycle) {
        opt.on_cycle(cycle);
    }
    if (opt.on_status) {
        opt.on_status(StatusLine());
    }
}

std::string LiveDaemon::Impl::StatusLine() const {
    const pt::PollerStats p = poller->Stats();
    std::string m8 =
        tcp ? m8::LinkStateName(tcp->status().state) : LidarTransportName(LidarTransport::kUdp);
    std::string line = fmt::format("m8 {}, pt {}, {} cycles", m8, pt::LinkStateName(p.state),
                                   engine->status().cycles);
    if (last_cycle.seq > 0) {
        line += last_cycle.found
                    ? fmt::format(", last #{} found", last_cycle.seq)
                    : fmt::format(", last #{} not found: {}", last_cycle.seq, last_cycle.reason);
    }
    return line;
}

json LiveDaemon::Impl::Status() const {
    const int64_t now = Now();
    const ScanEngineStatus& e = engine->status();
    json m8j;
    if (tcp) {
        m8j =
            M8TcpJson(tcp->status(), cfg.lidar.tcp.host + ":" + std::to_string(cfg.lidar.tcp.port));
    } else {
        m8j = M8UdpJson(udp->status(), udp_port, last_packet_ns == 0 ? -1 : now - last_packet_ns);
    }
    AddM8ChainJson(m8j, e);

    const pt::PollerStats p = poller->Stats();
    const double sample_age_s =
        p.last_sample_ns == 0 ? -1.0
                              : static_cast<double>(now - (p.last_sample_ns + offset_ns)) * 1e-9;
    const json ptj =
        PtJson(p, std::string(NameOf(pt::kLinkKindNames, cfg.pt.poller.link)), sample_age_s, e);

    const json platform = PlatformJson(cfg.world.platform_source, engine->platform_track(),
                                       e.platform, control->platform().xyz_m, now);

    LastCycleStatus last = last_cycle;
    last.age_s = last_cycle_ns == 0 ? -1.0 : static_cast<double>(now - last_cycle_ns) * 1e-9;
    last.debug_images_written = control->debug_images_written();
    last.debug_images_failed = control->debug_images_failed();
    const json pipeline = PipelineJson(e, engine->accumulating(), last);
    json out = {{"run_id", run_id},
                {"version", hatch::daemon::Version()},
                {"build", hatch::daemon::Build()},
                {"uptime_s", static_cast<double>(now - started_ns) * 1e-9},
                {"m8", m8j},
                {"pt", ptj},
                {"scan", controller->StatusJson()},
                {"platform", platform},
                {"pipeline", pipeline}};
    if (plc) {
        out["plc"] = {{"modbus", plc->StatsJson()}};
    }
    web->AddStatus(out);
    if (recorder) {
        // Beside the ring's part, when there is a ring.
        out["record"].update(RecorderJson(recorder->path(), recorder->stats()));
    }
    return out;
}

// ---------------------------------------------------------------- LiveDaemon

LiveDaemon::LiveDaemon(asio::io_context& io, const DaemonConfig& config, LiveOptions options)
    : impl_(std::make_shared<Impl>(io, config, std::move(options))) {
    impl_->Build();
}

LiveDaemon::~LiveDaemon() {
    try {
        impl_->Stop();
    } catch (...) {  // a destructor must not throw; Stop logs what went wrong
    }
    *impl_->alive = false;
}

void LiveDaemon::Start() {
    impl_->Start();
}

void LiveDaemon::Stop() {
    impl_->Stop();
}

json LiveDaemon::Status() const {
    return impl_->Status();
}

uint16_t LiveDaemon::json_port() const {
    return impl_->server ? impl_->server->port() : 0;
}

uint16_t LiveDaemon::m8_udp_port() const {
    return impl_->udp_port;
}

uint16_t LiveDaemon::plc_port() const {
    return impl_->plc ? impl_->plc->port() : 0;
}

uint16_t LiveDaemon::http_port() const {
    return impl_->web ? impl_->web->http_port() : 0;
}

uint32_t LiveDaemon::run_id() const {
    return impl_->run_id;
}

}  // namespace hatch::daemon
