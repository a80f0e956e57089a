// The recording ring: its bounds (size, age) hold at every tick, saving and triggers, a disk that
// fills (a small tmpfs mounted by the test when it runs as root), and a saved ring that replays
// to the cycles the same traffic gives through `hatchd record`'s Recorder, bit for bit.
#include "record_ring.hpp"

#include "config.hpp"
#include "hatch/capture/capture_replay.hpp"
#include "hatch/capture/file_reader.hpp"
#include "hatch/m8/framer.hpp"
#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"
#include "record.hpp"
#include "replay.hpp"

#include <gtest/gtest.h>

#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

namespace hatch::daemon::web {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int64_t kSecond = 1'000'000'000;

// What du says a folder takes (blocks actually allocated).
uint64_t DiskUse(const fs::path& dir) {
    uint64_t n = 0;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
         it.increment(ec)) {
        struct stat st {};
        if (::lstat(it->path().c_str(), &st) == 0 && S_ISREG(st.st_mode)) {
            n += static_cast<uint64_t>(st.st_blocks) * 512U;
        }
    }
    return n;
}

// Reads a capture to its end: how it ended and how many frames it held.
std::pair<capture::ReadStatus, uint64_t> ReadThrough(const std::string& path) {
    capture::CaptureFileReader r = capture::CaptureFileReader::Open(path);
    capture::CaptureRecord rec;
    uint64_t frames = 0;
    for (;;) {
        const capture::ReadStatus st = r.Next(rec);
        if (st != capture::ReadStatus::kRecord) {
            return {st, frames};
        }
        ++frames;
    }
}

struct RingFixture : ::testing::Test {
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("hatch_ring_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
        cfg_.enabled = true;
        cfg_.dir = (dir_ / "box").string();
        cfg_.segment_mib = 1;
        cfg_.max_mib = 4;
        cfg_.saved_max_mib = 8;
    }
    void TearDown() override {
        if (mounted_) {
            ::umount2(dir_.c_str(), MNT_DETACH);
        }
        fs::remove_all(dir_);
    }
    // An M8-sized packet of random bytes every ~0.93 ms (the ring does not read what it writes).
    void Feed(RecordRing& ring, int64_t& t, double seconds, uint64_t max_use = 0) {
        std::mt19937 rng(3);
        std::vector<uint8_t> packet(6632);
        const int64_t end = t + static_cast<int64_t>(seconds * 1e9);
        int64_t next_tick = t;
        for (uint64_t i = 0; t < end; ++i) {
            for (auto& b : packet) {
                b = static_cast<uint8_t>(rng());
            }
            ring.M8Packet(t, packet);
            if (i % 20 == 0) {  // the PT's 50 Hz beside the M8's 1077 packets a second
                const std::array<uint16_t, 5> words{1, 2, 3, 4, 5};
                ring.PtRead(pt::Table::kHolding, 0, words, t - 200'000, t);
            }
            t += 928'900;
            if (t >= next_tick) {
                ring.Tick(t);
                next_tick = t + 50'000'000;
                if (max_use > 0) {
                    ASSERT_LE(DiskUse(cfg_.dir), max_use) << "at t = " << t;
                    ASSERT_LE(ring.stats().bytes, max_use);
                }
            }
        }
        ring.Tick(t);
    }
    bool MountTmpfs(const std::string& size) {
        if (::geteuid() != 0) {
            return false;
        }
        const std::string opts = "size=" + size + ",mode=0700";
        if (::mount("tmpfs", dir_.c_str(), "tmpfs", 0, opts.c_str()) != 0) {
            return false;
        }
        mounted_ = true;
        return true;
    }

    fs::path dir_;
    RecordRingConfig cfg_;
    bool mounted_ = false;
};

TEST_F(RingFixture, NeverHoldsMoreThanItsBoundAndKeepsTheNewest) {
    RecordRing ring(cfg_, RecordFlows{});
    int64_t t = 1'700'000'000 * kSecond;
    Feed(ring, t, 3.0, 4u << 20);  // ~21 MiB through a 4 MiB ring
    const RecordRingStats& s = ring.stats();
    EXPECT_GT(s.segments_deleted, 10U);
    EXPECT_GE(s.segments, 3U);
    EXPECT_LE(DiskUse(cfg_.dir), 4u << 20);
    EXPECT_EQ(s.write_failures, 0U);
    // Every segment is a whole capture, and they follow one another (seq = age).
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(fs::path(cfg_.dir) / "ring")) {
        names.push_back(e.path().string());
    }
    std::sort(names.begin(), names.end());
    ring.Close(t);
    for (const std::string& n : names) {
        const auto [status, frames] = ReadThrough(n);
        EXPECT_EQ(status, capture::ReadStatus::kEnd) << n;
        EXPECT_GT(frames, 100U) << n;
    }
}

