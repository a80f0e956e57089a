#include "record_ring.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <stdexcept>

namespace hatch::daemon::web {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr uint64_t kBlock = 4096;
constexpr std::size_t kDrainBytes = std::size_t{1} << 20;  // a section drains at this size
constexpr const char* kSegmentPrefix = "seg-";
constexpr const char* kSegmentSuffix = ".pcapng";

// Disk a file of this size takes, as du counts it on the file systems the service uses.
uint64_t Blocks(uint64_t bytes) {
    return (bytes + kBlock - 1) / kBlock * kBlock;
}

uint64_t MiB(double mib) {
    return static_cast<uint64_t>(mib * 1024.0 * 1024.0);
}

std::string SegmentName(uint64_t seq) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%s%010llu%s", kSegmentPrefix,
                  static_cast<unsigned long long>(seq), kSegmentSuffix);
    return buf;
}

std::optional<uint64_t> SegmentSeq(const std::string& name) {
    const std::string pre = kSegmentPrefix, suf = kSegmentSuffix;
    if (name.size() <= pre.size() + suf.size() || name.rfind(pre, 0) != 0 ||
        name.compare(name.size() - suf.size(), suf.size(), suf) != 0) {
        return std::nullopt;
    }
    const std::string digits = name.substr(pre.size(), name.size() - pre.size() - suf.size());
    if (digits.empty() || !std::all_of(digits.begin(), digits.end(), ::isdigit)) {
        return std::nullopt;
    }
    return std::stoull(digits);
}

bool ValidName(const std::string& name) {
    if (name.empty() || name.size() > 64 || name.front() == '.') {
        return false;
    }
    return std::all_of(name.begin(), name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '.' || c == '_' || c == '-';
    });
}

std::string UtcStamp(int64_t t_ns) {
    const auto secs = static_cast<time_t>(t_ns / 1'000'000'000);
    std::tm tm{};
    gmtime_r(&secs, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y%m%dT%H%M%SZ", &tm);
    return buf;
}

int64_t MtimeNs(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        return 0;
    }
    return static_cast<int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
}

void MakeDir(const std::string& dir, const char* key) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || ::access(dir.c_str(), W_OK | X_OK) != 0) {
        throw std::runtime_error(std::string(key) + ": cannot create or write '" + dir + "'" +
                                 (ec ? ": " + ec.message() : std::string()));
    }
}

}  // namespace

void RecordRingConfig::Validate() const {
    const auto positive = [](double v, const char* key) {
        if (!(v > 0.0) || !std::isfinite(v)) {
            throw std::invalid_argument(std::string("record.ring.") + key + ": must be > 0");
        }
    };
    positive(max_minutes, "max_minutes");
    positive(max_mib, "max_mib");
    positive(segment_mib, "segment_mib");
    if (!(saved_max_mib >= 0.0)) {
        throw std::invalid_argument("record.ring.saved_max_mib: must be >= 0");
    }
    if (segment_mib < 1.0 || segment_mib > 1024.0) {
        throw std::invalid_argument("record.ring.segment_mib: must be in [1, 1024]");
    }
    if (max_mib < 2.0 * segment_mib) {
        throw std::invalid_argument(
            "record.ring.max_mib: must be at least twice record.ring.segment_mib");
    }
    if (!(trigger_after_s >= 0.0 && trigger_after_s <= 600.0)) {
        throw std::invalid_argument("record.ring.trigger_after_s: must be in [0, 600]");
    }
    if (!(trigger_min_interval_s >= 0.0)) {
        throw std::invalid_argument("record.ring.trigger_min_interval_s: must be >= 0");
    }
    if (enabled && dir.empty()) {
        throw std::invalid_argument("record.ring.dir: must be set");
    }
}

