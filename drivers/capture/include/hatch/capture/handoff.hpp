// The hand-off structs between the capture reader and its consumers (drivers/capture/README.md).
// They are plain data so the daemon can wire the M8 framer
// (drivers/m8) and the PT register map (drivers/pt) to them without this room depending on
// either.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace hatch::capture {

/// The two ends of a TCP or UDP flow, IPv4 addresses in host order (192.168.0.1 = 0xC0A80001).
struct FlowEnds {
    uint32_t src_addr = 0;
    uint32_t dst_addr = 0;
    uint16_t src_port = 0;
    uint16_t dst_port = 0;
    bool operator==(const FlowEnds&) const = default;
};

/// One event of a reassembled M8 TCP byte stream, in stream order. The framer resyncs on the
/// signature after kOpen with mid_stream, and after every kHole (docs/m8-wire.md "Transport").
struct StreamEvent {
    enum class Kind : uint8_t {
        kOpen,   ///< a new stream (a SYN seen, or the first segment of a capture that starts late)
        kData,   ///< bytes: the next contiguous payload bytes
        kHole,   ///< missing_bytes were lost before the next kData (never recovered)
        kClose,  ///< FIN or RST reached, or the capture ended with the stream open
    };
    Kind kind = Kind::kData;
    uint32_t stream_id = 0;          ///< one id per TCP direction, in order of first appearance
    int64_t time_ns = 0;             ///< capture time of the segment that produced this event
    std::span<const uint8_t> bytes;  ///< kData only; valid during the callback
    uint64_t missing_bytes = 0;      ///< kHole only
    bool mid_stream = false;         ///< kOpen only: no SYN seen, the stream began earlier
    bool reset = false;              ///< kClose only: ended by RST (or a new SYN)
    bool end_of_capture = false;     ///< kClose only: no FIN/RST; the capture (or flow) ended
    FlowEnds ends;
    /// The TCP sequence number of the event's first byte: kOpen the stream's first, kData
    /// bytes[0], kHole the first one lost, kClose the one after the last (where a later part of
    /// the same recording goes on).
    uint32_t seq = 0;
};

/// One UDP datagram (after IPv4 reassembly) on the M8 port, handed over whole.
struct Datagram {
    int64_t time_ns = 0;  ///< capture time of the last fragment
    FlowEnds ends;
    std::span<const uint8_t> payload;  ///< valid during the callback
};

/// A Modbus exchange for the PT register map (drivers/pt/README.md "Register map"): what the
/// request asked, what the response said, and when each was captured. FC03/FC04 carry the
/// response's register words; FC16 carries the written words (a command to the PT).
struct ModbusExchange {
    enum class Source : uint8_t {
        kModbusTcp,     ///< matched request/response pair from a captured Modbus/TCP flow
        kSerialRecord,  ///< a sample `record` wrote from a serial (RTU) PT (README.md)
    };
    Source source = Source::kModbusTcp;
    uint8_t unit_id = 0;
    uint8_t function_code = 0;        ///< 3, 4 or 16 (without the exception bit)
    uint16_t start_address = 0;       ///< the request's start register
    uint16_t quantity = 0;            ///< the request's register count
    uint8_t exception_code = 0;       ///< 0 when the response is normal
    std::vector<uint16_t> registers;  ///< response words (FC03/04) or written words (FC16)
    int64_t request_time_ns = 0;
    int64_t response_time_ns = 0;

    bool IsException() const { return exception_code != 0; }
    /// A sample's time is the midpoint of request and response (docs/frames.md "Time"), computed
    /// without overflow.
    int64_t SampleTimeNs() const {
        return request_time_ns + (response_time_ns - request_time_ns) / 2;
    }
};

/// The consumers; any may be empty.
struct CaptureSinks {
    std::function<void(const StreamEvent&)> on_m8_stream;
    std::function<void(const Datagram&)> on_m8_datagram;
    std::function<void(const ModbusExchange&)> on_modbus;
};

}  // namespace hatch::capture