TEST_F(RingFixture, KeepsOnlyTheLastMinutes) {
    cfg_.max_minutes = 0.05;  // 3 s
    cfg_.max_mib = 512;
    RecordRing ring(cfg_, RecordFlows{});
    int64_t t = 1'700'000'000 * kSecond;
    Feed(ring, t, 12.0);
    // What is kept ends no earlier than 3 s ago, plus one segment's span (1 s here).
    EXPECT_LE(ring.stats().oldest_s, 3.0 + 1.0) << ring.StatsJson().dump();
    EXPECT_GE(ring.stats().oldest_s, 2.0);
    EXPECT_LT(ring.stats().bytes, 6u * 8u << 20);  // ~4 s of 7.1 MB/s
    EXPECT_GT(ring.stats().segments_deleted, 3U);
}

TEST_F(RingFixture, SavesUnderANameAsHardLinksWithinTheSavedBound) {
    RecordRing ring(cfg_, RecordFlows{});
    int64_t t = 1'700'000'000 * kSecond;
    Feed(ring, t, 0.5);
    for (const char* bad : {"", ".hidden", "../escape", "a/b", "spaces here", "x\n"}) {
        EXPECT_FALSE(ring.Save(bad, t).ok) << bad;
    }
    const RingSaveResult r = ring.Save("crane-7_night.1", t);
    ASSERT_TRUE(r.ok) << r.error;
    ASSERT_FALSE(r.files.empty());
    struct stat a {
    }, b{};
    ASSERT_EQ(::stat(r.files.front().c_str(), &a), 0);
    ASSERT_EQ(
        ::stat((fs::path(cfg_.dir) / "ring" / fs::path(r.files.front()).filename()).c_str(), &b),
        0);
    EXPECT_EQ(a.st_ino, b.st_ino);                     // a link, not a copy
    EXPECT_FALSE(ring.Save("crane-7_night.1", t).ok);  // taken
    // Recording goes on into new segments: the saved ones never grow.
    const auto saved_size = fs::file_size(r.files.back());
    Feed(ring, t, 0.5);
    EXPECT_EQ(fs::file_size(r.files.back()), saved_size);
    // A 4 MiB ring into 8 MiB of saved sets: named sets stay, so the third no longer fits.
    Feed(ring, t, 1.0);
    EXPECT_TRUE(ring.Save("second", t).ok);
    Feed(ring, t, 1.0);
    const RingSaveResult third = ring.Save("third", t);
    EXPECT_FALSE(third.ok);
    EXPECT_NE(third.error.find("saved_max_mib"), std::string::npos) << third.error;
    EXPECT_EQ(ring.stats().saves, 2U);
    EXPECT_GE(ring.stats().saves_refused, 8U);
    EXPECT_LE(ring.stats().saved_bytes, 8u << 20);
}

TEST_F(RingFixture, ATriggerSavesAfterItsDelayAndNotAgainTooSoon) {
    cfg_.save_on_not_found = true;
    cfg_.trigger_after_s = 1.0;
    cfg_.trigger_min_interval_s = 5.0;
    cfg_.saved_max_mib = 12;
    RecordRing ring(cfg_, RecordFlows{});
    int64_t t = 1'700'000'000 * kSecond;
    Feed(ring, t, 0.5);
    ring.Trigger(RingTrigger::kFault, t);  // save_on_fault stays on by default
    ring.Trigger(RingTrigger::kNotFound, t);
    EXPECT_EQ(ring.stats().triggers, 1U);
    EXPECT_EQ(ring.stats().triggers_suppressed, 1U);
    Feed(ring, t, 0.9);
    EXPECT_EQ(ring.stats().saves, 0U);
    Feed(ring, t, 0.2);
    EXPECT_EQ(ring.stats().saves, 1U);
    const json saved = ring.SavedJson();
    ASSERT_EQ(saved.size(), 1U);
    EXPECT_EQ(saved[0]["name"].get<std::string>().substr(0, 5), "auto-");
    EXPECT_NE(saved[0]["name"].get<std::string>().find("-fault"), std::string::npos);
    ring.Trigger(RingTrigger::kNotFound, t);  // within 5 s of the last
    EXPECT_EQ(ring.stats().triggers_suppressed, 2U);
    // Later automatic sets push out older ones to stay within the bound.
    for (int i = 0; i < 3; ++i) {
        Feed(ring, t, 5.0);
        ring.Trigger(RingTrigger::kNotFound, t);
        Feed(ring, t, 1.1);
    }
    EXPECT_EQ(ring.stats().saves, 4U);
    EXPECT_GE(ring.stats().saved_sets_deleted, 1U);
    EXPECT_LE(DiskUse(fs::path(cfg_.dir) / "saved"), 12u << 20);
}

