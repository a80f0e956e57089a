// The PLC side end to end, live on loopback: hatch-sim serves the M8 and the PT in real time,
// hatchd's LiveDaemon sweeps, and the PLC's Modbus/TCP block is read while the JSON socket
// sends the same cycles. Checks what a crane engineer would: the registers say what the JSON
// `result` says, a new result is on Modbus within 1 ms of the JSON cycle object, a PLC's stop
// stops the sweep and is acknowledged, and a 100 Hz poll of the whole block costs under 1 % of
// a core. Clients: pymodbus (tests/daemon/plc_client.py), the documented gateway example
// (tools/hatchctl/plc-gateway.py), and libmodbus for the sub-millisecond timing. The suite is
// `Live` like live_test's: under a sanitizer these real-time runs are checked for reports only
// (tools/run-sanitizers.sh), their timing is asserted in the normal run.
#include "json_schema.hpp"
#include "live_harness.hpp"
#include "plc_registers.hpp"
#include "shell.hpp"

#include <modbus.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace hatch::daemon {
namespace {

using ::hatch::test::HavePymodbus;
using nlohmann::json;
using test::JsonClient;
using test::LiveRun;
using Clock = std::chrono::steady_clock;
namespace p = plc;

const std::string kToken = "s3cret";
const std::string kSource = HATCH_SOURCE_DIR;

std::pair<std::string, int> Shell(const std::string& cmd) {
    return ::hatch::test::Shell(cmd, ::hatch::test::Stderr::kMerged);
}

json Python(const std::string& args) {
    const auto [out, code] =
        Shell("/usr/bin/python3 " + kSource + "/tests/daemon/plc_client.py " + args);
    EXPECT_EQ(code, 0) << args << "\n" << out;
    // pymodbus may log to stderr (merged here): the JSON is the last line.
    const auto nl = out.find_last_of('\n', out.size() >= 2 ? out.size() - 2 : 0);
    json j = json::parse(nl == std::string::npos ? out : out.substr(nl + 1), nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << out;
    return j;
}

void WithPlc(DaemonConfig& c, sim::LiveServer&) {
    c.plc.modbus.enabled = true;
    c.plc.modbus.port = 0;
    c.plc.modbus.allow_control = true;
    c.server.control_token = kToken;
}

// Reads the header and the integer block as fast as libmodbus goes, notes when each seq was
// first seen, and counts reads whose copies of the seq or run id disagree (a torn read).
class SeqWatcher {
  public:
    explicit SeqWatcher(uint16_t port) {
        ctx_ = modbus_new_tcp("127.0.0.1", port);
        modbus_set_slave(ctx_, 1);
        ok_ = ctx_ != nullptr && modbus_connect(ctx_) == 0;
        thread_ = std::thread([this] { Run(); });
    }
    ~SeqWatcher() {
        done_ = true;
        thread_.join();
        modbus_close(ctx_);
        modbus_free(ctx_);
    }
    bool ok() const { return ok_; }
    std::optional<Clock::time_point> FirstSeen(uint32_t seq) {
        const std::lock_guard<std::mutex> lock(mu_);
        const auto it = first_seen_.find(seq);
        return it == first_seen_.end() ? std::nullopt : std::optional(it->second);
    }
    uint64_t reads() const { return reads_; }
    uint64_t torn() const { return torn_; }
    /// Reads sent in [from, to): how many, and how many of them returned a seq below `seq`.
    std::pair<std::size_t, std::size_t> SentBetween(Clock::time_point from,
                                                    Clock::time_point to,
                                                    uint32_t seq) {
        const std::lock_guard<std::mutex> lock(mu_);
        std::size_t n = 0, older = 0;
        for (const auto& [t, s] : reads_log_) {
            if (t >= from && t < to) {
                ++n;
                older += s < seq ? 1 : 0;
            }
        }
        return {n, older};
    }

  private:
    void Run() {
        // The header and the whole integer block in one request, as a PLC reads them: the
        // three copies of the seq and the two of the run id must agree in every read.
        uint16_t regs[120];
        const auto u32 = [&regs](int i) {
            return (static_cast<uint32_t>(regs[i]) << 16) | regs[i + 1];
        };
        while (ok_ && !done_) {
            const auto sent = Clock::now();
            if (modbus_read_registers(ctx_, 0, 120, regs) != 120) {
                continue;
            }
            const auto t = Clock::now();
            ++reads_;
            const uint32_t seq = u32(6);
            if (u32(18) != seq || u32(118) != seq || u32(4) != u32(16)) {
                ++torn_;
            }
            const std::lock_guard<std::mutex> lock(mu_);
            first_seen_.emplace(seq, t);
            reads_log_.emplace_back(sent, seq);
        }
    }
    modbus_t* ctx_ = nullptr;
    bool ok_ = false;
    std::atomic<bool> done_{false};
    std::atomic<uint64_t> reads_{0};
    std::atomic<uint64_t> torn_{0};
    std::mutex mu_;
    std::map<uint32_t, Clock::time_point> first_seen_;
    std::vector<std::pair<Clock::time_point, uint32_t>> reads_log_;
    std::thread thread_;
};

// The next cycle line on `client` within `timeout`, with its arrival time.
std::optional<std::pair<json, Clock::time_point>> NextCycle(JsonClient& client,
                                                            std::chrono::seconds timeout) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
        if (auto j = client.Read(std::chrono::seconds(1)); j && j->value("type", "") == "cycle") {
            return std::make_pair(*j, Clock::now());
        }
    }
    return std::nullopt;
}

