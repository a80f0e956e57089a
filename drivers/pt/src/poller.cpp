// PT poller (drivers/pt/README.md "Rules the code keeps", "Timestamps and sample checks").
#include "hatch/pt/poller.hpp"

#include <modbus.h>
#include <poll.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <mutex>
#include <optional>
#include <stdexcept>

#include "hatch/pt/bounded_queue.hpp"
#include "hatch/pt/sample_checks.hpp"

namespace hatch::pt {
namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kSleepSliceNs = 20'000'000;  // how often long waits look at the stop flag

timespec ToTimespec(std::int64_t ns) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
    ts.tv_nsec = static_cast<long>(ns % kNsPerS);
    return ts;
}

std::int64_t ThreadCpuNs() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

bool IsException(int err) {
    return err > MODBUS_ENOBASE && err <= EMBXGTAR;
}
bool IsProtocolError(int err) {
    return err == EMBBADCRC || err == EMBBADDATA || err == EMBBADEXC || err == EMBUNKEXC ||
           err == EMBMDATA || err == EMBBADSLAVE;
}

}  // namespace

std::int64_t MonotonicNowNs() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

struct Poller::Impl {
    Impl(RegisterMap m, PollerConfig c, SampleCallback s, CommandCallback cc)
        : map(std::move(m)),
          cfg(std::move(c)),
          on_sample(std::move(s)),
          on_command(std::move(cc)),
          commands(cfg.command_queue_capacity),
          assembler(map, cfg.frozen_polls) {
        rtts.reserve(cfg.rtt_window);
    }
    ~Impl() { CloseContext(); }

    void Run();
    bool Connect();
    void CloseContext();
    void PollOnce();
    void SendCommands();
    void HandleError(int err);
    bool InputWithin(std::int64_t window_ns);
    void DrainLateReplies();
    void WaitUntil(std::int64_t deadline_ns);
    void RecordRtt(std::int64_t rtt_ns);
    std::int64_t MedianRtt() const { return median_rtt_ns; }

    RegisterMap map;
    PollerConfig cfg;
    SampleCallback on_sample;
    CommandCallback on_command;
    ExchangeCallback on_exchange;
    BoundedQueue<PtCommand> commands;
    std::atomic<bool> stop{false};

    // Poller-thread state.
    modbus_t* ctx = nullptr;
    bool connected = false;
    std::uint32_t consecutive_timeouts = 0;
    std::uint32_t consecutive_protocol_errors = 0;
    std::int64_t backoff_ns = 0;
    std::int64_t next_attempt_ns = 0;
    std::int64_t last_io_end_ns = 0;
    std::int64_t silence_ns = 0;  // RTU t3.5
    double char_ns = 0.0;         // RTU time of one character on the wire
    SampleAssembler assembler;    // after map, which it reads
    bool motion_expected = false;
    std::int64_t median_rtt_ns = 0;
    std::vector<std::int64_t> rtt_ring;
    std::size_t rtt_next = 0;

    mutable std::mutex stats_mutex;
    PollerStats stats;               // guarded by stats_mutex
    std::vector<std::int64_t> rtts;  // guarded by stats_mutex (copy of the window)
    bool frozen = false;             // guarded by stats_mutex
};

