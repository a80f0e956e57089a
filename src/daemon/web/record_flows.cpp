#include "record_flows.hpp"

namespace hatch::daemon::web {

RecordFlowWriter::RecordFlowWriter(capture::CaptureFileWriter& out, const RecordFlows& flows)
    : out_(out), flows_(flows) {
    const uint32_t host = capture::Ipv4(192, 0, 2, 1);
    host_m8_ = {host, flows_.m8_udp ? flows_.m8_udp_port : uint16_t{0}, {0x02, 0, 0, 0, 0, 1}};
    sensor_ = {flows_.sensor_addr, flows_.sensor_port, {0x02, 0, 0, 0, 0, 2}};
    host_pt_ = {host, 40999, {0x02, 0, 0, 0, 0, 1}};
    pt_server_ = {flows_.pt_addr, flows_.pt_port, {0x02, 0, 0, 0, 0, 3}};
}

RecordFlowWriter::~RecordFlowWriter() = default;

void RecordFlowWriter::M8Packet(int64_t t_ns, std::span<const uint8_t> packet) {
    if (flows_.m8_udp) {
        capture::WriteUdp(out_, t_ns, sensor_, host_m8_, packet, ip_id_++);
        return;
    }
    if (!m8_tcp_) {
        host_m8_.port = next_client_port_++;
        m8_tcp_ = std::make_unique<capture::TcpStreamWriter>(out_, host_m8_, sensor_);
        m8_tcp_->Open(t_ns);
        ++m8_streams_;
    }
    m8_tcp_->Send(t_ns, packet);
}

bool RecordFlowWriter::M8Disconnected(int64_t t_ns) {
    if (!m8_tcp_) {
        return false;
    }
    m8_tcp_->Close(t_ns);
    m8_tcp_.reset();
    return true;
}

bool RecordFlowWriter::PtRead(pt::Table table,
                              uint16_t start,
                              std::span<const uint16_t> words,
                              int64_t request_ns,
                              int64_t response_ns) {
    if (!Records(table)) {
        return true;
    }
    const uint8_t fc = table == pt::Table::kInput ? 4 : 3;
    if (flows_.pt_tcp) {
        if (!modbus_) {
            pt_tcp_ = std::make_unique<capture::TcpStreamWriter>(out_, host_pt_, pt_server_);
            pt_tcp_->Open(request_ns);
            modbus_ = std::make_unique<capture::ModbusTcpWriter>(*pt_tcp_);
        }
        modbus_->Read(request_ns, response_ns, flows_.unit_id, fc, start, words);
        return true;
    }
    capture::ModbusExchange x;
    x.source = capture::ModbusExchange::Source::kSerialRecord;
    x.unit_id = flows_.unit_id;
    x.function_code = fc;
    x.start_address = start;
    x.quantity = static_cast<uint16_t>(words.size());
    x.registers.assign(words.begin(), words.end());
    x.request_time_ns = request_ns;
    x.response_time_ns = response_ns;
    return out_.WritePtRecord(x);
}

void RecordFlowWriter::Close(int64_t t_ns) {
    M8Disconnected(t_ns);
    if (pt_tcp_) {
        pt_tcp_->Close(t_ns);
        modbus_.reset();  // it writes through pt_tcp_
        pt_tcp_.reset();
    }
}

}  // namespace hatch::daemon::web
