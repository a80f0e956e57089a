// Test helper: a child process with its stdout and stderr on pipes, stopped by its PID (never
// by name). Lines are read with a timeout (poll), so tests wait on output, not on sleeps.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace hatch::pt::testing {

class ChildProcess {
  public:
    ChildProcess() = default;
    ChildProcess(const ChildProcess&) = delete;
    ChildProcess& operator=(const ChildProcess&) = delete;
    ~ChildProcess() { Kill(SIGTERM); }

    bool Start(const std::vector<std::string>& argv) {
        int out[2];
        int err[2];
        if (pipe2(out, O_CLOEXEC) != 0)
            return false;
        if (pipe2(err, O_CLOEXEC) != 0)
            return false;
        pid_ = fork();
        if (pid_ < 0)
            return false;
        if (pid_ == 0) {
            dup2(out[1], 1);
            dup2(err[1], 2);
            std::vector<char*> args;
            for (const std::string& a : argv)
                args.push_back(const_cast<char*>(a.c_str()));
            args.push_back(nullptr);
            execvp(args[0], args.data());
            _exit(127);
        }
        close(out[1]);
        close(err[1]);
        out_ = out[0];
        err_ = err[0];
        return true;
    }

    /// The next line of stdout (or stderr) within `timeout`, without the newline (at the end of
    /// the output, the unterminated rest).
    std::optional<std::string> ReadLine(std::chrono::milliseconds timeout,
                                        bool from_stderr = false) {
        const int fd = from_stderr ? err_ : out_;
        std::string& buf = from_stderr ? err_buf_ : out_buf_;
        const auto end = std::chrono::steady_clock::now() + timeout;
        while (true) {
            const auto nl = buf.find('\n');
            if (nl != std::string::npos) {
                std::string line = buf.substr(0, nl);
                buf.erase(0, nl + 1);
                return line;
            }
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                end - std::chrono::steady_clock::now());
            if (left.count() <= 0 || fd < 0)
                return std::nullopt;
            pollfd p{fd, POLLIN, 0};
            if (poll(&p, 1, static_cast<int>(left.count())) <= 0)
                continue;
            char chunk[512];
            const ssize_t n = read(fd, chunk, sizeof chunk);
            if (n <= 0) {
                // End of output: a last line without a newline still counts.
                if (buf.empty())
                    return std::nullopt;
                std::string rest;
                rest.swap(buf);
                return rest;
            }
            buf.append(chunk, static_cast<std::size_t>(n));
        }
    }

    /// Sends `sig` to the child by its PID and reaps it.
    void Kill(int sig) {
        if (pid_ > 0) {
            kill(pid_, sig);
            int status = 0;
            waitpid(pid_, &status, 0);
            pid_ = -1;
        }
        if (out_ >= 0)
            close(out_);
        if (err_ >= 0)
            close(err_);
        out_ = err_ = -1;
        out_buf_.clear();
        err_buf_.clear();
    }

    pid_t pid() const { return pid_; }

  private:
    pid_t pid_ = -1;
    int out_ = -1;
    int err_ = -1;
    std::string out_buf_;
    std::string err_buf_;
};

/// Empty when this machine can open a pseudo-terminal; otherwise what is missing. A chroot
/// without devpts mounted fails every pty test with "No such device", which does not name the
/// cause: the tests still run (and fail) there, but their message says what to mount.
inline std::string PtyProblem() {
    const int fd = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (fd >= 0) {
        ::close(fd);
        return {};
    }
    const int e = errno;
    if (e == ENODEV || e == ENOENT || ::access("/dev/pts", F_OK) != 0) {
        return "no /dev/pts (devpts not mounted): pseudo-terminal tests need it";
    }
    return std::string("posix_openpt: ") + std::strerror(e);
}

/// A linked pty pair from socat (drivers/pt/README.md "Testing without hardware"): two paths in a
/// fresh temp dir. Start() returns false with error() saying why (a missing /dev/pts named as
/// such).
class PtyPair {
  public:
    bool Start() {
        error_ = PtyProblem();
        if (!error_.empty())
            return false;
        char tmpl[] = "/tmp/hatch-pt-XXXXXX";
        if (mkdtemp(tmpl) == nullptr)
            return Fail(std::string("mkdtemp: ") + std::strerror(errno));
        dir_ = tmpl;
        a_ = dir_ + "/a";
        b_ = dir_ + "/b";
        if (!socat_.Start(
                {"socat", "-d", "-d", "pty,raw,echo=0,link=" + a_, "pty,raw,echo=0,link=" + b_})) {
            return Fail("socat did not start (is it installed?)");
        }
        // socat logs "starting data transfer loop" once both ptys exist.
        for (int i = 0; i < 10; ++i) {
            const auto line = socat_.ReadLine(std::chrono::milliseconds(5000), true);
            if (!line)
                return Fail("socat said nothing for 5 s, or exited");
            if (line->find("starting data transfer loop") != std::string::npos)
                return true;
        }
        return Fail("socat did not start its transfer loop");
    }
    const std::string& error() const { return error_; }
    ~PtyPair() {
        socat_.Kill(SIGTERM);
        if (!dir_.empty()) {
            unlink(a_.c_str());
            unlink(b_.c_str());
            rmdir(dir_.c_str());
        }
    }
    const std::string& a() const { return a_; }
    const std::string& b() const { return b_; }

  private:
    bool Fail(std::string why) {
        error_ = std::move(why);
        return false;
    }
    ChildProcess socat_;
    std::string error_;
    std::string dir_;
    std::string a_;
    std::string b_;
};

}  // namespace hatch::pt::testing