Poller::Poller(RegisterMap map,
               PollerConfig config,
               SampleCallback on_sample,
               CommandCallback on_command) {
    if (!(config.poll_rate_hz > 0.0) || config.poll_rate_hz > 10000.0) {
        throw std::invalid_argument("pt.poll_rate_hz: must be in (0, 10000]");
    }
    if (config.response_timeout_ns < 1'000'000 || config.response_timeout_ns > 10 * kNsPerS) {
        throw std::invalid_argument("pt.response_timeout_ns: must be in 1 ms .. 10 s");
    }
    if (config.reconnect_min_ns <= 0 || config.reconnect_max_ns < config.reconnect_min_ns) {
        throw std::invalid_argument("pt.reconnect_min_ns/reconnect_max_ns: need 0 < min <= max");
    }
    if (config.max_consecutive_timeouts == 0) {
        throw std::invalid_argument("pt.max_consecutive_timeouts: must be >= 1");
    }
    if (config.rtt_window == 0 || config.rtt_window > 1'000'000) {
        throw std::invalid_argument("pt.rtt_window: must be in 1..1000000");
    }
    if (config.link == LinkKind::kRtu) {
        const RtuLinkConfig& r = config.rtu;
        if (config.unit_id < 1 || config.unit_id > 247) {
            throw std::invalid_argument("pt.unit_id: RTU needs 1..247");
        }
        if (r.device.empty())
            throw std::invalid_argument("pt.rtu.device: empty");
        if (r.baud <= 0)
            throw std::invalid_argument("pt.rtu.baud: must be > 0");
        if (r.parity != 'N' && r.parity != 'E' && r.parity != 'O') {
            throw std::invalid_argument("pt.rtu.parity: must be N, E or O");
        }
        if (r.data_bits < 5 || r.data_bits > 8) {
            throw std::invalid_argument("pt.rtu.data_bits: must be 5..8");
        }
        if (r.stop_bits != 1 && r.stop_bits != 2) {
            throw std::invalid_argument("pt.rtu.stop_bits: must be 1 or 2");
        }
    } else {
        if (config.unit_id < 0 || config.unit_id > 255) {
            throw std::invalid_argument("pt.unit_id: TCP needs 0..255");
        }
        if (config.tcp.host.empty())
            throw std::invalid_argument("pt.tcp.host: empty");
        if (config.tcp.port < 1 || config.tcp.port > 65535) {
            throw std::invalid_argument("pt.tcp.port: must be 1..65535");
        }
    }
    impl_ = std::make_unique<Impl>(std::move(map), std::move(config), std::move(on_sample),
                                   std::move(on_command));
    impl_->rtt_ring.assign(impl_->cfg.rtt_window, 0);
    if (impl_->cfg.link == LinkKind::kRtu) {
        // t3.5 (drivers/pt/README.md "Rules the code keeps"): 3.5 characters, fixed at 1.75 ms
        // above 19200 baud.
        const RtuLinkConfig& r = impl_->cfg.rtu;
        const int bits = 1 + r.data_bits + (r.parity == 'N' ? 0 : 1) + r.stop_bits;
        impl_->char_ns = bits * 1e9 / r.baud;
        impl_->silence_ns =
            r.baud > 19200 ? 1'750'000 : static_cast<std::int64_t>(3.5 * bits * 1e9 / r.baud);
    }
}

Poller::~Poller() {
    Stop();
}

void Poller::SetExchangeCallback(ExchangeCallback on_exchange) {
    if (!thread_.joinable()) {
        impl_->on_exchange = std::move(on_exchange);
    }
}

void Poller::Start() {
    if (thread_.joinable())
        return;
    impl_->stop = false;
    thread_ = std::thread([this] {
        tid_ = static_cast<int>(syscall(SYS_gettid));
        impl_->Run();
    });
}

void Poller::Stop() {
    if (!thread_.joinable())
        return;
    impl_->stop = true;
    thread_.join();
}

bool Poller::Submit(PtCommand command) {
    if (impl_->commands.TryPush(std::move(command)))
        return true;
    std::lock_guard<std::mutex> lock(impl_->stats_mutex);
    ++impl_->stats.commands_dropped;
    return false;
}

PollerStats Poller::Stats() const {
    std::lock_guard<std::mutex> lock(impl_->stats_mutex);
    PollerStats s = impl_->stats;
    std::vector<std::int64_t> r = impl_->rtts;
    if (!r.empty()) {
        std::sort(r.begin(), r.end());
        s.rtt_p50_ns = r[r.size() / 2];
        s.rtt_p99_ns = r[std::min(r.size() - 1, (r.size() * 99) / 100)];
        s.rtt_max_ns = r.back();
    }
    if (s.state == LinkState::kConnected) {
        if (impl_->frozen) {
            s.state = LinkState::kFrozen;
        } else if (s.samples == 0 ||
                   MonotonicNowNs() - s.last_sample_ns > impl_->cfg.stale_after_ns) {
            s.state = LinkState::kStale;
        }
    }
    return s;
}

void Poller::Impl::WaitUntil(std::int64_t deadline_ns) {
    // Absolute-time sleep (drivers/pt/README.md "Rules the code keeps": pacing with clock_nanosleep
    // TIMER_ABSTIME), in slices so a Stop is seen promptly.
    while (!stop) {
        const std::int64_t now = MonotonicNowNs();
        if (now >= deadline_ns)
            return;
        const timespec ts = ToTimespec(std::min(deadline_ns, now + kSleepSliceNs));
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
        }
    }
}

