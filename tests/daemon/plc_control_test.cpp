// The PLC's command word and status word, against docs/plc.md worked out by hand: the masks
// below are the documented ones, written as numbers, not the code's constants.
#include "plc_control.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace hatch::daemon {
namespace {

using plc::CommandResult;

// docs/plc.md "The command word".
constexpr uint16_t kScan = 0x0001;
constexpr uint16_t kStopPark = 0x0002;
constexpr uint16_t kInhibit = 0x0004;
constexpr uint16_t kAck = 0x0008;
constexpr uint16_t kSaveRing = 0x0010;

// docs/plc.md "Status bits (register 2)".
constexpr uint16_t kRunning = 0x0001;
constexpr uint16_t kM8Ok = 0x0002;
constexpr uint16_t kPtOk = 0x0004;
constexpr uint16_t kScanActive = 0x0008;
constexpr uint16_t kResultValid = 0x0010;
constexpr uint16_t kFault = 0x0020;
constexpr uint16_t kStopped = 0x0040;
constexpr uint16_t kInhibited = 0x0080;
constexpr uint16_t kControlAllowed = 0x0100;

// Compares every field, so a test names the one plan it expects and nothing else may be set.
void ExpectPlan(const PlcCommandPlan& p,
                bool bad,
                bool inhibit,
                bool stop,
                bool ack,
                bool scan,
                bool save_ring) {
    EXPECT_EQ(p.bad, bad);
    EXPECT_EQ(p.inhibit, inhibit);
    EXPECT_EQ(p.stop, stop);
    EXPECT_EQ(p.ack, ack);
    EXPECT_EQ(p.scan, scan);
    EXPECT_EQ(p.save_ring, save_ring);
}

TEST(PlcCommand, ZeroAsksForNothingAndLiftsTheInhibit) {
    ExpectPlan(DecodePlcCommand(0), false, false, false, false, false, false);
}

TEST(PlcCommand, EachBitAloneAsksForItsAction) {
    //                                 bad    inhibit stop   ack    scan   save
    ExpectPlan(DecodePlcCommand(kScan), false, false, false, false, true, false);
    ExpectPlan(DecodePlcCommand(kStopPark), false, false, true, false, false, false);
    ExpectPlan(DecodePlcCommand(kInhibit), false, true, false, false, false, false);
    ExpectPlan(DecodePlcCommand(kAck), false, false, false, true, false, false);
    ExpectPlan(DecodePlcCommand(kSaveRing), false, false, false, false, false, true);
}

TEST(PlcCommand, StopWithScanIsBadAndDoesNothing) {
    ExpectPlan(DecodePlcCommand(kStopPark | kScan), true, false, false, false, false, false);
    // Nothing of a bad word is applied, not even its inhibit or its ring save.
    ExpectPlan(DecodePlcCommand(kStopPark | kScan | kInhibit | kSaveRing), true, false, false,
               false, false, false);
}

TEST(PlcCommand, AnUnknownBitIsBad) {
    for (int bit = 5; bit < 16; ++bit) {
        const auto unknown = static_cast<uint16_t>(1U << bit);
        SCOPED_TRACE(bit);
        EXPECT_TRUE(DecodePlcCommand(unknown).bad);
        // A known action beside it does not save the word.
        EXPECT_TRUE(DecodePlcCommand(static_cast<uint16_t>(unknown | kScan)).bad);
    }
}

TEST(PlcCommand, InhibitIsTheWordsWishWhateverElseIsSet) {
    for (const uint16_t others : {uint16_t{0}, kScan, kStopPark, kAck, kSaveRing,
                                  static_cast<uint16_t>(kScan | kAck | kSaveRing),
                                  static_cast<uint16_t>(kStopPark | kSaveRing)}) {
        SCOPED_TRACE(others);
        const PlcCommandPlan with = DecodePlcCommand(static_cast<uint16_t>(others | kInhibit));
        const PlcCommandPlan without = DecodePlcCommand(others);
        EXPECT_FALSE(with.bad);
        EXPECT_TRUE(with.inhibit);
        EXPECT_FALSE(without.bad);
        EXPECT_FALSE(without.inhibit);
        // The inhibit bit changes nothing else the word asks for.
        EXPECT_EQ(with.stop, without.stop);
        EXPECT_EQ(with.ack, without.ack);
        EXPECT_EQ(with.scan, without.scan);
        EXPECT_EQ(with.save_ring, without.save_ring);
    }
}

TEST(PlcCommand, AckAndScanAndSaveTogether) {
    ExpectPlan(DecodePlcCommand(kAck | kScan | kSaveRing), false, false, false, true, true, true);
}

TEST(PlcCommand, AStopIsNotAcknowledgedByItsOwnWord) {
    // The stop latches; the ack in the same word is not executed, the ring save is.
    ExpectPlan(DecodePlcCommand(kStopPark | kAck | kSaveRing), false, false, true, false, false,
               true);
}

// docs/plc.md command_result: 1 ok, 2 busy, 3 unavailable, 4 stopped, 5 bad command, 6 failed.
TEST(PlcCommandResult, ScanRequestByRefusalCode) {
    EXPECT_EQ(static_cast<int>(ScanRequestResult(true, "")), 1);
    EXPECT_EQ(static_cast<int>(ScanRequestResult(false, "busy")), 2);
    EXPECT_EQ(static_cast<int>(ScanRequestResult(false, "unavailable")), 3);
    EXPECT_EQ(static_cast<int>(ScanRequestResult(false, "stopped")), 4);
    // Any other refusal is reported as unavailable, never as ok.
    EXPECT_EQ(static_cast<int>(ScanRequestResult(false, "")), 3);
    EXPECT_EQ(static_cast<int>(ScanRequestResult(false, "something_new")), 3);
}

TEST(PlcCommandResult, RingSaveByReply) {
    EXPECT_EQ(static_cast<int>(RingSaveResult(true, "")), 1);
    // The ring is off: 3; the save failed: 6 (docs/plc.md SAVE_RING).
    EXPECT_EQ(static_cast<int>(RingSaveResult(false, "unavailable")), 3);
    EXPECT_EQ(static_cast<int>(RingSaveResult(false, "failed")), 6);
    EXPECT_EQ(static_cast<int>(RingSaveResult(false, "")), 6);
}

TEST(PlcCommandResult, TheFirstFailureWins) {
    // A refused scan then a failed save: the PLC reads the scan's refusal.
    CommandResult r = CommandResult::kOk;
    r = FirstFailure(r, ScanRequestResult(false, "busy"));
    r = FirstFailure(r, RingSaveResult(false, "failed"));
    EXPECT_EQ(static_cast<int>(r), 2);

    r = CommandResult::kOk;
    r = FirstFailure(r, ScanRequestResult(false, "stopped"));
    r = FirstFailure(r, RingSaveResult(false, "unavailable"));
    EXPECT_EQ(static_cast<int>(r), 4);

    // A scan accepted: the save's failure is the result.
    r = CommandResult::kOk;
    r = FirstFailure(r, ScanRequestResult(true, ""));
    r = FirstFailure(r, RingSaveResult(false, "failed"));
    EXPECT_EQ(static_cast<int>(r), 6);

    // A failure is never undone by a later success.
    EXPECT_EQ(static_cast<int>(FirstFailure(CommandResult::kUnavailable, CommandResult::kOk)), 3);
    EXPECT_EQ(static_cast<int>(FirstFailure(CommandResult::kOk, CommandResult::kOk)), 1);
}

// Both links up and the controller idle: no fault, so each other bit can be seen alone.
PlcStatusInputs Healthy() {
    PlcStatusInputs in;
    in.m8_ok = true;
    in.pt_ok = true;
    in.controller_state = ControllerState::kIdle;
    return in;
}

TEST(PlcStatus, HealthyIsJustTheLinks) {
    EXPECT_EQ(PlcStatusBits(Healthy()), kM8Ok | kPtOk);
}

TEST(PlcStatus, NothingUpIsAFault) {
    PlcStatusInputs in;  // both links down, waiting for the PT
    EXPECT_EQ(PlcStatusBits(in), kFault);
}

TEST(PlcStatus, EachBitAloneByItsInput) {
    constexpr uint16_t base = kM8Ok | kPtOk;
    PlcStatusInputs in = Healthy();
    in.running = true;
    EXPECT_EQ(PlcStatusBits(in), base | kRunning);

    in = Healthy();
    in.engine_accumulating = true;
    EXPECT_EQ(PlcStatusBits(in), base | kScanActive);

    in = Healthy();
    in.controller_state = ControllerState::kSweeping;
    EXPECT_EQ(PlcStatusBits(in), base | kScanActive);

    in = Healthy();
    in.last_cycle_valid = true;
    EXPECT_EQ(PlcStatusBits(in), base | kResultValid);

    in = Healthy();
    in.stopped = true;
    EXPECT_EQ(PlcStatusBits(in), base | kStopped);

    in = Healthy();
    in.inhibited = true;
    EXPECT_EQ(PlcStatusBits(in), base | kInhibited);

    in = Healthy();
    in.allow_control = true;
    EXPECT_EQ(PlcStatusBits(in), base | kControlAllowed);
}

TEST(PlcStatus, TheLinkBitsAloneByTheirInputs) {
    // Each link bit needs the other link up to be seen without the fault it would raise.
    PlcStatusInputs in = Healthy();
    in.m8_ok = false;
    EXPECT_EQ(PlcStatusBits(in), kPtOk | kFault);
    in = Healthy();
    in.pt_ok = false;
    EXPECT_EQ(PlcStatusBits(in), kM8Ok | kFault);
}

TEST(PlcStatus, FaultIsALinkDownOrBackoff) {
    PlcStatusInputs in = Healthy();
    in.controller_state = ControllerState::kBackoff;
    EXPECT_EQ(PlcStatusBits(in), kM8Ok | kPtOk | kFault);
    // The other controller states are no fault with both links up.
    for (const ControllerState st : {ControllerState::kWaitingForPt, ControllerState::kIdle,
                                     ControllerState::kPausing, ControllerState::kStopped}) {
        in.controller_state = st;
        SCOPED_TRACE(static_cast<int>(st));
        EXPECT_EQ(PlcStatusBits(in) & kFault, 0);
    }
}

TEST(PlcStatus, EverythingOn) {
    PlcStatusInputs in = Healthy();
    in.running = true;
    in.controller_state = ControllerState::kSweeping;
    in.engine_accumulating = true;
    in.last_cycle_valid = true;
    in.stopped = true;
    in.inhibited = true;
    in.allow_control = true;
    EXPECT_EQ(PlcStatusBits(in), 0x01DF);  // all nine but the fault
}

}  // namespace
}  // namespace hatch::daemon
