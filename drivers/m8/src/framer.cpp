#include "hatch/m8/framer.hpp"

namespace hatch::m8 {

void StreamFramer::LoseSync() {
    if (in_sync_) {
        in_sync_ = false;
        ++stats_.resyncs;
    }
}

void StreamFramer::CountCutShort(std::size_t dropped) {
    stats_.rejects.Add(Reject::kCutShort);
    stats_.rejects.Add(Reject::kGarbage, dropped);
    LoseSync();
}

void StreamFramer::DropPartial() {
    if (fill_ > 0 || skip_ > 0) {
        if (fill_ > 0) {
            stats_.rejects.Add(Reject::kTruncatedByGap);
        }
        fill_ = 0;
        need_ = 0;
        skip_ = 0;
    }
}

void StreamFramer::NoteGap(uint64_t bytes) {
    ++stats_.gaps;
    stats_.gap_bytes += bytes;
    DropPartial();
    // After a hole the next byte is anywhere inside a packet: hunt for a signature.
    LoseSync();
}

void StreamFramer::Reset() {
    DropPartial();
    in_sync_ = true;
}

Reject DatagramFramer::Accept(std::span<const uint8_t> datagram) {
    stats_.bytes_in += datagram.size();
    Reject r = Reject::kNone;
    Header h;
    if (datagram.size() >= 4 && LoadBe32(datagram.data()) != kSignature) {
        r = Reject::kBadSignature;
    } else if (!ReadHeader(datagram, h)) {
        r = Reject::kTooShort;
    } else {
        r = CheckHeader(h);
        if ((r == Reject::kNone || r == Reject::kUnsupportedType || r == Reject::kUnknownType ||
             r == Reject::kBadVersion) &&
            datagram.size() != h.size) {
            r = Reject::kLengthMismatch;
        }
    }
    stats_.rejects.Add(r);
    if (r == Reject::kNone) {
        ++stats_.packets_out;
    }
    return r;
}

}  // namespace hatch::m8