void Poller::Impl::CloseContext() {
    if (ctx != nullptr) {
        modbus_close(ctx);
        modbus_free(ctx);
        ctx = nullptr;
    }
    connected = false;
}

bool Poller::Impl::Connect() {
    CloseContext();
    if (cfg.link == LinkKind::kTcp) {
        const std::string port = std::to_string(cfg.tcp.port);
        ctx = modbus_new_tcp_pi(cfg.tcp.host.c_str(), port.c_str());
    } else {
        const RtuLinkConfig& r = cfg.rtu;
        ctx = modbus_new_rtu(r.device.c_str(), r.baud, r.parity, r.data_bits, r.stop_bits);
    }
    int err = errno;
    bool ok = ctx != nullptr;
    if (ok) {
        const auto sec = static_cast<std::uint32_t>(cfg.response_timeout_ns / kNsPerS);
        const auto usec = static_cast<std::uint32_t>((cfg.response_timeout_ns % kNsPerS) / 1000);
        modbus_set_slave(ctx, cfg.unit_id);
        modbus_set_response_timeout(ctx, sec, usec);
        modbus_set_byte_timeout(ctx, 0, 0);  // the response timeout covers the whole reply
        // Error recovery stays at the default NONE: LINK mode loops forever (drivers/pt/README.md).
        ok = modbus_connect(ctx) == 0;
        err = errno;
        if (ok && cfg.link == LinkKind::kRtu) {
            if (cfg.rtu.rs485 && modbus_rtu_set_serial_mode(ctx, MODBUS_RTU_RS485) != 0) {
                err = errno;
                ok = false;
            } else {
                modbus_flush(ctx);  // leftovers from an earlier session (drivers/pt/README.md)
            }
        }
    }
    std::lock_guard<std::mutex> lock(stats_mutex);
    if (!ok) {
        ++stats.connect_failures;
        stats.last_errno = err;
        stats.state = LinkState::kDisconnected;
        if (ctx != nullptr) {
            modbus_free(ctx);
            ctx = nullptr;
        }
        return false;
    }
    ++stats.connects;
    stats.state = LinkState::kConnected;
    connected = true;
    consecutive_timeouts = 0;
    consecutive_protocol_errors = 0;
    assembler.Reset();
    return true;
}

void Poller::Impl::RecordRtt(std::int64_t rtt_ns) {
    rtt_ring[rtt_next % rtt_ring.size()] = rtt_ns;
    ++rtt_next;
    const std::size_t n = std::min(rtt_next, rtt_ring.size());
    // The running median for the slow-RTT flag, refreshed every 32 polls (drivers/pt/README.md
    // "Timestamps and sample checks").
    if (rtt_next <= 8 || rtt_next % 32 == 0) {
        std::vector<std::int64_t> tmp(rtt_ring.begin(),
                                      rtt_ring.begin() + static_cast<std::ptrdiff_t>(n));
        std::nth_element(tmp.begin(), tmp.begin() + static_cast<std::ptrdiff_t>(n / 2), tmp.end());
        median_rtt_ns = tmp[n / 2];
        std::lock_guard<std::mutex> lock(stats_mutex);
        rtts = std::move(tmp);
    }
}

void Poller::Impl::HandleError(int err) {
    bool reconnect = false;
    {
        std::lock_guard<std::mutex> lock(stats_mutex);
        stats.last_errno = err;
        if (err == ETIMEDOUT || err == EAGAIN) {
            ++stats.timeouts;
            reconnect = ++consecutive_timeouts >= cfg.max_consecutive_timeouts;
        } else if (IsException(err)) {
            // The device answered: the link is fine.
            const auto code = static_cast<std::size_t>(err - MODBUS_ENOBASE);
            ++stats.exceptions[code < stats.exceptions.size() ? code : 0];
            consecutive_timeouts = 0;
            return;
        } else if (IsProtocolError(err)) {
            ++stats.protocol_errors;
            reconnect = ++consecutive_protocol_errors >= cfg.max_consecutive_timeouts;
        } else {
            ++stats.link_errors;
            reconnect = true;
        }
    }
    if (reconnect) {
        CloseContext();
        std::lock_guard<std::mutex> lock(stats_mutex);
        stats.state = LinkState::kDisconnected;
        return;
    }
    // A late reply would poison the next transaction (drivers/pt/README.md "Rules the code
    // keeps"): let it arrive, then drop it.
    DrainLateReplies();
}