int32_t Mm(const json& v) {
    return static_cast<int32_t>(std::lround(v.get<double>() * 1000.0));
}

// The corner of `list` whose edges are `edges` (the map's fixed slots), in mm.
json CornerMm(const json& result, const char* key, const std::string& edges) {
    for (std::size_t i = 0; i < 4; ++i) {
        if (result["corner_edges"][i] == edges) {
            return {Mm(result[key][i][0]), Mm(result[key][i][1])};
        }
    }
    return nullptr;
}

// Every reply and cycle of the live daemon is checked against docs/json-schema/.
void ExpectSchema(const json& value, const std::string& def) {
    static const test::SchemaSet schemas(kSource + "/docs/json-schema");
    const std::string ref =
        def == "cycle" ? "cycle.schema.json" : "reply.schema.json#/$defs/" + def;
    std::string errors;
    for (const std::string& e : schemas.Validate(value, ref)) {
        errors += "\n  " + e;
    }
    EXPECT_TRUE(errors.empty()) << def << ": " << value.dump().substr(0, 400) << errors;
}

json Status(LiveRun& run) {
    const std::optional<json> r = run.Ask({{"cmd", "status"}});
    if (r) {
        ExpectSchema(*r, "status");
    }
    return r ? (*r)["status"] : json();
}

std::optional<json> AskChecked(LiveRun& run, const json& request, const std::string& def) {
    std::optional<json> r = run.Ask(request);
    if (r) {
        ExpectSchema(*r, def);
    }
    return r;
}

