// `hatchd record` (README.md "Commands"): what replay needs to reproduce a live run, as a pcapng
// file replay reads like any tcpdump capture. The M8 packets go in as the TCP stream (or UDP
// datagrams) they arrived in, at their receive times; the PT reads as Modbus/TCP exchanges with
// the very request/response times the poller measured (TCP PT), or as pt_record custom blocks
// (serial PT, drivers/capture/README.md). Every time is the daemon's clock (CLOCK_MONOTONIC +
// one UNIX offset taken at start), so replay sees the same numbers live saw: the same corners,
// bit for bit.
//
// What is not recorded: bytes the live framer skipped as garbage (only whole packets go in: a
// reconnect is a new TCP stream), FC16 command writes, and coil/discrete reads.
#pragma once

#include "config.hpp"
#include "hatch/capture/capture_writer.hpp"
#include "hatch/pt/register_map.hpp"
#include "web/record_flows.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace hatch::daemon {

/// How a capture of this config lays out its flows: the addresses and ports that label them
/// (replay selects by port). `hatchd record` and the recording ring both take it from here, so
/// their files can never differ.
web::RecordFlows RecordFlowsFrom(const DaemonConfig& config);

struct RecorderStats {
    uint64_t m8_packets = 0;
    uint64_t m8_streams = 0;  ///< TCP connections written (one per live connection)
    uint64_t pt_reads = 0;
    uint64_t frames = 0;
    /// A write failed (disk full, I/O error): recording stopped, the daemon runs on. The calls
    /// after it return at once; the counts above stop where it failed.
    bool failed = false;
    std::string error;  ///< the first failure: the path, the errno text, the bytes lost
};

class Recorder {
  public:
    /// Creates (truncates) the file. @throw std::runtime_error naming the path.
    Recorder(const DaemonConfig& config, const std::string& path);
    ~Recorder();
    Recorder(const Recorder&) = delete;
    Recorder& operator=(const Recorder&) = delete;

    /// One framed M8 packet at its receive time.
    void M8Packet(int64_t t_ns, std::span<const uint8_t> packet);
    /// The M8 connection was lost: the next packet opens a new stream (replay sees the gap).
    void M8Disconnected(int64_t t_ns);
    /// One PT register read (holding = FC03, input = FC04) as the poller saw it.
    void PtRead(pt::Table table,
                uint16_t start,
                std::span<const uint16_t> words,
                int64_t request_ns,
                int64_t response_ns);
    void Flush();
    /// Closes the open streams at t_ns, flushes and closes the file. Idempotent.
    void Close(int64_t t_ns);

    const RecorderStats& stats() const { return stats_; }
    const std::string& path() const { return path_; }

  private:
    template <typename Fn>
    void Guard(Fn&& fn);

    std::string path_;
    capture::CaptureFileWriter writer_;
    web::RecordFlowWriter flows_;  // writes into writer_, declared before it is destroyed
    bool closed_ = false;
    RecorderStats stats_;
};

}  // namespace hatch::daemon