bool Poller::Impl::InputWithin(std::int64_t window_ns) {
    const int fd = ctx != nullptr ? modbus_get_socket(ctx) : -1;
    if (fd < 0) {
        WaitUntil(MonotonicNowNs() + window_ns);
        return false;
    }
    const std::int64_t end = MonotonicNowNs() + window_ns;
    while (!stop) {
        const std::int64_t left = end - MonotonicNowNs();
        if (left <= 0)
            return false;
        pollfd p{fd, POLLIN, 0};
        const auto ms = static_cast<int>(std::min(left, kSleepSliceNs) / 1'000'000) + 1;
        const int rc = poll(&p, 1, ms);
        if (rc > 0)
            return true;
        if (rc < 0 && errno != EINTR)
            return false;
    }
    return false;
}

void Poller::Impl::DrainLateReplies() {
    // Wait for the line to stay quiet for one response time, flushing whatever arrives: a
    // reply a little later than the wait (a busy device, a starved gateway) is dropped too,
    // instead of being read as the next answer. Bounded: a peer that never stops talking
    // costs at most four windows, and the reconnect logic handles the rest.
    for (int i = 0; i < 4 && !stop; ++i) {
        const bool arrived = InputWithin(cfg.response_timeout_ns);
        if (ctx != nullptr)
            modbus_flush(ctx);
        if (!arrived)
            return;
        std::lock_guard<std::mutex> lock(stats_mutex);
        ++stats.late_replies_dropped;
    }
}

void Poller::Impl::SendCommands() {
    while (connected && !stop) {
        std::optional<PtCommand> cmd = commands.TryPop();
        if (!cmd)
            return;
        motion_expected = cmd->expect_motion;
        bool ok = true;
        int err = 0;
        for (const RegisterWrite& w : cmd->writes) {
            if (w.words.empty() || w.words.size() > MODBUS_MAX_WRITE_REGISTERS)
                continue;
            WaitUntil(last_io_end_ns + silence_ns);
            const int rc = modbus_write_registers(ctx, w.address, static_cast<int>(w.words.size()),
                                                  w.words.data());
            last_io_end_ns = MonotonicNowNs();
            if (rc != static_cast<int>(w.words.size())) {
                ok = false;
                err = errno;
                break;
            }
        }
        {
            std::lock_guard<std::mutex> lock(stats_mutex);
            ++(ok ? stats.writes_ok : stats.writes_failed);
        }
        if (on_command)
            on_command(cmd->id, ok, err);
        if (!ok) {
            HandleError(err);
            return;
        }
    }
}

