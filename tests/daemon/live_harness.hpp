// What the live tests share: a blocking JSON client, the test scene, and one live run (hatch-sim's
// LiveServer in real time, hatchd's LiveDaemon on its own loop thread, a subscribed client).
#pragma once

#include "config.hpp"
#include "hatch/sim/live.hpp"
#include "hatch/sim/scene.hpp"
#include "live.hpp"
#include "truth_match.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace hatch::daemon::test {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------- a JSON client

class JsonClient {
  public:
    ~JsonClient() {
        if (fd_ >= 0) {
            ::close(fd_);
        }
    }
    bool Connect(uint16_t port) {
        fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(port);
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        return fd_ >= 0 && ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    }
    bool Send(const json& j) {
        const std::string line = j.dump() + "\n";
        return ::send(fd_, line.data(), line.size(), MSG_NOSIGNAL) ==
               static_cast<ssize_t>(line.size());
    }
    std::optional<json> Read(std::chrono::milliseconds timeout) {
        const auto end = Clock::now() + timeout;
        while (true) {
            const auto nl = buf_.find('\n');
            if (nl != std::string::npos) {
                const std::string line = buf_.substr(0, nl);
                buf_.erase(0, nl + 1);
                return json::parse(line, nullptr, false);
            }
            const auto left =
                std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
            if (left.count() <= 0) {
                return std::nullopt;
            }
            pollfd p{fd_, POLLIN, 0};
            if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) {
                continue;
            }
            char chunk[65536];
            const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
            if (n <= 0) {
                return std::nullopt;
            }
            buf_.append(chunk, static_cast<std::size_t>(n));
        }
    }
    // The reply to one request (cycle lines of a subscription in between are kept aside).
    std::optional<json> Ask(const json& request, std::vector<json>* cycles = nullptr) {
        if (!Send(request)) {
            return std::nullopt;
        }
        while (auto j = Read(std::chrono::seconds(10))) {
            if (j->value("type", "") == "cycle") {
                if (cycles) {
                    cycles->push_back(*j);
                }
                continue;
            }
            return j;
        }
        return std::nullopt;
    }

  private:
    int fd_ = -1;
    std::string buf_;
};

inline uint16_t FreeUdpPort() {
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    (void)::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    (void)::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(fd);
    return ntohs(a.sin_port);
}

// ---------------------------------------------------------------- the scene and the check

// The rail car of the suite, swept ±50° at 20 deg/s in both directions: a scan every 5 s, so a
// test sees several cycles in a few tens of seconds of real time.
inline sim::Scene TestScene() {
    sim::Scene s = sim::LoadSceneFile(std::string(HATCH_SCENES_DIR) + "/railcar-s1-empty.yaml");
    s.pt.sweep_from_deg = -50.0;
    s.pt.sweep_to_deg = 50.0;
    s.pt.speed_deg_s = 20.0;
    return s;
}

// The simulator on free loopback ports: M8 over TCP, the PT over Modbus/TCP, no device-info port.
inline sim::LiveConfig LoopbackLiveConfig() {
    sim::LiveConfig lc;
    lc.m8_port = 0;
    lc.pt_port = 0;
    lc.device_info_port = -1;
    return lc;
}

inline void TweakConfig(DaemonConfig& c) {
    c.server.port = 0;
    // A test machine running builds beside the test starves threads for 100+ ms at times: the
    // PT samples then have gaps the default 100 ms bound drops firings across (the scan is
    // reported incomplete, rightly). At 20 deg/s on a straight sweep, interpolating across
    // 300 ms is still exact to the register resolution, so the tests allow that much.
    c.pt.track.max_gap_ns = 300'000'000;
    c.scan.trigger = ScanTrigger::kAuto;
    c.scan.bidirectional = true;
    c.scan.pause_s = 0.0;
}

// Corner error of a found cycle against the served truth (one hatch pose: cycle 0).
inline double ErrorVsTruth(const json& cycle, const json& truth) {
    return test::WorstCornerError(cycle, truth["cycles"][0]["corners_p"]);
}

// One live run: the simulator, the daemon on its own loop thread, a subscribed client.
class LiveRun {
  public:
    using Setup = std::function<void(DaemonConfig&, sim::LiveServer&)>;
    LiveRun(sim::LiveConfig lc, const std::string& record_path = {}, const Setup& setup = {})
        : sim_(TestScene(), lc) {
        sim_.Start();
        config_ = ParseConfig(sim_.HatchdYaml(), "live");
        TweakConfig(config_);
        if (setup) {
            setup(config_, sim_);
        }
        LiveOptions opt;
        opt.record_path = record_path;
        daemon_ = std::make_unique<LiveDaemon>(io_, config_, opt);
        daemon_->Start();
        loop_ = std::thread([this] { io_.run(); });
        truth_ = sim_.TruthJson();
    }
    ~LiveRun() { StopDaemon(); }

    void StopDaemon() {
        if (loop_.joinable()) {
            boost::asio::post(io_, [this] { daemon_->Stop(); });
            loop_.join();
        }
        sim_.Stop();
    }

    // Subscribes and collects `n` cycles (or until the timeout).
    std::vector<json> Collect(std::size_t n, std::chrono::seconds timeout) {
        EXPECT_TRUE(client_.Connect(daemon_->json_port()));
        const std::optional<json> r = client_.Ask({{"cmd", "subscribe"}, {"id", 1}}, &pending_);
        EXPECT_TRUE(r && r->value("ok", false)) << (r ? r->dump() : "no reply");
        return More(n, timeout);
    }

    // Further cycles on the subscription Collect opened.
    std::vector<json> More(std::size_t n, std::chrono::seconds timeout) {
        std::vector<json> cycles;
        while (!pending_.empty() && cycles.size() < n) {
            cycles.push_back(pending_.front());
            pending_.erase(pending_.begin());
        }
        const auto end = Clock::now() + timeout;
        while (cycles.size() < n && Clock::now() < end) {
            if (auto j = client_.Read(std::chrono::seconds(1));
                j && j->value("type", "") == "cycle") {
                cycles.push_back(*j);
            }
        }
        return cycles;
    }

    json Status() {
        // Cycles that stream in before the reply are kept for More().
        const std::optional<json> r = client_.Ask({{"cmd", "status"}}, &pending_);
        return r ? (*r)["status"] : json();
    }

    /// A request on the subscribed connection (cycles before its reply are kept for More()).
    std::optional<json> Ask(const json& request) { return client_.Ask(request, &pending_); }

    const json& truth() const { return truth_; }
    LiveDaemon& daemon() { return *daemon_; }
    JsonClient& client() { return client_; }
    const DaemonConfig& config() const { return config_; }
    sim::LiveServer& sim() { return sim_; }

  private:
    sim::LiveServer sim_;
    DaemonConfig config_;
    boost::asio::io_context io_;
    std::unique_ptr<LiveDaemon> daemon_;
    std::thread loop_;
    JsonClient client_;
    std::vector<json> pending_;
    json truth_;
};

}  // namespace hatch::daemon::test
