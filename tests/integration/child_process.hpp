#pragma once
// A child process running the skylane binary, with its stdout captured: the other participant
// of the multi-process DDS tests. Only the child this object started is ever signalled.
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <vector>

namespace skylane::test {

class ChildProcess {
 public:
  explicit ChildProcess(const std::vector<std::string>& args) {
    int fds[2];
    if (pipe(fds) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], STDOUT_FILENO);
      close(fds[0]);
      close(fds[1]);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(SKYLANE_BINARY));
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(SKYLANE_BINARY, argv.data());
      _exit(127);
    }
    close(fds[1]);
    out_fd_ = fds[0];
  }
  ~ChildProcess() {
    if (pid_ > 0 && !done_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_fd_ >= 0) close(out_fd_);
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  bool started() const { return pid_ > 0; }

  // Reads what stdout holds now (waits at most wait_ms for something).
  void drain(int wait_ms = 0) {
    pollfd p{out_fd_, POLLIN, 0};
    while (poll(&p, 1, wait_ms) > 0 && (p.revents & (POLLIN | POLLHUP))) {
      char buf[4096];
      const ssize_t n = read(out_fd_, buf, sizeof buf);
      if (n <= 0) break;
      out_.append(buf, static_cast<std::size_t>(n));
      wait_ms = 0;
    }
  }

  // True once the child exited; exit_code() then holds its code (128 + signal if killed).
  bool finished() {
    if (done_) return true;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      done_ = true;
      code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      drain();
    }
    return done_;
  }

  // Waits for the child to exit, draining its stdout; -1 when it outlived timeout_s.
  int wait(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!finished()) {
      if (std::chrono::steady_clock::now() > end) return -1;
      drain(20);
    }
    return code_;
  }

  void terminate(int sig) {
    if (pid_ > 0 && !done_) kill(pid_, sig);
  }

  int exit_code() const { return code_; }
  const std::string& output() const { return out_; }

  // Complete lines printed so far.
  std::vector<std::string> lines() const {
    std::vector<std::string> v;
    std::size_t start = 0;
    for (std::size_t i = 0; i < out_.size(); ++i) {
      if (out_[i] == '\n') {
        v.push_back(out_.substr(start, i - start));
        start = i + 1;
      }
    }
    return v;
  }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  bool done_ = false;
  int code_ = -1;
  std::string out_;
};

}  // namespace skylane::test