void Poller::Impl::PollOnce() {
    std::array<std::uint16_t, MODBUS_MAX_READ_REGISTERS> regs{};
    std::array<std::uint8_t, MODBUS_MAX_READ_BITS> bits{};
    std::array<std::uint16_t, MODBUS_MAX_READ_BITS> bit_words{};
    assembler.Begin();
    std::int64_t rtt = 0;
    for (const ReadGroup& g : map.read_plan()) {
        WaitUntil(last_io_end_ns + silence_ns);
        if (stop)
            return;
        int rc = -1;
        const std::int64_t t0 = MonotonicNowNs();
        switch (g.table) {
            case Table::kHolding:
                rc = modbus_read_registers(ctx, g.start, g.count, regs.data());
                break;
            case Table::kInput:
                rc = modbus_read_input_registers(ctx, g.start, g.count, regs.data());
                break;
            case Table::kCoil:
                rc = modbus_read_bits(ctx, g.start, g.count, bits.data());
                break;
            case Table::kDiscrete:
                rc = modbus_read_input_bits(ctx, g.start, g.count, bits.data());
                break;
        }
        const int err = errno;
        const std::int64_t t1 = MonotonicNowNs();
        last_io_end_ns = t1;
        {
            std::lock_guard<std::mutex> lock(stats_mutex);
            ++stats.polls;
        }
        if (rc != g.count) {
            HandleError(rc < 0 ? err : EMBBADDATA);
            return;
        }
        if (cfg.link == LinkKind::kRtu && cfg.rtu_min_rtt_fraction > 0.0) {
            // FC03/04: 8-byte request, 5 + 2N-byte response; FC01/02: 5 + ceil(N/8).
            const bool words = g.table == Table::kHolding || g.table == Table::kInput;
            const int bytes = 8 + 5 + (words ? 2 * g.count : (g.count + 7) / 8);
            if (static_cast<double>(t1 - t0) < cfg.rtu_min_rtt_fraction * bytes * char_ns) {
                {
                    std::lock_guard<std::mutex> lock(stats_mutex);
                    ++stats.stale_replies;
                }
                // The answer to this request is still on its way: let it come, then drop it.
                DrainLateReplies();
                return;
            }
        }
        std::span<const std::uint16_t> block(regs.data(), g.count);
        if (g.table == Table::kCoil || g.table == Table::kDiscrete) {
            for (std::size_t i = 0; i < g.count; ++i)
                bit_words[i] = bits[i];
            block = std::span<const std::uint16_t>(bit_words.data(), g.count);
        }
        if (on_exchange && (g.table == Table::kHolding || g.table == Table::kInput)) {
            on_exchange(ReadExchange{g.table, g.start, block, t0, t1});
        }
        // Stamp: the request/response midpoint; uncertainty half the RTT (drivers/pt/README.md
        // "Timestamps and sample checks").
        assembler.AddRead(g.table, g.start, block, t0, t1, g.essential);
        if (g.essential) {
            rtt = t1 - t0;
        }
    }
    consecutive_timeouts = 0;
    consecutive_protocol_errors = 0;
    // Frozen: the device serves a cached value while it says (or we expect) it moves
    // (drivers/pt/README.md "Timestamps and sample checks"); the assembler flags it, as replay's
    // does.
    std::optional<PtSample> sample = assembler.Finish(motion_expected);
    if (!sample) {
        std::lock_guard<std::mutex> lock(stats_mutex);
        ++stats.decode_errors;
        return;
    }
    RecordRtt(rtt);
    PtSample& s = *sample;
    const bool slow =
        rtt > cfg.slow_rtt_floor_ns &&
        static_cast<double>(rtt) > cfg.slow_rtt_factor * static_cast<double>(MedianRtt());
    if (slow)
        s.flags |= kFlagSlowRtt;
    const bool is_frozen = (s.flags & kFlagFrozen) != 0;
    {
        std::lock_guard<std::mutex> lock(stats_mutex);
        ++stats.samples;
        if (slow)
            ++stats.slow_rtt;
        if (is_frozen)
            ++stats.frozen_samples;
        frozen = is_frozen;
        stats.last_sample_ns = s.t_ns;
        stats.thread_cpu_ns = ThreadCpuNs();
    }
    if (on_sample)
        on_sample(s, assembler.reading());
}

void Poller::Impl::Run() {
    const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / cfg.poll_rate_hz));
    backoff_ns = cfg.reconnect_min_ns;
    std::int64_t next = MonotonicNowNs();
    while (!stop) {
        if (!connected) {
            if (!Connect()) {
                // Exponential backoff (drivers/pt/README.md "Rules the code keeps"), never the
                // library's own.
                WaitUntil(MonotonicNowNs() + backoff_ns);
                backoff_ns = std::min(backoff_ns * 2, cfg.reconnect_max_ns);
                continue;
            }
            backoff_ns = cfg.reconnect_min_ns;
            next = MonotonicNowNs();
        }
        WaitUntil(next);
        if (stop)
            break;
        SendCommands();
        if (connected)
            PollOnce();
        next += period_ns;
        const std::int64_t now = MonotonicNowNs();
        if (now >= next + period_ns) {
            // More than a slot behind: skip the missed slots (no burst), keep the phase; the
            // slot in progress is still polled at once, as a late sample beats none.
            const std::int64_t missed = (now - next) / period_ns;
            next += missed * period_ns;
            std::lock_guard<std::mutex> lock(stats_mutex);
            stats.overruns += static_cast<std::uint64_t>(missed);
        }
        if (!connected) {
            // Lost the link in this poll: the reconnect waits the first backoff.
            WaitUntil(MonotonicNowNs() + backoff_ns);
        }
    }
    CloseContext();
    std::lock_guard<std::mutex> lock(stats_mutex);
    stats.state = LinkState::kDisconnected;
    stats.thread_cpu_ns = ThreadCpuNs();
}

}  // namespace hatch::pt
