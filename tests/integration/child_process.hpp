#pragma once
// A child process running the skylane binary, with its stdout captured: the other participant
// of the multi-process DDS tests. Only the child this object started is ever signalled.
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace skylane::test {

class ChildProcess {
 public:
  // With merge_stderr, the child's stderr (its log) goes into the same captured stream.
  explicit ChildProcess(const std::vector<std::string>& args, bool merge_stderr = false) {
    int fds[2];
    if (pipe(fds) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], STDOUT_FILENO);
      if (merge_stderr) dup2(fds[1], STDERR_FILENO);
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
    rusage ru{};
    if (wait4(pid_, &status, WNOHANG, &ru) == pid_) {
      done_ = true;
      cpu_s_ = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
               1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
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

  // Waits until the captured output contains `text` (true), or the child exits or timeout_s
  // passes (false). For waiting on what a child says instead of guessing how long it takes.
  bool wait_for_output(const std::string& text, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (out_.find(text) == std::string::npos) {
      if (finished() || std::chrono::steady_clock::now() > end) return false;
      drain(20);
    }
    return true;
  }

  // CPU time (user + system, s) the child has used: all of it once it exited, else so far (from
  // /proc, at clock-tick resolution). Unlike wall time, it does not stretch on a loaded machine.
  double cpu_s() {
    if (finished()) return cpu_s_;
    std::ifstream in("/proc/" + std::to_string(pid_) + "/stat");
    std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto paren = stat.rfind(')');  // the command name may hold spaces
    if (paren == std::string::npos) return 0;
    std::istringstream fields(stat.substr(paren + 2));
    std::string f;
    unsigned long long utime = 0, stime = 0;
    for (int i = 3; i <= 15 && fields >> f; ++i) {  // fields 14 and 15: utime, stime (ticks)
      if (i == 14) utime = std::stoull(f);
      if (i == 15) stime = std::stoull(f);
    }
    return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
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
  double cpu_s_ = 0;
  std::string out_;
};

}  // namespace skylane::test