TEST_F(RingFixture, ADiskThatFillsCostsOnlyTheWritesThatFailed) {
    if (!MountTmpfs("3m")) {
        GTEST_SKIP() << "needs root to mount a 3 MiB tmpfs at " << dir_;
    }
    cfg_.max_mib = 8;  // more than the disk has: the disk fills first
    RecordRing ring(cfg_, RecordFlows{});
    int64_t t = 1'700'000'000 * kSecond;
    Feed(ring, t, 3.0);
    const RecordRingStats& s = ring.stats();
    EXPECT_GT(s.write_failures, 0U);
    EXPECT_NE(s.last_error.find("No space left"), std::string::npos) << s.last_error;
    EXPECT_GT(s.segments_deleted, 0U);     // the oldest gave way to the newest
    EXPECT_LT(s.bytes_dropped, 1u << 20);  // and took the failed write's place
    ring.Close(t);
    // Whatever is on the disk reads to its end: a failed write was cut back, never left half.
    uint64_t frames = 0;
    for (const auto& e : fs::directory_iterator(fs::path(cfg_.dir) / "ring")) {
        const auto [status, n] = ReadThrough(e.path().string());
        EXPECT_EQ(status, capture::ReadStatus::kEnd) << e.path();
        frames += n;
    }
    EXPECT_GT(frames, 1000U);
}

TEST_F(RingFixture, SomethingElseFillingTheDiskNeverPushesTheRingOverItsBound) {
    if (!MountTmpfs("6m")) {
        GTEST_SKIP() << "needs root to mount a 6 MiB tmpfs at " << dir_;
    }
    RecordRing ring(cfg_, RecordFlows{});
    int64_t t = 1'700'000'000 * kSecond;
    Feed(ring, t, 1.0, 4u << 20);
    {
        // Another writer takes what is left on the disk.
        std::ofstream hog(dir_ / "hog", std::ios::binary);
        const std::vector<char> chunk(1 << 16, 'h');
        while (hog.write(chunk.data(), static_cast<std::streamsize>(chunk.size()))) {
        }
    }
    Feed(ring, t, 3.0, 4u << 20);
    EXPECT_GT(ring.stats().write_failures, 0U);
    EXPECT_LE(DiskUse(cfg_.dir), 4u << 20);
    fs::remove(dir_ / "hog");
    const uint64_t failures = ring.stats().write_failures;
    Feed(ring, t, 1.0, 4u << 20);
    EXPECT_EQ(ring.stats().write_failures, failures);  // room again: it carries on
}

TEST_F(RingFixture, ADiskTooSmallForOneSegmentDropsWhatItCannotWriteAndCountsIt) {
    if (!MountTmpfs("256k")) {
        GTEST_SKIP() << "needs root to mount a 256 KiB tmpfs at " << dir_;
    }
    RecordRing ring(cfg_, RecordFlows{});
    int64_t t = 1'700'000'000 * kSecond;
    Feed(ring, t, 1.0);
    // Nothing older to give up: the sections that do not fit are dropped and counted.
    EXPECT_GT(ring.stats().bytes_dropped, 4u << 20);
    EXPECT_GT(ring.stats().write_failures, 3U);
    ring.Close(t);
    for (const auto& e : fs::directory_iterator(fs::path(cfg_.dir) / "ring")) {
        EXPECT_EQ(ReadThrough(e.path().string()).first, capture::ReadStatus::kEnd) << e.path();
    }
}

TEST(RecordRingConfigTest, ChecksNameTheKey) {
    RecordRingConfig c;
    c.max_mib = 10;
    c.segment_mib = 8;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    c = {};
    c.max_minutes = 0;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    c = {};
    c.dir = "/proc/hatch-cannot-be-here";
    EXPECT_THROW(RecordRing(c, RecordFlows{}), std::runtime_error);
}

// ---------------------------------------------------------------- bit for bit

// What hatchd's sockets would have handed the recorder: each M8 packet at its arrival and each
// PT read with its request and response times, taken back out of a simulated capture.
struct Traffic {
    struct Item {
        int64_t t_ns = 0;
        std::vector<uint8_t> packet;  // empty: a PT read
        capture::ModbusExchange read;
    };
    std::vector<Item> items;
};

