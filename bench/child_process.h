#pragma once
// Child processes for the multi-process benches. A bench re-executes itself
// (/proc/self/exe) with a role flag; parent and child talk over the child's stdin and stdout
// (one text line per message), so the parent can start every child at the same instant
// ("go"), learn what each one published ("done ..."), and stop it by closing its stdin.
// The child gets SIGTERM if the parent dies (PR_SET_PDEATHSIG), so no bench leaves
// publishers behind. Only the children spawned here are ever signalled, by their pid.
// Not thread-safe: one owner thread per ChildProcess.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace tdm::bench {

class ChildProcess {
 public:
  // Starts /proc/self/exe with `args` (argv[1..]). Aborts with a message if fork or the
  // pipes fail (a bench cannot go on without its children).
  static std::unique_ptr<ChildProcess> Spawn(const std::vector<std::string>& args) {
    int to_child[2], from_child[2];
    if (pipe(to_child) != 0 || pipe(from_child) != 0) {
      std::perror("ChildProcess::Spawn: pipe");
      std::abort();
    }
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) {
      std::perror("ChildProcess::Spawn: fork");
      std::abort();
    }
    if (pid == 0) {
      // child: stdin/stdout are the pipes; die with the parent
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() != parent) _exit(3);
      dup2(to_child[0], STDIN_FILENO);
      dup2(from_child[1], STDOUT_FILENO);
      close(to_child[0]);
      close(to_child[1]);
      close(from_child[0]);
      close(from_child[1]);
      std::vector<char*> argv;
      std::string self = "/proc/self/exe";
      argv.push_back(self.data());
      std::vector<std::string> copy = args;
      for (std::string& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv("/proc/self/exe", argv.data());
      std::perror("ChildProcess::Spawn: execv");
      _exit(3);
    }
    close(to_child[0]);
    close(from_child[1]);
    fcntl(from_child[0], F_SETFL, fcntl(from_child[0], F_GETFL) | O_NONBLOCK);
    signal(SIGPIPE, SIG_IGN);  // a child that died must not kill the parent on write
    return std::unique_ptr<ChildProcess>(new ChildProcess(pid, to_child[1], from_child[0]));
  }

  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Closes stdin, then waits up to 10 s for the child; SIGTERM (this pid only) after that.
  ~ChildProcess() {
    CloseStdin();
    if (!reaped_) {
      for (int i = 0; i < 1000 && !TryReap(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (!reaped_) {
        kill(pid_, SIGTERM);
        Wait();
      }
    }
    if (out_fd_ >= 0) close(out_fd_);
  }

  pid_t pid() const { return pid_; }

  bool WriteLine(const std::string& line) {
    if (in_fd_ < 0) return false;
    const std::string text = line + "\n";
    return write(in_fd_, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  }

  void CloseStdin() {
    if (in_fd_ >= 0) close(in_fd_);
    in_fd_ = -1;
  }

  // Complete lines the child wrote so far (never blocks).
  std::vector<std::string> ReadLines() {
    char chunk[4096];
    for (;;) {
      const ssize_t n = read(out_fd_, chunk, sizeof(chunk));
      if (n <= 0) break;
      buffer_.append(chunk, static_cast<size_t>(n));
    }
    std::vector<std::string> lines;
    for (size_t end; (end = buffer_.find('\n')) != std::string::npos;) {
      lines.push_back(buffer_.substr(0, end));
      buffer_.erase(0, end + 1);
    }
    return lines;
  }

  // The next line, waiting up to `timeout_s`; nullopt on timeout or when the child closed
  // its stdout.
  std::optional<std::string> WaitLine(double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      if (!pending_.empty()) {
        std::string line = pending_.front();
        pending_.erase(pending_.begin());
        return line;
      }
      for (std::string& line : ReadLines()) pending_.push_back(std::move(line));
      if (!pending_.empty()) continue;
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd p{out_fd_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) > 0 && (p.revents & (POLLHUP | POLLERR)) &&
          !(p.revents & POLLIN)) {
        return std::nullopt;
      }
    }
  }

  // Blocks until the child exits; its exit code (128 + signal if killed).
  int Wait() {
    if (reaped_) return exit_code_;
    int status = 0;
    waitpid(pid_, &status, 0);
    Record(status);
    return exit_code_;
  }

 private:
  ChildProcess(pid_t pid, int in_fd, int out_fd) : pid_(pid), in_fd_(in_fd), out_fd_(out_fd) {}
  bool TryReap() {
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) Record(status);
    return reaped_;
  }
  void Record(int status) {
    reaped_ = true;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

  pid_t pid_;
  int in_fd_;
  int out_fd_;
  bool reaped_ = false;
  int exit_code_ = 0;
  std::string buffer_;
  std::vector<std::string> pending_;
};

// Child side: true once the parent closed our stdin (EOF). Lines the parent wrote are
// appended to `lines` if not null. Never blocks.
inline bool StdinClosed(std::vector<std::string>* lines = nullptr) {
  static std::string buffer;
  pollfd p{STDIN_FILENO, POLLIN, 0};
  while (poll(&p, 1, 0) > 0) {
    char chunk[1024];
    const ssize_t n = read(STDIN_FILENO, chunk, sizeof(chunk));
    if (n <= 0) return true;
    buffer.append(chunk, static_cast<size_t>(n));
    for (size_t end; (end = buffer.find('\n')) != std::string::npos;) {
      if (lines != nullptr) lines->push_back(buffer.substr(0, end));
      buffer.erase(0, end + 1);
    }
  }
  return false;
}

// Child side: blocks until the parent writes a line; nullopt on EOF.
inline std::optional<std::string> ReadStdinLine() {
  std::string line;
  for (;;) {
    char c = 0;
    const ssize_t n = read(STDIN_FILENO, &c, 1);
    if (n <= 0) return std::nullopt;
    if (c == '\n') return line;
    line += c;
  }
}

// Child side: writes one line to stdout (the parent's pipe) and flushes it.
inline void TellParent(const std::string& line) {
  std::fputs((line + "\n").c_str(), stdout);
  std::fflush(stdout);
}

}  // namespace tdm::bench
