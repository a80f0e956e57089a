// Replay (README.md "Commands"; the live graph with other sources): the capture reader yields
// the M8 stream (or datagrams) and the Modbus/TCP exchanges with their capture times; they go
// through the same ScanEngine as live traffic. No threads; as fast as possible, or paced.
#pragma once

#include "config.hpp"
#include "engine_config.hpp"
#include "hatch/capture/capture_replay.hpp"
#include "hatch/m8/framer.hpp"
#include "scan_engine.hpp"

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace hatch::daemon {

/// The capture reader's flow selection from the daemon's config (M8 port, Modbus port).
capture::CaptureReplayConfig CaptureConfigFrom(const DaemonConfig& config);

/// A capture's M8 traffic as framed packets and gaps, for replay and `hatchd decode` alike (the
/// live transports frame their own): one framer per captured TCP stream, a later connection
/// (or one caught mid-stream) announced as a gap since what the sensor sent in between is
/// lost, each reassembly hole announced with its size, and each datagram checked to be exactly
/// one packet.
class CaptureM8Framing {
  public:
    /// A framed packet (valid during the call) and its capture time.
    using OnPacket = std::function<void(std::span<const uint8_t> packet, int64_t t_ns)>;
    /// Bytes lost before the next packet (0: a new connection) and the capture time.
    using OnGap = std::function<void(uint64_t bytes, int64_t t_ns)>;

    CaptureM8Framing(OnPacket on_packet, OnGap on_gap)
        : on_packet_(std::move(on_packet)), on_gap_(std::move(on_gap)) {}

    void OnStream(const capture::StreamEvent& event);
    void OnDatagram(const capture::Datagram& datagram);

    /// Datagrams that were not exactly one packet of a supported type.
    uint64_t datagram_rejects() const { return datagram_rejects_; }

  private:
    OnPacket on_packet_;
    OnGap on_gap_;
    std::map<uint32_t, m8::StreamFramer> framers_;
    m8::DatagramFramer datagrams_;
    uint64_t datagram_rejects_ = 0;
    bool had_stream_ = false;  // a later connection means the data in between was lost
};

struct ReplayOptions {
    double rate = 0.0;  ///< 0: as fast as possible; R: R × real time
    int loops = 1;      ///< how many times to play the list of captures (0: forever)
    /// When set, every cycle's debug images go here (debug_images.hpp), as cycle_<seq>_*.
    std::string debug_dir;
    /// Called between capture records (e.g. to let a JSON server's loop run); may be empty.
    std::function<void()> between_records;
    /// Called right after `emit` with the same cycle object, while the engine's pipeline still
    /// holds the scan (its grids are reset when the next scan begins): what the page draws is
    /// built here. May be empty.
    std::function<void(const ScanEngine& engine,
                       const CycleResult& result,
                       const CycleContext& context,
                       const nlohmann::json& cycle)>
        on_cycle;
    /// A capture that cannot be read (missing, a directory, not pcap or pcapng, corrupt, an I/O
    /// error) throws ReplayInputError; with keep_going it is reported in `problems` and the
    /// next file is played. A capture cut short (tcpdump killed) is never an error: its note
    /// says so.
    bool keep_going = false;
    /// Every stream's engine passes each firing of a scan with its PT angles here (see
    /// ScanEngine::SetFiringTap). May be empty.
    ScanEngine::FiringTap on_firing;
};

/// A capture that cannot be read, naming the file and, where there is one, the offset in it at
/// which reading stopped.
class ReplayInputError : public std::runtime_error {
  public:
    ReplayInputError(const std::string& file, const std::string& what)
        : std::runtime_error(file + ": " + what), file_(file) {}
    ReplayInputError(const std::string& file, uint64_t offset, const std::string& what)
        : std::runtime_error(file + ": " + what + " (at byte " + std::to_string(offset) + ")"),
          file_(file),
          offset_(offset) {}
    const std::string& file() const { return file_; }
    std::optional<uint64_t> offset() const { return offset_; }

  private:
    std::string file_;
    std::optional<uint64_t> offset_;
};

/// Two files are one recording (consecutive parts: the ring's segments, a capture split with
/// tcpdump -C or -G) when the second's first record follows the first's last within this, and
/// its M8 traffic is the same flow going on: the same TCP connection (addresses and ports)
/// without a handshake, its sequence numbers going on where the first's left off (give or take
/// what the reassembler would hold for a late segment), or datagrams between the same addresses
/// and ports. Their streams, tracks and clocks then go on across the boundary as in one file.
/// Any other file starts a stream of its own (a new engine: its scan, track and clocks start
/// over). A file or stream without M8 traffic to compare is judged by the time alone.
inline constexpr int64_t kContinuationGapNs = 2'000'000'000;

/// What the engines of one replay counted, summed over its streams.
struct ReplayTotals {
    uint64_t streams = 0;  ///< independent streams played (a file, or consecutive parts)
    uint64_t cycles_valid = 0;
    uint64_t scans_not_evaluated = 0;
    uint64_t scans_with_loss = 0;
    uint64_t scans_discarded = 0;
    uint64_t packets = 0;
    uint64_t firings_between_scans = 0;
    uint64_t stream_gaps = 0;
    uint64_t stream_gap_bytes = 0;
    std::map<std::string, uint64_t> firings_dropped_pt;
};

struct ReplayReport {
    uint64_t cycles = 0;
    uint64_t cycles_found = 0;
    uint64_t files = 0;
    std::vector<std::string> notes;  ///< one line per file: how it ended, what it held
    /// Files that could not be read (keep_going only; otherwise the first one throws).
    std::vector<std::string> problems;
    ScanEngineStatus engine;  ///< the last stream's engine
    ReplayTotals totals;      ///< every stream's engine
    capture::CaptureStats capture;
    uint64_t modbus_exceptions = 0;
    uint64_t modbus_not_decoded = 0;  ///< responses without both pan and tilt
    uint64_t datagram_rejects = 0;
};

/// Plays `files` in order, each through an engine of its own unless it continues the previous
/// one (kContinuationGapNs); every cycle goes to `emit` as the cycle object of docs/cycle-object.md
/// (seq counts on across files and loops). Throws ReplayInputError for a capture that cannot be
/// read (see ReplayOptions::keep_going), and for a --loop over captures without any M8 traffic
/// (which would play nothing forever); bad packets inside a readable capture are counted and
/// reported, never thrown.
ReplayReport Replay(const DaemonConfig& config,
                    const std::vector<std::string>& files,
                    const ReplayOptions& options,
                    const std::function<void(const nlohmann::json&)>& emit);

}  // namespace hatch::daemon
