#include "hatch/capture/ipv4_defrag.hpp"

#include <algorithm>
#include <cstring>

namespace hatch::capture {

namespace {
constexpr uint32_t kMaxIpPayload = 65535 - 20;  // total length is 16 bits, header >= 20
}

Ipv4Defragmenter::Ipv4Defragmenter(const Ipv4DefragConfig& config) : cfg_(config) {
    entries_.reserve(cfg_.max_datagrams);
}

void Ipv4Defragmenter::Remove(size_t index) {
    buffered_bytes_ -= entries_[index].bytes.size();
    entries_[index] = std::move(entries_.back());
    entries_.pop_back();
}

void Ipv4Defragmenter::Expire(int64_t now_ns) {
    for (size_t i = entries_.size(); i-- > 0;) {
        if (now_ns - entries_[i].first_time_ns > cfg_.timeout_ns) {
            ++stats_.timed_out;
            Remove(i);
        }
    }
}

bool Ipv4Defragmenter::Add(int64_t time_ns,
                           const Ipv4Packet& fragment,
                           std::span<const uint8_t>& datagram) {
    ++stats_.fragments;
    Expire(time_ns);
    const uint32_t begin = fragment.fragment_offset_bytes;
    const uint32_t end = begin + static_cast<uint32_t>(fragment.payload.size());
    // Every fragment but the last carries a multiple of 8 bytes (RFC 791).
    if (end > kMaxIpPayload || (fragment.more_fragments && fragment.payload.size() % 8 != 0)) {
        ++stats_.malformed;
        return false;
    }

    size_t index = entries_.size();
    for (size_t i = 0; i < entries_.size(); ++i) {
        const Entry& e = entries_[i];
        if (e.id == fragment.id && e.src == fragment.src_addr && e.dst == fragment.dst_addr &&
            e.protocol == fragment.protocol) {
            index = i;
            break;
        }
    }
    if (index == entries_.size()) {
        if (entries_.size() >= cfg_.max_datagrams) {
            // Evict the oldest: under a flood of junk the newest traffic is the useful part.
            size_t oldest = 0;
            for (size_t i = 1; i < entries_.size(); ++i) {
                if (entries_[i].first_time_ns < entries_[oldest].first_time_ns)
                    oldest = i;
            }
            ++stats_.evicted;
            Remove(oldest);
            index = entries_.size();
        }
        Entry e;
        e.src = fragment.src_addr;
        e.dst = fragment.dst_addr;
        e.id = fragment.id;
        e.protocol = fragment.protocol;
        e.first_time_ns = time_ns;
        entries_.push_back(std::move(e));
    }
    Entry& e = entries_[index];

    if (!fragment.more_fragments) {
        if ((e.have_last && e.total != end) || end < (e.ranges.empty() ? 0 : e.ranges.back().end)) {
            ++stats_.malformed;  // two different ends, or data beyond the end
            Remove(index);
            return false;
        }
        e.have_last = true;
        e.total = end;
    } else if (e.have_last && end > e.total) {
        ++stats_.malformed;
        Remove(index);
        return false;
    }

    if (end > e.bytes.size()) {
        const uint64_t grow = end - e.bytes.size();
        while (buffered_bytes_ + grow > cfg_.max_total_bytes && entries_.size() > 1) {
            // Make room by dropping the oldest other datagram.
            size_t oldest = index == 0 ? 1 : 0;
            for (size_t i = 0; i < entries_.size(); ++i) {
                if (i != index && entries_[i].first_time_ns < entries_[oldest].first_time_ns) {
                    oldest = i;
                }
            }
            ++stats_.evicted;
            const bool moved = oldest != entries_.size() - 1 && index == entries_.size() - 1;
            Remove(oldest);
            if (moved)
                index = oldest;  // the back element took the removed one's place
        }
        Entry& grown = entries_[index];
        if (buffered_bytes_ + grow > cfg_.max_total_bytes) {
            ++stats_.evicted;
            Remove(index);
            return false;
        }
        grown.bytes.resize(end);
        buffered_bytes_ += grow;
    }
    Entry& en = entries_[index];

    // Copy only the parts not already held; the first copy of a byte wins (Linux and BSD keep
    // the first too), and a conflicting overlap is counted.
    bool any_new = false;
    bool conflict = false;
    uint32_t cursor = begin;
    const uint8_t* src = fragment.payload.data();
    for (const Range& r : en.ranges) {
        if (r.end <= cursor)
            continue;
        if (r.begin >= end)
            break;
        if (r.begin > cursor) {
            std::memcpy(en.bytes.data() + cursor, src + (cursor - begin), r.begin - cursor);
            any_new = true;
        }
        const uint32_t ob = std::max(cursor, r.begin);
        const uint32_t oe = std::min(end, r.end);
        if (std::memcmp(en.bytes.data() + ob, src + (ob - begin), oe - ob) != 0)
            conflict = true;
        cursor = std::max(cursor, r.end);
        if (cursor >= end)
            break;
    }
    if (cursor < end) {
        std::memcpy(en.bytes.data() + cursor, src + (cursor - begin), end - cursor);
        any_new = true;
    }
    if (conflict) {
        ++stats_.overlaps;
    } else if (!any_new && begin != end) {
        ++stats_.duplicates;
    }

    // Merge [begin, end) into the sorted range list.
    Range merged{begin, end};
    std::vector<Range> next;
    next.reserve(en.ranges.size() + 1);
    bool placed = false;
    for (const Range& r : en.ranges) {
        if (r.end < merged.begin) {
            next.push_back(r);
        } else if (r.begin > merged.end) {
            if (!placed) {
                next.push_back(merged);
                placed = true;
            }
            next.push_back(r);
        } else {
            merged.begin = std::min(merged.begin, r.begin);
            merged.end = std::max(merged.end, r.end);
        }
    }
    if (!placed)
        next.push_back(merged);
    en.ranges = std::move(next);

    if (en.have_last && en.ranges.size() == 1 && en.ranges[0].begin == 0 &&
        en.ranges[0].end == en.total) {
        done_ = std::move(en.bytes);
        en.bytes.clear();
        buffered_bytes_ -= done_.size();
        entries_[index] = std::move(entries_.back());
        entries_.pop_back();
        ++stats_.reassembled;
        datagram = std::span<const uint8_t>(done_.data(), done_.size());
        return true;
    }
    return false;
}

}  // namespace hatch::capture
