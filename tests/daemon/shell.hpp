// A shell command's output and exit status, for the tests that drive real clients (pymodbus,
// mbpoll) as a PLC programmer would run them. popen: the command runs under /bin/sh.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>
#include <utility>

namespace hatch::test {

enum class Stderr { kMerged, kDropped };

/// stdout (with stderr when kMerged) and the exit status; -1 when it could not run or was killed.
inline std::pair<std::string, int> Shell(const std::string& cmd, Stderr err) {
    FILE* f = ::popen((cmd + (err == Stderr::kMerged ? " 2>&1" : " 2>/dev/null")).c_str(), "r");
    if (f == nullptr) {
        return {"", -1};
    }
    std::string out;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, f) != nullptr) {
        out += buf;
    }
    const int status = ::pclose(f);
    return {out, WIFEXITED(status) ? WEXITSTATUS(status) : -1};
}

/// Debian's pymodbus, for Debian's python3 (the clients run under /usr/bin/python3).
inline bool HavePymodbus() {
    return Shell("/usr/bin/python3 -c 'import pymodbus.client'", Stderr::kDropped).second == 0;
}

}  // namespace hatch::test
