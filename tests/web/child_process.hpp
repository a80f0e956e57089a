// A child process with pipes on its stdin and stdout, for tests that drive a real client
// (Python's http.client, curl, Prometheus, Chromium) and read what it prints line by line. It is
// stopped by its own PID, never by name.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace hatch::test {

class ChildProcess {
  public:
    /// Starts argv[0] (looked up in PATH) with the given arguments.
    explicit ChildProcess(const std::vector<std::string>& argv) {
        int in[2], out[2];
        if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0) {
            throw std::runtime_error("pipe failed");
        }
        pid_ = ::fork();
        if (pid_ < 0) {
            throw std::runtime_error("fork failed");
        }
        if (pid_ == 0) {
            ::dup2(in[0], 0);
            ::dup2(out[1], 1);
            std::vector<char*> args;
            for (const std::string& a : argv) {
                args.push_back(const_cast<char*>(a.c_str()));
            }
            args.push_back(nullptr);
            ::execvp(args[0], args.data());
            ::_exit(127);
        }
        ::close(in[0]);
        ::close(out[1]);
        stdin_ = in[1];
        stdout_ = out[0];
    }
    ~ChildProcess() {
        CloseStdin();
        if (pid_ > 0 && !exited_) {
            ::kill(pid_, SIGKILL);
            (void)Wait();
        }
        if (stdout_ >= 0) {
            ::close(stdout_);
        }
    }
    ChildProcess(const ChildProcess&) = delete;
    ChildProcess& operator=(const ChildProcess&) = delete;

    /// The next line of its stdout (without the newline), or nullopt at its end or after
    /// `timeout_s` without one.
    std::optional<std::string> ReadLine(double timeout_s = 30.0) {
        const auto deadline = std::chrono::steady_clock::now() +
                              std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
        for (;;) {
            const std::size_t nl = buffer_.find('\n');
            if (nl != std::string::npos) {
                std::string line = buffer_.substr(0, nl);
                buffer_.erase(0, nl + 1);
                return line;
            }
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                                  deadline - std::chrono::steady_clock::now())
                                  .count();
            if (left <= 0) {
                return std::nullopt;
            }
            pollfd p{stdout_, POLLIN, 0};
            if (::poll(&p, 1, static_cast<int>(left)) <= 0) {
                continue;
            }
            char chunk[4096];
            const ssize_t n = ::read(stdout_, chunk, sizeof chunk);
            if (n <= 0) {
                if (buffer_.empty()) {
                    return std::nullopt;
                }
                std::string rest;
                rest.swap(buffer_);
                return rest;
            }
            buffer_.append(chunk, static_cast<std::size_t>(n));
        }
    }
    /// Everything it still prints, until it closes its stdout.
    std::vector<std::string> ReadAll(double timeout_s = 60.0) {
        std::vector<std::string> lines;
        while (auto l = ReadLine(timeout_s)) {
            lines.push_back(*l);
        }
        return lines;
    }
    void CloseStdin() {
        if (stdin_ >= 0) {
            ::close(stdin_);
            stdin_ = -1;
        }
    }
    void Terminate() {
        if (pid_ > 0 && !exited_) {
            ::kill(pid_, SIGTERM);
        }
    }
    /// Its exit status (128 + signal when killed).
    int Wait() {
        if (exited_) {
            return status_;
        }
        int st = 0;
        while (::waitpid(pid_, &st, 0) < 0) {
        }
        exited_ = true;
        status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        return status_;
    }
    pid_t pid() const { return pid_; }

  private:
    pid_t pid_ = -1;
    int stdin_ = -1, stdout_ = -1;
    std::string buffer_;
    bool exited_ = false;
    int status_ = 0;
};

}  // namespace hatch::test