RecordRing::RecordRing(const RecordRingConfig& config, const RecordFlows& flows)
    : cfg_(config),
      section_(capture::CaptureFileWriter::InMemory()),
      flow_writer_(section_, flows) {
    cfg_.Validate();
    ring_dir_ = (fs::path(cfg_.dir) / "ring").string();
    saved_dir_ = (fs::path(cfg_.dir) / "saved").string();
    MakeDir(ring_dir_, "record.ring.dir");
    MakeDir(saved_dir_, "record.ring.dir");
    max_bytes_ = MiB(cfg_.max_mib);
    segment_bytes_ = MiB(cfg_.segment_mib);
    saved_max_bytes_ = MiB(cfg_.saved_max_mib);
    max_age_ns_ = static_cast<int64_t>(cfg_.max_minutes * 60e9);
    // Twenty segments a window at the least, so the age bound is kept to a twentieth.
    segment_span_ns_ = std::max<int64_t>(max_age_ns_ / 20, 1'000'000'000);
    section_header_bytes_ = section_.bytes().size();
    Adopt();
}

RecordRing::~RecordRing() {
    try {
        Close(latest_ns_);
    } catch (...) {  // a destructor must not throw; failures were counted when they happened
    }
}

void RecordRing::Adopt() {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(ring_dir_, ec)) {
        const std::optional<uint64_t> seq = SegmentSeq(e.path().filename().string());
        if (!seq || !e.is_regular_file()) {
            continue;
        }
        Segment s;
        s.seq = *seq;
        s.path = e.path().string();
        s.bytes = e.file_size();
        s.last_ns = MtimeNs(s.path);
        segments_.push_back(s);
        next_seq_ = std::max(next_seq_, *seq + 1);
    }
    std::sort(segments_.begin(), segments_.end(),
              [](const Segment& a, const Segment& b) { return a.seq < b.seq; });
    for (const auto& e : fs::directory_iterator(saved_dir_, ec)) {
        if (!e.is_directory()) {
            continue;
        }
        SavedSet s;
        s.name = e.path().filename().string();
        s.automatic = s.name.rfind("auto-", 0) == 0;
        for (const auto& f : fs::directory_iterator(e.path(), ec)) {
            if (f.is_regular_file()) {
                s.bytes += Blocks(f.file_size());
            }
        }
        saved_.push_back(s);
    }
    std::sort(saved_.begin(), saved_.end(),
              [](const SavedSet& a, const SavedSet& b) { return a.name < b.name; });
    (void)MakeRoom(0);  // the bound may have shrunk since
    UpdateStats();
}

// ---------------------------------------------------------------- the flows

void RecordRing::NoteTime(int64_t t_ns) {
    latest_ns_ = std::max(latest_ns_, t_ns);
    if (current_first_ns_ == 0) {
        current_first_ns_ = t_ns;
    }
    if (section_.bytes().size() >= kDrainBytes) {
        Drain();
    }
}

void RecordRing::M8Packet(int64_t t_ns, std::span<const uint8_t> packet) {
    if (closed_) {
        return;
    }
    ++stats_.m8_packets;
    flow_writer_.M8Packet(t_ns, packet);
    NoteTime(t_ns);
}

void RecordRing::M8Disconnected(int64_t t_ns) {
    if (closed_ || !flow_writer_.M8Disconnected(t_ns)) {
        return;
    }
    NoteTime(t_ns);
}

void RecordRing::PtRead(pt::Table table,
                        uint16_t start,
                        std::span<const uint16_t> words,
                        int64_t request_ns,
                        int64_t response_ns) {
    if (closed_ || !RecordFlowWriter::Records(table)) {
        return;
    }
    ++stats_.pt_reads;
    // The section is in memory: a pcapng writer there takes every block.
    (void)flow_writer_.PtRead(table, start, words, request_ns, response_ns);
    NoteTime(response_ns);
}

// ---------------------------------------------------------------- segments and disk

void RecordRing::Fail(const std::string& what) {
    ++stats_.write_failures;
    stats_.last_error = what;
}