TEST(Live, PlcModbusSaysWhatTheJsonSaysWithinAMillisecondAndAStopHoldsTheSweeps) {
    if (!HavePymodbus()) {
        GTEST_SKIP() << "python3-pymodbus is not installed (tools/install-deps.sh)";
    }
    sim::LiveConfig lc;
    lc.m8_port = 0;
    lc.pt_port = 0;
    lc.device_info_port = -1;
    LiveRun run(lc, {}, WithPlc);
    const uint16_t port = run.daemon().plc_port();
    ASSERT_NE(port, 0);
    const std::string P = " --port " + std::to_string(port);
    SeqWatcher watcher(port);
    ASSERT_TRUE(watcher.ok());
    JsonClient& json_client = run.client();
    ASSERT_TRUE(json_client.Connect(run.daemon().json_port()));
    ASSERT_TRUE(json_client.Ask({{"cmd", "subscribe"}}).has_value());

    // Three cycles. "Visible on Modbus within 1 ms of the JSON cycle object": every read a PLC
    // sends from 1 ms after the JSON line arrived on returns that cycle (checked on the reads
    // sent in the next 2 s; a starved watcher thread sends fewer but never falsifies it). The
    // lag of the first read that showed it is printed for docs/performance.md.
    std::vector<double> lag_ms;
    json last;
    for (int i = 0; i < 3; ++i) {
        const auto got = NextCycle(json_client, std::chrono::seconds(40));
        ASSERT_TRUE(got.has_value()) << "no cycle";
        last = got->first;
        ExpectSchema(last, "cycle");
        const uint32_t seq = last["seq"].get<uint32_t>();
        const auto from = got->second + std::chrono::milliseconds(1);
        const auto to = got->second + std::chrono::seconds(2);
        while (Clock::now() < to) {
            (void)json_client.Read(std::chrono::milliseconds(100));  // lets the watcher read
        }
        const auto [sent, older] = watcher.SentBetween(from, to, seq);
        EXPECT_GT(sent, 100U) << "the watcher hardly read";
        EXPECT_EQ(older, 0U) << older << " of " << sent << " reads sent 1 ms or more after the "
                             << "JSON line of seq " << seq << " returned an older cycle";
        const std::optional<Clock::time_point> seen = watcher.FirstSeen(seq);
        ASSERT_TRUE(seen.has_value()) << "seq " << seq << " never on Modbus";
        lag_ms.push_back(std::chrono::duration<double, std::milli>(*seen - got->second).count());
    }
    std::printf("modbus lag after the JSON line, ms: %.3f %.3f %.3f (%llu libmodbus reads)\n",
                lag_ms[0], lag_ms[1], lag_ms[2], static_cast<unsigned long long>(watcher.reads()));
    // Three cycles arrived while it read: not one read mixed two images.
    EXPECT_GT(watcher.reads(), 1000U);
    EXPECT_EQ(watcher.torn(), 0U);

    // The registers, as pymodbus decodes them, say what the newest JSON cycle says.
    const json mb = Python("read" + P);
    const json& result = last["result"];
    EXPECT_EQ(mb["int"]["seq"], last["seq"]);
    EXPECT_EQ(mb["int"]["run_id"], last["run_id"]);
    EXPECT_EQ(mb["header"]["run_id"], run.daemon().run_id());
    EXPECT_EQ(mb["int"]["valid"] == 1, result["valid"].get<bool>());
    EXPECT_EQ(mb["float"]["seq"], last["seq"]);
    EXPECT_NEAR(mb["int"]["scan_end"].get<double>(), last["scan"]["end"].get<double>(), 0.0011);
    if (result["corners_p"].is_array()) {
        EXPECT_EQ(mb["int"]["corners_p_mm"][0], CornerMm(result, "corners_p", "x_min/y_min"));
        EXPECT_EQ(mb["int"]["corners_p_mm"][2], CornerMm(result, "corners_p", "x_max/y_max"));
        EXPECT_EQ(mb["int"]["corners_w_mm"][1], CornerMm(result, "corners_w", "x_max/y_min"));
        EXPECT_EQ(mb["int"]["size_mm"][0], Mm(result["size_m"][0]));
        for (const char* side : {"x_min", "x_max", "y_min", "y_max"}) {
            EXPECT_EQ(mb["int"]["walls"][side], result["walls"][side]["state"]) << side;
        }
    }
    EXPECT_NE(mb["header"]["status"].get<int>() & p::kRunning, 0);
    EXPECT_NE(mb["header"]["status"].get<int>() & p::kM8Ok, 0);
    EXPECT_NE(mb["header"]["status"].get<int>() & p::kPtOk, 0);
    const json st = Status(run);
    EXPECT_EQ(st["run_id"], last["run_id"]);
    EXPECT_GT(st["plc"]["modbus"]["requests"].get<uint64_t>(), 100U);

    // The PLC stops a sweep: the command is acknowledged, the PT parks, no sweep follows.
    for (int i = 0; i < 400 && Status(run)["scan"]["state"] != "sweeping"; ++i) {
        (void)json_client.Read(std::chrono::milliseconds(50));
    }
    ASSERT_EQ(Status(run)["scan"]["state"], "sweeping");
    const json stop = Python("command" + P + " --word 2 --seq 1");
    EXPECT_EQ(stop["echo"], 1) << stop.dump();
    EXPECT_EQ(stop["result"], static_cast<int>(p::CommandResult::kOk));
    EXPECT_NE(stop["status"].get<int>() & p::kStopped, 0);
    EXPECT_EQ(stop["controller_state"], 5);
    const json stopped = Status(run);
    EXPECT_EQ(stopped["scan"]["stopped"], true) << stopped["scan"].dump();
    EXPECT_EQ(stopped["scan"]["sweeps_aborted"], 1);
    const uint64_t started = stopped["scan"]["sweeps_started"].get<uint64_t>();
    // Longer than a sweep (5 s): none starts while stopped, and JSON `scan` is refused.
    const auto until = Clock::now() + std::chrono::seconds(7);
    while (Clock::now() < until) {
        (void)json_client.Read(std::chrono::milliseconds(200));
    }
    EXPECT_EQ(Status(run)["scan"]["sweeps_started"].get<uint64_t>(), started);
    const std::optional<json> refused =
        AskChecked(run, {{"cmd", "scan"}, {"token", kToken}}, "error");
    ASSERT_TRUE(refused.has_value());
    EXPECT_EQ((*refused)["error"]["code"], "stopped") << refused->dump();
    // Acknowledge: sweeps again, and cycles come.
    const json ack = Python("command" + P + " --word 8 --seq 2");
    EXPECT_EQ(ack["echo"], 2);
    EXPECT_EQ(ack["result"], static_cast<int>(p::CommandResult::kOk));
    EXPECT_EQ(ack["status"].get<int>() & p::kStopped, 0);
    ASSERT_TRUE(NextCycle(json_client, std::chrono::seconds(40)).has_value());
    EXPECT_GT(Status(run)["scan"]["sweeps_started"].get<uint64_t>(), started);
    // A stop together with a scan is refused as a bad command; nothing changes.
    const json both = Python("command" + P + " --word 3 --seq 3");
    EXPECT_EQ(both["result"], static_cast<int>(p::CommandResult::kBadCommand));
    EXPECT_EQ(Status(run)["scan"]["stopped"], false);

    // The same over JSON, token-gated: inhibit, stop, resume.
    const std::optional<json> no_token = AskChecked(run, {{"cmd", "inhibit"}}, "error");
    EXPECT_EQ((*no_token)["error"]["code"], "unauthorized");
    const std::optional<json> inhibit =
        AskChecked(run, {{"cmd", "inhibit"}, {"token", kToken}}, "inhibit");
    EXPECT_EQ((*inhibit)["inhibited"], true) << inhibit->dump();
    EXPECT_NE(Python("read" + P)["header"]["status"].get<int>() & p::kInhibited, 0);
    const std::optional<json> jstop = AskChecked(run, {{"cmd", "stop"}, {"token", kToken}}, "stop");
    EXPECT_EQ((*jstop)["stopped"], true) << jstop->dump();
    EXPECT_EQ((*jstop)["parking"], true);
    const std::optional<json> resume =
        AskChecked(run, {{"cmd", "resume"}, {"token", kToken}}, "resume");
    (void)AskChecked(run, {{"cmd", "latest"}}, "latest");
    (void)AskChecked(run, {{"cmd", "history"}, {"n", 3}}, "history");
    (void)AskChecked(run, {{"cmd", "set_platform"}, {"x_m", 1}, {"y_m", 2}, {"token", kToken}},
                     "error");  // world.platform.source is static here: unavailable
    (void)AskChecked(run, {{"cmd", "debug_images"}, {"token", kToken}}, "error");
    EXPECT_EQ((*resume)["stopped"], false) << resume->dump();
    EXPECT_EQ((*resume)["inhibited"], false);
}

