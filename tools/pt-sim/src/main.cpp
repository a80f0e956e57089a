// pt-sim: the PT simulator as a process (the default map of drivers/pt/README.md), for manual
// checks with mbpoll and for end-to-end tests. Runs until SIGINT or SIGTERM.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>

#include "hatch/pt/pt_sim.hpp"

namespace {

void Usage() {
    std::fprintf(stderr,
                 "usage: pt-sim [--host IP] [--port N] | --rtu DEVICE [--baud B] [--parity N|E|O]\n"
                 "              [--unit ID] [--pan0 DEG] [--tilt0 DEG] [--speed DEG_S]\n"
                 "              [--reply-delay-ms MS]\n"
                 "  TCP by default on 127.0.0.1:1502 (--port 0: ephemeral); prints the port.\n");
}

}  // namespace

int main(int argc, char** argv) {
    hatch::pt::PtSimConfig cfg;
    cfg.tcp_port = 1502;
    try {
        for (int i = 1; i < argc; ++i) {
            const std::string_view a = argv[i];
            auto value = [&]() -> std::string {
                if (i + 1 >= argc)
                    throw std::invalid_argument(std::string(a) + " needs a value");
                return argv[++i];
            };
            if (a == "--host") {
                cfg.tcp_host = value();
            } else if (a == "--port") {
                cfg.tcp_port = std::stoi(value());
            } else if (a == "--rtu") {
                cfg.link = hatch::pt::LinkKind::kRtu;
                cfg.rtu.device = value();
            } else if (a == "--baud") {
                cfg.rtu.baud = std::stoi(value());
            } else if (a == "--parity") {
                cfg.rtu.parity = value().at(0);
            } else if (a == "--unit") {
                cfg.unit_id = std::stoi(value());
            } else if (a == "--pan0") {
                cfg.pan0_deg = std::stod(value());
            } else if (a == "--tilt0") {
                cfg.tilt0_deg = std::stod(value());
            } else if (a == "--speed") {
                cfg.default_speed_deg_s = std::stod(value());
            } else if (a == "--reply-delay-ms") {
                cfg.reply_delay_ns = static_cast<std::int64_t>(std::stod(value()) * 1e6);
            } else {
                Usage();
                return a == "--help" || a == "-h" ? 0 : 2;
            }
        }
        // Block the signals before any thread starts, then wait for one.
        sigset_t set;
        sigemptyset(&set);
        sigaddset(&set, SIGINT);
        sigaddset(&set, SIGTERM);
        pthread_sigmask(SIG_BLOCK, &set, nullptr);
        hatch::pt::PtSimServer sim(cfg);
        sim.Start();
        if (cfg.link == hatch::pt::LinkKind::kTcp) {
            std::printf("PORT %d\n", sim.port());
        } else {
            std::printf("RTU %s\n", cfg.rtu.device.c_str());
        }
        std::fflush(stdout);
        int sig = 0;
        sigwait(&set, &sig);
        sim.Stop();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "pt-sim: %s\n", e.what());
        return 1;
    }
    return 0;
}