bool RecordRing::OpenSegment() {
    current_ = {};
    current_.seq = next_seq_;
    current_.path = (fs::path(ring_dir_) / SegmentName(next_seq_)).string();
    fd_ = ::open(current_.path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
    if (fd_ < 0) {
        Fail("cannot create " + current_.path + ": " + std::strerror(errno));
        return false;
    }
    ++next_seq_;
    current_first_ns_ = latest_ns_;
    return true;
}

void RecordRing::CloseSegment() {
    if (fd_ < 0) {
        return;
    }
    ::close(fd_);
    fd_ = -1;
    if (current_.bytes == 0) {
        ::unlink(current_.path.c_str());
        return;
    }
    current_.last_ns = latest_ns_;
    segments_.push_back(current_);
}

void RecordRing::DeleteOldest() {
    if (segments_.empty()) {
        return;
    }
    ::unlink(segments_.front().path.c_str());
    segments_.pop_front();
    ++stats_.segments_deleted;
}

bool RecordRing::MakeRoom(uint64_t more_bytes) {
    const auto used = [&] {
        uint64_t n = fd_ >= 0 ? Blocks(current_.bytes + more_bytes) : Blocks(more_bytes);
        for (const Segment& s : segments_) {
            n += Blocks(s.bytes);
        }
        return n;
    };
    while (used() > max_bytes_ && !segments_.empty()) {
        DeleteOldest();
    }
    return used() <= max_bytes_;
}

bool RecordRing::WriteSection(const std::vector<uint8_t>& bytes) {
    const bool too_long = latest_ns_ - current_first_ns_ > segment_span_ns_;
    if (fd_ >= 0 && current_.bytes > 0 &&
        (current_.bytes + bytes.size() > segment_bytes_ || too_long)) {
        CloseSegment();
    }
    if (fd_ < 0 && !OpenSegment()) {
        stats_.bytes_dropped += bytes.size();
        return false;
    }
    if (!MakeRoom(bytes.size())) {
        Fail("a section of " + std::to_string(bytes.size()) + " bytes is larger than the ring");
        stats_.bytes_dropped += bytes.size();
        return false;
    }
    for (int attempt = 0; attempt < 2; ++attempt) {
        std::size_t done = 0;
        int error = 0;
        while (done < bytes.size()) {
            const ssize_t n = ::pwrite(fd_, bytes.data() + done, bytes.size() - done,
                                       static_cast<off_t>(current_.bytes + done));
            if (n < 0 && errno == EINTR) {
                continue;
            }
            if (n <= 0) {
                error = n < 0 ? errno : ENOSPC;
                break;
            }
            done += static_cast<std::size_t>(n);
        }
        if (error == 0) {
            current_.bytes += bytes.size();
            current_.last_ns = latest_ns_;
            return true;
        }
        // Back to the last whole section, so the segment stays a readable capture; then the
        // oldest data goes to make room for the newest, once.
        if (::ftruncate(fd_, static_cast<off_t>(current_.bytes)) != 0) {
            Fail(current_.path + ": cannot cut back a failed write: " + std::strerror(errno));
        }
        Fail(current_.path + ": " + std::strerror(error));
        if (segments_.empty()) {
            break;
        }
        DeleteOldest();
    }
    stats_.bytes_dropped += bytes.size();
    return false;
}

void RecordRing::Drain() {
    const std::vector<uint8_t>& bytes = section_.bytes();
    if (bytes.size() > section_header_bytes_) {
        (void)WriteSection(bytes);
    }
    // A new section for what follows: the flows keep writing into the same object.
    section_ = capture::CaptureFileWriter::InMemory();
}

void RecordRing::Tick(int64_t now_ns) {
    if (closed_) {
        return;
    }
    Drain();
    while (!segments_.empty() && segments_.front().last_ns < now_ns - max_age_ns_) {
        DeleteOldest();
    }
    if (pending_due_ns_ && now_ns >= *pending_due_ns_) {
        pending_due_ns_.reset();
        (void)Save("auto-" + UtcStamp(now_ns) + "-" + pending_kind_, now_ns);
    }
    UpdateStats();
    stats_.oldest_s =
        segments_.empty() ? 0.0 : static_cast<double>(now_ns - segments_.front().last_ns) * 1e-9;
}

void RecordRing::Close(int64_t t_ns) {
    if (closed_) {
        return;
    }
    flow_writer_.Close(t_ns);
    Drain();
    CloseSegment();
    closed_ = true;
    UpdateStats();
}

// ---------------------------------------------------------------- saving

RingSaveResult RecordRing::Save(const std::string& name, int64_t now_ns) {
    RingSaveResult r;
    r.name = name;
    const auto refuse = [&](const std::string& why) {
        ++stats_.saves_refused;
        stats_.last_error = "save '" + name + "': " + why;
        r.error = why;
        UpdateStats();
        return r;
    };
    if (!ValidName(name)) {
        r.bad_name = true;
        return refuse("a name is 1-64 of A-Z a-z 0-9 . _ - and does not start with a dot");
    }
    const fs::path dir = fs::path(saved_dir_) / name;
    std::error_code ec;
    if (fs::exists(dir, ec)) {
        r.bad_name = true;
        return refuse("a saved set of that name exists");
    }
    // The open segment is closed first: a link to it would grow with the ring.
    if (!closed_) {
        Drain();
        CloseSegment();
    }
    if (segments_.empty()) {
        return refuse("the ring is empty");
    }
    uint64_t bytes = 0;
    for (const Segment& s : segments_) {
        bytes += Blocks(s.bytes);
    }
    const auto saved_total = [&] {
        uint64_t n = 0;
        for (const SavedSet& s : saved_) {
            n += s.bytes;
        }
        return n;
    };
    // Older automatic sets make room for newer ones; a set saved by name is only removed by a
    // person.
    while (saved_total() + bytes > saved_max_bytes_) {
        const auto oldest_auto = std::find_if(saved_.begin(), saved_.end(),
                                              [](const SavedSet& s) { return s.automatic; });
        if (oldest_auto == saved_.end()) {
            break;
        }
        fs::remove_all(fs::path(saved_dir_) / oldest_auto->name, ec);
        saved_.erase(oldest_auto);
        ++stats_.saved_sets_deleted;
    }
    if (saved_total() + bytes > saved_max_bytes_) {
        return refuse("it needs " + std::to_string(bytes) + " bytes and the saved sets may take " +
                      std::to_string(saved_max_bytes_ - std::min(saved_max_bytes_, saved_total())) +
                      " more (record.ring.saved_max_mib)");
    }
    if (!fs::create_directory(dir, ec)) {
        return refuse("cannot create " + dir.string() + ": " + ec.message());
    }
    for (const Segment& s : segments_) {
        const fs::path to = dir / fs::path(s.path).filename();
        // A hard link costs no disk until the ring lets the segment go; where links are not
        // possible the copy is what takes the disk, and it was counted above.
        if (::link(s.path.c_str(), to.c_str()) != 0) {
            fs::copy_file(s.path, to, ec);
            if (ec) {
                fs::remove_all(dir, ec);
                return refuse("cannot keep " + s.path + ": " + ec.message());
            }
        }
        r.files.push_back(to.string());
    }
    saved_.push_back({name, bytes, name.rfind("auto-", 0) == 0});
    ++stats_.saves;
    r.ok = true;
    r.dir = dir.string();
    r.bytes = bytes;
    (void)now_ns;
    UpdateStats();
    return r;
}

void RecordRing::Trigger(RingTrigger kind, int64_t now_ns) {
    const bool enabled =
        kind == RingTrigger::kNotFound ? cfg_.save_on_not_found : cfg_.save_on_fault;
    if (!enabled) {
        return;
    }
    const auto min_ns = static_cast<int64_t>(cfg_.trigger_min_interval_s * 1e9);
    if (pending_due_ns_ || (last_trigger_ns_ && now_ns - *last_trigger_ns_ < min_ns)) {
        ++stats_.triggers_suppressed;
        return;
    }
    ++stats_.triggers;
    last_trigger_ns_ = now_ns;
    pending_due_ns_ = now_ns + static_cast<int64_t>(cfg_.trigger_after_s * 1e9);
    pending_kind_ = NameOf(kRingTriggerNames, kind);
}

// ---------------------------------------------------------------- reporting

void RecordRing::UpdateStats() {
    uint64_t bytes = fd_ >= 0 ? Blocks(current_.bytes) : 0;
    for (const Segment& s : segments_) {
        bytes += Blocks(s.bytes);
    }
    stats_.bytes = bytes;
    stats_.segments = segments_.size() + (fd_ >= 0 ? 1U : 0U);
    uint64_t saved = 0;
    for (const SavedSet& s : saved_) {
        saved += s.bytes;
    }
    stats_.saved_bytes = saved;
}

json RecordRing::StatsJson() const {
    const RecordRingStats& s = stats_;
    return {{"dir", cfg_.dir},
            {"m8_packets", s.m8_packets},
            {"pt_reads", s.pt_reads},
            {"segments", s.segments},
            {"bytes", s.bytes},
            {"max_bytes", max_bytes_},
            {"oldest_s", s.oldest_s},
            {"segments_deleted", s.segments_deleted},
            {"saved_bytes", s.saved_bytes},
            {"saved_max_bytes", saved_max_bytes_},
            {"saves", s.saves},
            {"saves_refused", s.saves_refused},
            {"saved_sets_deleted", s.saved_sets_deleted},
            {"triggers", s.triggers},
            {"triggers_suppressed", s.triggers_suppressed},
            {"write_failures", s.write_failures},
            {"bytes_dropped", s.bytes_dropped},
            {"last_error", s.last_error}};
}

json RecordRing::SavedJson() const {
    json out = json::array();
    for (const SavedSet& s : saved_) {
        out.push_back({{"name", s.name}, {"bytes", s.bytes}, {"automatic", s.automatic}});
    }
    return out;
}

}  // namespace hatch::daemon::web
