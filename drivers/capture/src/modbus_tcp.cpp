#include "hatch/capture/modbus_tcp.hpp"

#include <algorithm>

#include "bytes.hpp"

namespace hatch::capture {

using detail::LoadBe16;

namespace {
constexpr size_t kMbapBytes = 7;          // transaction, protocol, length, unit
constexpr uint16_t kMaxMbapLength = 254;  // unit id + PDU of at most 253 bytes
constexpr uint16_t kMaxReadQuantity = 125;
constexpr uint16_t kMaxWriteQuantity = 123;
}  // namespace

void MbapFramer::Hole() {
    if (!buffer_.empty())
        ++stats_->resyncs;
    buffer_.clear();  // the next segment after a hole is the best place to restart
}

void MbapFramer::Add(int64_t time_ns, std::span<const uint8_t> bytes, const AduSink& sink) {
    buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());
    size_t off = 0;
    while (buffer_.size() - off >= kMbapBytes) {
        const uint8_t* h = buffer_.data() + off;
        const uint16_t tid = LoadBe16(h);
        const uint16_t protocol = LoadBe16(h + 2);
        const uint16_t length = LoadBe16(h + 4);
        if (protocol != 0 || length < 2 || length > kMaxMbapLength) {
            ++stats_->malformed;
            buffer_.clear();  // resync on the next segment
            return;
        }
        const size_t adu = 6 + static_cast<size_t>(length);
        if (buffer_.size() - off < adu)
            break;
        if (sink)
            sink(time_ns, tid, h[6], std::span<const uint8_t>(h + 7, length - 1u));
        off += adu;
    }
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(off));
}

ModbusMatcher::ModbusMatcher(const ModbusMatchConfig& config, ModbusStats* stats)
    : cfg_(config), stats_(stats) {}

void ModbusMatcher::OnRequest(int64_t time_ns,
                              uint16_t tid,
                              uint8_t unit,
                              std::span<const uint8_t> pdu) {
    ++stats_->requests;
    Expire(time_ns);
    if (pdu.empty()) {
        ++stats_->malformed;
        return;
    }
    Pending p{tid, unit, pdu[0], 0, 0, time_ns, {}};
    switch (pdu[0]) {
        case 3:
        case 4:
            if (pdu.size() != 5) {
                ++stats_->malformed;
                return;
            }
            p.start_address = LoadBe16(pdu.data() + 1);
            p.quantity = LoadBe16(pdu.data() + 3);
            if (p.quantity == 0 || p.quantity > kMaxReadQuantity) {
                ++stats_->malformed;
                return;
            }
            break;
        case 6:
            if (pdu.size() != 5) {
                ++stats_->malformed;
                return;
            }
            p.start_address = LoadBe16(pdu.data() + 1);
            p.quantity = 1;
            p.values.push_back(LoadBe16(pdu.data() + 3));
            break;
        case 16: {
            if (pdu.size() < 6) {
                ++stats_->malformed;
                return;
            }
            p.start_address = LoadBe16(pdu.data() + 1);
            p.quantity = LoadBe16(pdu.data() + 3);
            const size_t count = pdu[5];
            if (p.quantity == 0 || p.quantity > kMaxWriteQuantity || count != 2u * p.quantity ||
                pdu.size() != 6 + count) {
                ++stats_->malformed;
                return;
            }
            for (size_t i = 0; i < p.quantity; ++i)
                p.values.push_back(LoadBe16(pdu.data() + 6 + 2 * i));
            break;
        }
        default:
            ++stats_->unsupported_function;
            return;
    }
    for (Pending& old : pending_) {
        if (old.tid == tid && old.unit == unit) {
            ++stats_->unmatched_requests;  // the id was reused before an answer came
            old = std::move(p);
            return;
        }
    }
    if (pending_.size() >= cfg_.max_pending) {
        ++stats_->unmatched_requests;
        pending_.erase(pending_.begin());  // the oldest
    }
    pending_.push_back(std::move(p));
}

void ModbusMatcher::OnResponse(int64_t time_ns,
                               uint16_t tid,
                               uint8_t unit,
                               std::span<const uint8_t> pdu,
                               const ExchangeSink& sink) {
    ++stats_->responses;
    Expire(time_ns);
    auto it = std::find_if(pending_.begin(), pending_.end(),
                           [&](const Pending& p) { return p.tid == tid && p.unit == unit; });
    if (it == pending_.end()) {
        ++stats_->unmatched_responses;
        return;
    }
    if (pdu.empty() || (pdu[0] & 0x7Fu) != it->function_code) {
        ++stats_->malformed;
        pending_.erase(it);
        return;
    }
    ModbusExchange ex;
    ex.unit_id = unit;
    ex.function_code = it->function_code;
    ex.start_address = it->start_address;
    ex.quantity = it->quantity;
    ex.request_time_ns = it->time_ns;
    ex.response_time_ns = time_ns;
    bool ok = true;
    if ((pdu[0] & 0x80u) != 0) {
        ok = pdu.size() == 2 && pdu[1] != 0;
        ex.exception_code = ok ? pdu[1] : 0;
    } else if (ex.function_code == 3 || ex.function_code == 4) {
        ok = pdu.size() >= 2 && pdu[1] == 2u * ex.quantity && pdu.size() == 2u + pdu[1];
        if (ok) {
            ex.registers.resize(ex.quantity);
            for (size_t i = 0; i < ex.quantity; ++i)
                ex.registers[i] = LoadBe16(pdu.data() + 2 + 2 * i);
        }
    } else {
        // FC06 echoes address and value; FC16 echoes address and quantity.
        ok = pdu.size() == 5 && LoadBe16(pdu.data() + 1) == ex.start_address &&
             LoadBe16(pdu.data() + 3) == (ex.function_code == 6 ? it->values.front() : ex.quantity);
        ex.registers = std::move(it->values);
    }
    pending_.erase(it);
    if (!ok) {
        ++stats_->malformed;
        return;
    }
    if (ex.IsException())
        ++stats_->exceptions;
    ++stats_->exchanges;
    if (sink)
        sink(ex);
}

void ModbusMatcher::Expire(int64_t now_ns) {
    const auto old = [&](const Pending& p) { return now_ns - p.time_ns > cfg_.request_timeout_ns; };
    const auto n = std::count_if(pending_.begin(), pending_.end(), old);
    if (n == 0)
        return;
    stats_->unmatched_requests += static_cast<uint64_t>(n);
    pending_.erase(std::remove_if(pending_.begin(), pending_.end(), old), pending_.end());
}

void ModbusMatcher::Finish() {
    stats_->unmatched_requests += pending_.size();
    pending_.clear();
}

}  // namespace hatch::capture