Traffic TrafficOf(const std::string& capture_path, const DaemonConfig& config) {
    Traffic out;
    m8::StreamFramer framer;
    capture::CaptureSinks sinks;
    sinks.on_m8_stream = [&](const capture::StreamEvent& ev) {
        if (ev.kind == capture::StreamEvent::Kind::kData) {
            framer.Feed(ev.bytes, [&](std::span<const uint8_t> p) {
                out.items.push_back({ev.time_ns, {p.begin(), p.end()}, {}});
            });
        }
    };
    sinks.on_modbus = [&](const capture::ModbusExchange& x) {
        if (!x.IsException() && (x.function_code == 3 || x.function_code == 4)) {
            out.items.push_back({x.response_time_ns, {}, x});
        }
    };
    capture::CaptureReplayer replayer(CaptureConfigFrom(config), sinks);
    capture::CaptureFileReader reader = capture::CaptureFileReader::Open(capture_path);
    (void)replayer.Run(reader);
    return out;
}

RecordFlows FlowsOf(const DaemonConfig& c) {
    // README.md "Wiring": the flows as record.cpp lays them out.
    RecordFlows f;
    f.m8_udp = c.lidar.transport == LidarTransport::kUdp;
    f.m8_udp_port = c.lidar.udp.port;
    f.sensor_port = f.m8_udp ? uint16_t{4141} : c.lidar.tcp.port;
    f.pt_tcp = c.pt.poller.link == pt::LinkKind::kTcp;
    f.pt_port = static_cast<uint16_t>(c.pt.poller.tcp.port);
    f.unit_id = static_cast<uint8_t>(c.pt.poller.unit_id);
    const auto v4 = [](const std::string& host, uint32_t fallback) {
        uint32_t a = 0, b = 0, cc = 0, d = 0;
        char tail = 0;
        if (std::sscanf(host.c_str(), "%u.%u.%u.%u%c", &a, &b, &cc, &d, &tail) == 4 &&
            (a | b | cc | d) != 0) {
            return (a << 24) | (b << 16) | (cc << 8) | d;
        }
        return fallback;
    };
    f.sensor_addr = v4(c.lidar.tcp.host, capture::Ipv4(192, 0, 2, 2));
    f.pt_addr = v4(c.pt.poller.tcp.host, capture::Ipv4(192, 0, 2, 3));
    return f;
}

std::vector<json> ReplayCycles(const DaemonConfig& config,
                               const std::vector<std::string>& files,
                               ReplayReport* report = nullptr) {
    std::vector<json> cycles;
    const ReplayReport r = Replay(config, files, {}, [&](const json& j) {
        json c = j;
        c.erase("t2_ms");  // the CPU's time, not the data's
        cycles.push_back(c);
    });
    if (report != nullptr) {
        *report = r;
    }
    return cycles;
}

std::string Concatenate(const std::vector<std::string>& files, const fs::path& out) {
    std::ofstream o(out, std::ios::binary);
    for (const std::string& f : files) {
        std::ifstream in(f, std::ios::binary);
        o << in.rdbuf();
    }
    return out.string();
}

struct RingReplay : RingFixture {
    static void SetUpTestSuite() {
        sim_dir_ = new fs::path(fs::temp_directory_path() /
                                ("hatch_ring_sim_" + std::to_string(::getpid())));
        sim::Scene scene =
            sim::LoadSceneFile(std::string(HATCH_SCENES_DIR) + "/railcar-s1-empty.yaml");
        // Three short cycles (5 s sweeps): enough for the ring to rotate and let go.
        scene.pt.speed_deg_s = 20.0;
        scene.cycles.period_s = 10.0;
        scene.cycles.count = 3;
        (void)sim::WriteSimulation(scene, *sim_dir_, {});
        config_ = new DaemonConfig(LoadConfig((*sim_dir_ / "hatchd.yaml").string()));
        traffic_ = new Traffic(TrafficOf((*sim_dir_ / "capture.pcapng").string(), *config_));
    }
    static void TearDownTestSuite() {
        fs::remove_all(*sim_dir_);
        delete traffic_;
        delete config_;
        delete sim_dir_;
    }
    // The same calls into the Recorder (what `hatchd record` writes) and the ring.
    void Record(RecordRing& ring, const std::string& recorder_path) {
        Recorder recorder(*config_, recorder_path);
        int64_t next_tick = 0;
        for (const Traffic::Item& it : traffic_->items) {
            if (it.packet.empty()) {
                const pt::Table table =
                    it.read.function_code == 4 ? pt::Table::kInput : pt::Table::kHolding;
                recorder.PtRead(table, it.read.start_address, it.read.registers,
                                it.read.request_time_ns, it.read.response_time_ns);
                ring.PtRead(table, it.read.start_address, it.read.registers,
                            it.read.request_time_ns, it.read.response_time_ns);
            } else {
                recorder.M8Packet(it.t_ns, it.packet);
                ring.M8Packet(it.t_ns, it.packet);
            }
            if (it.t_ns >= next_tick) {
                ring.Tick(it.t_ns);
                next_tick = it.t_ns + 50'000'000;
            }
        }
        const int64_t end = traffic_->items.back().t_ns + 1'000'000;
        recorder.Close(end);
        ring.Close(end);
        ASSERT_FALSE(recorder.stats().failed) << recorder.stats().error;
    }
    static fs::path* sim_dir_;
    static DaemonConfig* config_;
    static Traffic* traffic_;
};
fs::path* RingReplay::sim_dir_ = nullptr;
DaemonConfig* RingReplay::config_ = nullptr;
Traffic* RingReplay::traffic_ = nullptr;