// The polling target: a PLC polling the whole result block at 100 Hz costs the daemon under 1 %
// of one core (the PLC thread's own CPU time, from /proc).
TEST(Live, PlcPollOfTheWholeBlockAt100HzCostsUnderOnePercentOfACore) {
    if (!HavePymodbus()) {
        GTEST_SKIP() << "python3-pymodbus is not installed";
    }
    sim::LiveConfig lc;
    lc.m8_port = 0;
    lc.pt_port = 0;
    lc.device_info_port = -1;
    LiveRun run(lc, {}, WithPlc);
    const json r = Python("poll --port " + std::to_string(run.daemon().plc_port()) +
                          " --hz 100 --seconds 10 --pid " + std::to_string(::getpid()));
    std::printf("100 Hz poll: %s\n", r.dump().c_str());
    EXPECT_GT(r["rate_hz"].get<double>(), 90.0);
    EXPECT_LT(r["plc_thread_cpu_percent"].get<double>(), 1.0) << r.dump();
}

// The gateway example of docs/plc.md, run as documented: it prints the corners of each valid
// cycle, which are the JSON result's.
TEST(Live, PlcTheDocumentedPythonGatewayHandsOnTheJsonCorners) {
    if (!HavePymodbus()) {
        GTEST_SKIP() << "python3-pymodbus is not installed";
    }
    sim::LiveConfig lc;
    lc.m8_port = 0;
    lc.pt_port = 0;
    lc.device_info_port = -1;
    LiveRun run(lc, {}, WithPlc);
    std::vector<json> cycles = run.Collect(1, std::chrono::seconds(40));
    ASSERT_EQ(cycles.size(), 1U);
    const auto [out, code] =
        Shell("/usr/bin/python3 " + kSource + "/tools/hatchctl/plc-gateway.py --cycles 2 --port " +
              std::to_string(run.daemon().plc_port()));
    ASSERT_EQ(code, 0) << out;
    std::vector<json> json_cycles = run.More(4, std::chrono::seconds(1));
    json_cycles.insert(json_cycles.begin(), cycles[0]);
    int matched = 0;
    std::size_t at = 0;
    while (at < out.size()) {
        const std::size_t nl = out.find('\n', at);
        const json line = json::parse(out.substr(at, nl - at), nullptr, false);
        at = nl == std::string::npos ? out.size() : nl + 1;
        if (line.is_discarded() || !line.contains("seq")) {
            continue;
        }
        for (const json& c : json_cycles) {
            if (c["seq"] == line["seq"]) {
                ++matched;
                EXPECT_EQ(line["run_id"], c["run_id"]);
                EXPECT_EQ(line["valid"], c["result"]["valid"]);
                if (line["valid"] == true) {
                    EXPECT_EQ(line["corners_p_mm"]["x_min/y_min"],
                              CornerMm(c["result"], "corners_p", "x_min/y_min"));
                    EXPECT_EQ(line["corners_w_mm"]["x_max/y_max"],
                              CornerMm(c["result"], "corners_w", "x_max/y_max"));
                }
            }
        }
    }
    EXPECT_GE(matched, 1) << out;
}

}  // namespace
}  // namespace hatch::daemon
