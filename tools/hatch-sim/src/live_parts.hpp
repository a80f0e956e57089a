// The pieces of hatch-sim --live that need no running server (live.hpp): the fault-command
// parser, the lateness histogram, the deviceInfo reply, and the pty pair. Private to hatch_sim.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "hatch/sim/live.hpp"
#include "hatch/sim/scene.hpp"

namespace hatch::sim::live {

enum class FaultKind {
    kDrop,
    kGarbage,
    kStall,
    kReboot,
    kPtDrop,
    kPtFreeze,
    kPtExceptions,
    kPtLate,
    kPtWrong,
};

/// One parsed command line; `count`, `value` and `flag` as the command needs them.
struct FaultCommand {
    FaultKind kind = FaultKind::kDrop;
    int count = 0;       ///< garbage bytes, pt-* reply count
    double value = 0.0;  ///< ms (stall, reboot, pt-late), exception code, degrees (pt-wrong)
    bool flag = false;   ///< pt-freeze on
    std::string text;    ///< the normalised command, for the acknowledgement
};

inline constexpr int kMaxGarbageBytes = 65536;
inline constexpr double kMaxFaultMs = 600'000.0;

/// Parses one line of the fault language (live.hpp LiveServer::Command). Never throws: false
/// with `error` set on anything it does not know or on a value out of range.
bool ParseFaultCommand(std::string_view line, FaultCommand& out, std::string& error);

/// Fixed-bin histogram of non-negative durations: 50 µs bins up to 200 ms, one overflow bin,
/// and the exact maximum. No allocation after construction.
class LatenessHistogram {
  public:
    void Add(std::int64_t ns);
    LatenessStats Summary() const;

  private:
    static constexpr std::int64_t kBinNs = 50'000;
    static constexpr std::size_t kBins = 4000;
    std::array<std::uint64_t, kBins + 1> bins_{};
    std::uint64_t count_ = 0;
    std::int64_t max_ns_ = 0;
};

/// The deviceInfo XML body (docs/m8-wire.md "deviceInfo"): model "M8" and the scene's laser
/// elevations as the per-unit table, so hatchd uses exactly the angles the beams were cast
/// with.
std::string DeviceInfoXml(const Scene& scene);
/// The whole HTTP/1.0 reply to one request (200 with the XML for GET /PSIA/System/deviceInfo,
/// 404 for any other path, 400 for what is not a GET).
std::string DeviceInfoHttpReply(std::string_view request, const Scene& scene);

/// A pseudo-terminal pair opened with posix_openpt/grantpt/unlockpt; the slave is held open
/// here too, in raw mode, so the master never sees a hangup while the peer is away.
struct PtyPair {
    int master_fd = -1;
    int slave_fd = -1;
    std::string slave_path;
};
/// @throw std::runtime_error naming the failing call.
PtyPair OpenPtyPair();
void ClosePtyPair(PtyPair& p);

/// Wire time of one character at `baud`, 8N1 (10 bits), ns.
double RtuCharNs(int baud);

}  // namespace hatch::sim::live