TEST_F(RingReplay, ASavedRingReplaysToTheRecordersCyclesBitForBit) {
    cfg_.segment_mib = 8;
    cfg_.max_mib = 1024;
    cfg_.saved_max_mib = 1024;
    RecordRing ring(cfg_, FlowsOf(*config_));
    Record(ring, (dir_ / "record.pcapng").string());
    const RingSaveResult saved = ring.Save("whole-run", 0);
    ASSERT_TRUE(saved.ok) << saved.error;
    ASSERT_GT(saved.files.size(), 5U);  // many segment boundaries, each crossed by both streams
    const std::vector<json> reference = ReplayCycles(*config_, {(dir_ / "record.pcapng").string()});
    const std::vector<json> from_ring =
        ReplayCycles(*config_, {Concatenate(saved.files, dir_ / "saved.pcapng")});
    ASSERT_GE(reference.size(), 3U);
    ASSERT_EQ(from_ring.size(), reference.size());
    int found = 0;
    for (std::size_t i = 0; i < reference.size(); ++i) {
        found += reference[i]["found"].get<bool>() ? 1 : 0;
        // Every field: corners, edges, σ, the track, the loss figures, the times.
        EXPECT_EQ(from_ring[i], reference[i]) << "cycle " << i;
    }
    EXPECT_GE(found, 3);
    // The segments as separate files, in order: each goes on with the streams of the one
    // before, so replay plays them as one recording, to the same cycles.
    ReplayReport report;
    const std::vector<json> from_files = ReplayCycles(*config_, saved.files, &report);
    EXPECT_EQ(report.totals.streams, 1U);
    EXPECT_EQ(from_files, from_ring);
}

TEST_F(RingReplay, ARingThatLetTheStartGoReplaysTheScansItHoldsBitForBit) {
    // About 13 s of the run's 30 s: the first cycles rotate out.
    cfg_.segment_mib = 4;
    cfg_.max_mib = 96;
    cfg_.saved_max_mib = 1024;
    RecordRing ring(cfg_, FlowsOf(*config_));
    Record(ring, (dir_ / "record.pcapng").string());
    EXPECT_GT(ring.stats().segments_deleted, 0U);
    const RingSaveResult saved = ring.Save("tail", 0);
    ASSERT_TRUE(saved.ok) << saved.error;
    const std::vector<json> reference = ReplayCycles(*config_, {(dir_ / "record.pcapng").string()});
    const std::vector<json> tail =
        ReplayCycles(*config_, {Concatenate(saved.files, dir_ / "tail.pcapng")});
    ASSERT_FALSE(tail.empty());
    ASSERT_LT(tail.size(), reference.size());
    // A scan the ring holds from its start is measured as live measured it: the same corners
    // and edges, bit for bit. The answer's track starts anew in the replay, so it is not
    // compared; nor is a scan cut by the ring's start (found or not, it lost its beginning).
    std::size_t compared = 0;
    for (const json& c : tail) {
        for (const json& r : reference) {
            if (r["scan"]["start"] != c["scan"]["start"] || !c["scan"]["complete"].get<bool>()) {
                continue;
            }
            ++compared;
            EXPECT_EQ(c["corners_p"], r["corners_p"]);
            EXPECT_EQ(c["edges"], r["edges"]);
            EXPECT_EQ(c["size_m"], r["size_m"]);
            EXPECT_EQ(c["loss"], r["loss"]);
        }
    }
    EXPECT_GE(compared, 1U);
    RecordProperty("scans_compared", static_cast<int>(compared));
}

}  // namespace
}  // namespace hatch::daemon::web
