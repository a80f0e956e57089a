// The parts of `status`, from status structs filled by hand.
#include "status_json.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace hatch::daemon {
namespace {

using nlohmann::json;

TEST(StatusJson, RejectsLeaveOutTheReasonsWithNone) {
    m8::RejectCounters r;
    EXPECT_EQ(RejectsJson(r), json::object());
    r.by_reason[static_cast<std::size_t>(m8::Reject::kBadSignature)] = 3;
    const json j = RejectsJson(r);
    EXPECT_EQ(j.size(), 1U);
    EXPECT_EQ(j[std::string(m8::RejectName(m8::Reject::kBadSignature))], 3);
}

TEST(StatusJson, HoughWindowNamesEachUse) {
    const json j = HoughWindowJson({5, 7, 1});
    EXPECT_EQ(j, json({{"full", 5}, {"track", 7}, {"track_fallback", 1}}));
}

TEST(StatusJson, M8OverTcpSaysConnectedOnlyInThatState) {
    m8::TcpClientStatus s;
    s.state = m8::LinkState::kConnected;
    s.connects = 2;
    s.disconnects = 1;
    s.bytes = 1000;
    s.packets = 7;
    s.framer.resyncs = 4;
    json j = M8TcpJson(s, "10.0.0.5:4141");
    EXPECT_EQ(j["transport"], "tcp");
    EXPECT_EQ(j["endpoint"], "10.0.0.5:4141");
    EXPECT_EQ(j["connected"], true);
    EXPECT_EQ(j["connects"], 2);
    EXPECT_EQ(j["disconnects"], 1);
    EXPECT_EQ(j["packets"], 7);
    EXPECT_EQ(j["framer_resyncs"], 4);
    s.state = m8::LinkState::kConnecting;
    j = M8TcpJson(s, "10.0.0.5:4141");
    EXPECT_EQ(j["connected"], false);
    EXPECT_EQ(j["state"], m8::LinkStateName(m8::LinkState::kConnecting));
}

TEST(StatusJson, M8OverUdpIsConnectedForASecondAfterAPacket) {
    m8::UdpReceiverStatus s;
    s.datagrams = 10;
    s.kernel_drops = 2;
    json j = M8UdpJson(s, 4141, -1);  // none yet
    EXPECT_EQ(j["connected"], false);
    EXPECT_EQ(j["last_packet_age_s"], -1.0);
    EXPECT_EQ(j["port"], 4141);
    EXPECT_EQ(j["kernel_drops"], 2);
    j = M8UdpJson(s, 4141, 250'000'000);
    EXPECT_EQ(j["connected"], true);
    EXPECT_DOUBLE_EQ(j["last_packet_age_s"].get<double>(), 0.25);
    j = M8UdpJson(s, 4141, 1'000'000'000);  // a second of silence: no longer
    EXPECT_EQ(j["connected"], false);
}

TEST(StatusJson, TheChainsCountersGoBesideEitherTransport) {
    ScanEngineStatus e;
    e.loss.gaps = 3;
    e.loss.missing_packets = 40;
    e.clock.jumps = 1;
    e.clock.drift_ppm = 12.5;
    e.stream_gaps = 2;
    json m8j = M8UdpJson({}, 4141, -1);
    AddM8ChainJson(m8j, e);
    EXPECT_EQ(m8j["loss"]["gaps"], 3);
    EXPECT_EQ(m8j["loss"]["missing_packets"], 40);
    EXPECT_EQ(m8j["clock"]["jumps"], 1);
    EXPECT_DOUBLE_EQ(m8j["clock"]["drift_ppm"].get<double>(), 12.5);
    EXPECT_EQ(m8j["stream_gaps"], 2);
    EXPECT_EQ(m8j["decode_rejects"], json::object());
}

TEST(StatusJson, PtNamesExceptionsByCodeAndTheTracksInserts) {
    pt::PollerStats p;
    p.state = pt::LinkState::kStale;
    p.connects = 3;  // the first connect is no reconnect
    p.exceptions[0] = 1;
    p.exceptions[4] = 6;
    p.rtt_p50_ns = 2'500'000;
    ScanEngineStatus e;
    e.track.inserts[static_cast<std::size_t>(pt::InsertStatus::kTooFast)] = 2;
    const json j = PtJson(p, "tcp", 0.04, e);
    EXPECT_EQ(j["link"], "tcp");
    EXPECT_EQ(j["connected"], true);
    EXPECT_EQ(j["stale"], true);
    EXPECT_EQ(j["frozen"], false);
    EXPECT_EQ(j["reconnects"], 2);
    EXPECT_EQ(j["exceptions"], json({{"other", 1}, {"4", 6}}));
    EXPECT_DOUBLE_EQ(j["rtt_p50_ms"].get<double>(), 2.5);
    EXPECT_DOUBLE_EQ(j["last_sample_age_s"].get<double>(), 0.04);
    EXPECT_EQ(j["track_inserts"][std::string(pt::InsertStatusName(pt::InsertStatus::kTooFast))], 2);
}

TEST(StatusJson, PlatformIsTheConfiguredPositionWithoutATrack) {
    const json j = PlatformJson(PlatformSource::kStatic, nullptr, {}, {1.0, 2.0, 30.0}, 0);
    EXPECT_EQ(j["source"], PlatformSourceName(PlatformSource::kStatic));
    EXPECT_EQ(j["xyz_m"], json({1.0, 2.0, 30.0}));
    EXPECT_FALSE(j.contains("inserts"));
}

TEST(StatusJson, PipelineGivesTheLastCycleAndItsReasonsOnlyWhenTheyApply) {
    ScanEngineStatus e;
    e.cycles = 9;
    e.cycles_found = 8;
    e.cycles_valid = 7;
    e.firings_dropped_pt["no_sample"] = 5;
    LastCycleStatus last;
    json j = PipelineJson(e, true, last);  // before any cycle
    EXPECT_EQ(j["cycles"], 9);
    EXPECT_EQ(j["accumulating"], true);
    EXPECT_EQ(j["last_cycle_age_s"], -1.0);
    EXPECT_FALSE(j.contains("last_reason"));
    EXPECT_FALSE(j.contains("last_result_reason"));  // no cycle yet: nothing to explain
    EXPECT_EQ(j["firings_dropped_pt"], json({{"no_sample", 5}}));
    last.seq = 9;
    last.age_s = 1.5;
    last.reason = "no edge found for x_min";
    last.result_reason = "corner σ 0.06 m > 0.05 m";
    j = PipelineJson(e, false, last);
    EXPECT_EQ(j["last_cycle_seq"], 9);
    EXPECT_EQ(j["last_reason"], "no edge found for x_min");
    EXPECT_EQ(j["last_valid"], false);
    EXPECT_EQ(j["last_result_reason"], "corner σ 0.06 m > 0.05 m");
    last.valid = true;
    j = PipelineJson(e, false, last);
    EXPECT_FALSE(j.contains("last_result_reason"));
}

TEST(StatusJson, RecorderGivesItsPathCountsAndFailureAndMergesBesideTheRing) {
    RecorderStats r;
    r.m8_packets = 1200;
    r.m8_streams = 2;  // not in status: the log line at the end says it
    r.pt_reads = 340;
    r.frames = 1542;
    EXPECT_EQ(RecorderJson("/var/tmp/a.pcapng", r), json({{"path", "/var/tmp/a.pcapng"},
                                                          {"m8_packets", 1200},
                                                          {"pt_reads", 340},
                                                          {"failed", false},
                                                          {"error", ""}}));
    r.failed = true;
    r.error = "/var/tmp/a.pcapng: No space left on device";
    json status = {{"record", {{"ring", {{"enabled", true}}}}}};
    status["record"].update(RecorderJson("/var/tmp/a.pcapng", r));
    EXPECT_EQ(status["record"]["ring"], json({{"enabled", true}}));
    EXPECT_EQ(status["record"]["failed"], true);
    EXPECT_EQ(status["record"]["error"], "/var/tmp/a.pcapng: No space left on device");
    // Without a ring there is no "record" yet: the recorder's part is all of it.
    json bare = json::object();
    bare["record"].update(RecorderJson("/var/tmp/a.pcapng", r));
    EXPECT_EQ(bare["record"].size(), 5U);
}

}  // namespace
}  // namespace hatch::daemon
