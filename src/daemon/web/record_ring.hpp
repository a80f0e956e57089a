// The black-box recorder inside the running service: what `hatchd record` writes (the M8 stream
// as received, the PT reads with the poller's own request/response times), in rotating pcapng
// segments that keep the last N minutes and at most N MiB, and a save operation that keeps the
// ring's present content under a name (on command, or on a trigger: a cycle not found, a fault).
//
// Files, under `dir`:
//   ring/seg-<seq>.pcapng         the ring, oldest first by seq
//   saved/<name>/seg-<seq>.pcapng a saved ring: hard links to the segments of the moment
// Each segment is a whole pcapng file; its sections follow one another, and a segment continues
// the TCP streams of the one before it (no handshake at a boundary), so the segments of a saved
// set written one after the other (`cat saved/NAME/seg-*.pcapng > NAME.pcapng`) are one capture
// that replays as the live run saw it.
//
// Disk: every write is checked against the bound before it is made, so the ring's segments never
// take more than max_mib and the saved sets never more than saved_max_mib (file sizes rounded up
// to 4 KiB blocks). When the disk fills first, a write that fails is cut back to the last whole
// block (the segment stays readable), the oldest segment is given up to make room, and what
// could still not be written is dropped and counted: replay then sees it as capture loss.
#pragma once

#include "hatch/capture/capture_writer.hpp"
#include "hatch/enum_table.hpp"
#include "hatch/pt/register_map.hpp"
#include "record_flows.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace hatch::daemon::web {

/// The `record.ring` section of hatchd.yaml (README.md in this folder).
struct RecordRingConfig {
    bool enabled = false;
    std::string dir = "/var/lib/hatchd/ring";
    double max_minutes = 10.0;       ///< keep the last this many minutes ...
    double max_mib = 4096.0;         ///< ... in at most this much disk (the M8 alone: ~7.5 MiB/s)
    double segment_mib = 16.0;       ///< one segment file at most this large
    double saved_max_mib = 8192.0;   ///< all saved sets together
    bool save_on_not_found = false;  ///< a cycle not found saves the ring (after trigger_after_s)
    bool save_on_fault = true;       ///< a fault (link lost, sweep failed) saves it
    double trigger_after_s = 10.0;   ///< recording goes on this long after a trigger, then saves
    double trigger_min_interval_s = 300.0;  ///< triggers closer than this are counted, not saved

    void Validate() const;  ///< throws std::invalid_argument naming `record.ring.<key>`
};

enum class RingTrigger : uint8_t { kNotFound = 0, kFault = 1 };
/// The word an automatic save's name carries ("auto-<stamp>-not_found").
inline constexpr auto kRingTriggerNames = std::to_array<EnumName<RingTrigger>>(
    {{RingTrigger::kNotFound, "not_found"}, {RingTrigger::kFault, "fault"}});

struct RingSaveResult {
    bool ok = false;
    std::string name;
    std::string dir;  ///< the saved set's folder
    std::vector<std::string> files;
    uint64_t bytes = 0;
    std::string error;  ///< when not ok
    /// Refused for the name itself (malformed or taken): the caller's mistake, not the ring's.
    bool bad_name = false;
};

struct RecordRingStats {
    uint64_t m8_packets = 0, pt_reads = 0;
    uint64_t segments = 0;          ///< in the ring now
    uint64_t bytes = 0;             ///< the ring's disk now (4 KiB blocks)
    uint64_t segments_deleted = 0;  ///< rotated out (age or size)
    uint64_t saved_bytes = 0;       ///< all saved sets now
    uint64_t saves = 0, saves_refused = 0;
    uint64_t saved_sets_deleted = 0;  ///< automatic sets removed to make room for newer ones
    uint64_t triggers = 0, triggers_suppressed = 0;
    uint64_t write_failures = 0;  ///< writes that failed (disk full, I/O error)
    uint64_t bytes_dropped = 0;   ///< what those writes could not put on disk
    std::string last_error;
    double oldest_s = 0.0;  ///< the span the ring holds, from its oldest segment to now
};

class RecordRing {
  public:
    /// Creates the folders, takes over segments and saved sets a previous run left (a crash's
    /// last minutes are what a maintainer wants). @throw std::invalid_argument (config),
    /// std::runtime_error naming a folder that cannot be created or written.
    RecordRing(const RecordRingConfig& config, const RecordFlows& flows);
    ~RecordRing();
    RecordRing(const RecordRing&) = delete;
    RecordRing& operator=(const RecordRing&) = delete;

    // What `hatchd record` records (record.hpp), with the same times.
    void M8Packet(int64_t t_ns, std::span<const uint8_t> packet);
    void M8Disconnected(int64_t t_ns);
    void PtRead(pt::Table table,
                uint16_t start,
                std::span<const uint16_t> words,
                int64_t request_ns,
                int64_t response_ns);

    /// Writes what is buffered, drops segments older than max_minutes and saves a triggered ring
    /// whose time has come. Call from the loop's tick.
    void Tick(int64_t now_ns);
    /// The ring as it is now, under `name` ([A-Za-z0-9._-], 1-64 characters, not starting with
    /// a dot). Refused (not thrown) when the name is bad or taken, or when it does not fit.
    RingSaveResult Save(const std::string& name, int64_t now_ns);
    /// A trigger: saves `auto-<UTC time>-<kind>` trigger_after_s later, when enabled for that
    /// kind and not within trigger_min_interval_s of the last.
    void Trigger(RingTrigger kind, int64_t now_ns);
    /// Closes the streams (FIN) at t_ns and writes everything. Idempotent.
    void Close(int64_t t_ns);

    const RecordRingStats& stats() const { return stats_; }
    nlohmann::json StatsJson() const;
    /// The saved sets, oldest first: name, files, bytes.
    nlohmann::json SavedJson() const;

  private:
    struct Segment {
        uint64_t seq = 0;
        std::string path;
        uint64_t bytes = 0;
        int64_t last_ns = 0;
    };
    struct SavedSet {
        std::string name;
        uint64_t bytes = 0;
        bool automatic = false;
    };

    void Drain();
    bool WriteSection(const std::vector<uint8_t>& bytes);
    bool OpenSegment();
    void CloseSegment();
    bool MakeRoom(uint64_t more_bytes);
    void DeleteOldest();
    void Adopt();
    void NoteTime(int64_t t_ns);
    void UpdateStats();
    void Fail(const std::string& what);

    RecordRingConfig cfg_;
    std::string ring_dir_, saved_dir_;
    uint64_t max_bytes_ = 0, segment_bytes_ = 0, saved_max_bytes_ = 0;
    int64_t max_age_ns_ = 0, segment_span_ns_ = 0;

    capture::CaptureFileWriter section_;  // the flows write here; drained into the segment
    std::size_t section_header_bytes_ = 0;
    RecordFlowWriter flow_writer_;  // writes into section_, declared after it
    bool closed_ = false;

    std::deque<Segment> segments_;  // closed, oldest first
    int fd_ = -1;                   // the open segment
    Segment current_;
    int64_t current_first_ns_ = 0;
    uint64_t next_seq_ = 1;
    int64_t latest_ns_ = 0;

    std::vector<SavedSet> saved_;
    std::optional<int64_t> pending_due_ns_;
    std::string pending_kind_;
    std::optional<int64_t> last_trigger_ns_;
    RecordRingStats stats_;
};

}  // namespace hatch::daemon::web
