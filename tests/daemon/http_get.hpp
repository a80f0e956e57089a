// A blocking HTTP/1.1 client on loopback for the daemon tests that read the page's endpoints
// (the page's own protocol tests are in tests/web): one request per connection, read to EOF.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <string>

namespace hatch::daemon::test {

struct HttpReply {
    int status = 0;  ///< 0: no answer (connection refused, timeout, garbage)
    std::string head, body;
};

inline HttpReply HttpRequest(uint16_t port,
                             const std::string& method,
                             const std::string& path,
                             const std::string& body = {},
                             const std::string& token = {}) {
    HttpReply out;
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        return out;
    }
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        ::close(fd);
        return out;
    }
    std::string req = method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
    if (!token.empty()) {
        req += "X-Hatch-Token: " + token + "\r\n";
    }
    if (method == "POST") {
        req += "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
               "\r\n";
    }
    req += "\r\n" + body;
    if (::send(fd, req.data(), req.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(req.size())) {
        ::close(fd);
        return out;
    }
    std::string all;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < end) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 1000) <= 0) {
            continue;
        }
        char chunk[65536];
        const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
        if (n <= 0) {
            break;
        }
        all.append(chunk, static_cast<std::size_t>(n));
    }
    ::close(fd);
    const std::size_t split = all.find("\r\n\r\n");
    if (all.rfind("HTTP/1.1 ", 0) != 0 || split == std::string::npos) {
        return out;
    }
    out.status = std::stoi(all.substr(9, 3));
    out.head = all.substr(0, split);
    out.body = all.substr(split + 4);
    return out;
}

inline HttpReply HttpGet(uint16_t port, const std::string& path) {
    return HttpRequest(port, "GET", path);
}

/// The sum of a metric's samples in a Prometheus text exposition (every label set), or -1 when
/// the text has no sample of it.
inline double MetricSum(const std::string& text, const std::string& name) {
    double sum = 0.0;
    bool any = false;
    std::size_t at = 0;
    while (at < text.size()) {
        std::size_t eol = text.find('\n', at);
        if (eol == std::string::npos) {
            eol = text.size();
        }
        const std::string line = text.substr(at, eol - at);
        at = eol + 1;
        if (line.rfind(name, 0) != 0 || line.size() == name.size() ||
            (line[name.size()] != ' ' && line[name.size()] != '{')) {
            continue;
        }
        const std::size_t sp = line.rfind(' ');
        sum += std::stod(line.substr(sp + 1));
        any = true;
    }
    return any ? sum : -1.0;
}

}  // namespace hatch::daemon::test
