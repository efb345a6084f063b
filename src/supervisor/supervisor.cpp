// Child processes of the launcher: spawn, readiness, progress, exit watch, stop by group
// (see supervisor.hpp).
#include "supervisor/supervisor.hpp"

#include "supervisor/child_channel.hpp"
#include "supervisor/exit_stats.hpp"
#include "supervisor/stop_signals.hpp"

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <thread>

extern char** environ;

namespace deepbin::supervisor {
namespace {

using Clock = std::chrono::steady_clock;

/// `fd` moved to a number >= 10 (so it cannot collide with the child's 0..4), close-on-exec.
int moveHigh(int fd) {
  const int high = ::fcntl(fd, F_DUPFD_CLOEXEC, 10);
  const int saved = errno;
  ::close(fd);
  if (high < 0) throw std::runtime_error(fmt::format("fcntl(F_DUPFD_CLOEXEC): {}", std::strerror(saved)));
  return high;
}

/// A pipe {read, write}, both ends high and close-on-exec.
std::pair<int, int> makePipe() {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error(fmt::format("pipe2: {}", std::strerror(errno)));
  return {moveHigh(fds[0]), moveHigh(fds[1])};
}

ExitStatus fromWaitStatus(int status) {
  ExitStatus s;
  if (WIFSIGNALED(status)) {
    s.signal = WTERMSIG(status);
  } else {
    s.code = WEXITSTATUS(status);
  }
  return s;
}

/// This process's environment without the handshake and stats variables, plus `extra`.
std::vector<std::string> childEnvironment(const std::vector<std::string>& extra) {
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry(*e);
    if (entry.rfind(std::string(kReadyFdEnvVar) + "=", 0) == 0) continue;
    if (entry.rfind(std::string(kProgressFdEnvVar) + "=", 0) == 0) continue;
    if (entry.rfind(std::string(kStatsFileEnvVar) + "=", 0) == 0) continue;
    env.push_back(entry);
  }
  env.insert(env.end(), extra.begin(), extra.end());
  return env;
}

std::vector<char*> cStrings(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

/// Closes the file actions and attributes of one spawn on every path.
struct SpawnSetup {
  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attr;
  SpawnSetup() {
    posix_spawn_file_actions_init(&actions);
    posix_spawnattr_init(&attr);
  }
  ~SpawnSetup() {
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
  }
};

}  // namespace

std::string ExitStatus::describe() const {
  if (signal != 0) return fmt::format("killed by signal {} ({})", signal, strsignal(signal));
  return fmt::format("exit status {}", code);
}

StopRequested::StopRequested(int signal)
    : std::runtime_error(fmt::format("stopped by signal {} ({})", signal, strsignal(signal))), signal_(signal) {}

void killProcessGroup(pid_t pgid) {
  if (pgid > 1) ::kill(-pgid, SIGKILL);
}

Supervisor::Supervisor(Options options) : options_(std::move(options)) {
  if (::access(options_.guard_path.c_str(), X_OK) != 0) {
    throw std::runtime_error(fmt::format("child guard '{}' is not an executable file (build target deepbin_child_guard)",
                                         options_.guard_path));
  }
  children_.reserve(64);
}

Supervisor::~Supervisor() {
  try {
    stopAll();
  } catch (...) {
  }
}

Supervisor::Id Supervisor::start(const ChildSpec& spec) {
  if (spec.argv.empty()) throw std::invalid_argument("Supervisor::start: '" + spec.name + "' has no argv");
  if (::access(spec.argv[0].c_str(), X_OK) != 0) {
    throw std::runtime_error(fmt::format("{}: '{}' is not an executable file", spec.name, spec.argv[0]));
  }
  int log_fd = -1;
  if (!spec.log_path.empty()) {
    const int log_flags = O_WRONLY | O_CREAT | O_CLOEXEC | (spec.append_log ? O_APPEND : O_TRUNC);
    const int log_fd0 = ::open(spec.log_path.c_str(), log_flags, 0644);
    if (log_fd0 < 0) {
      throw std::runtime_error(fmt::format("{}: cannot open log file '{}': {}", spec.name, spec.log_path, std::strerror(errno)));
    }
    log_fd = moveHigh(log_fd0);
  }
  int stdout_fd = log_fd;
  if (!spec.stdout_path.empty()) {
    const int fd0 = ::open(spec.stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd0 < 0) {
      const int saved = errno;
      if (log_fd >= 0) ::close(log_fd);
      throw std::runtime_error(fmt::format("{}: cannot open '{}': {}", spec.name, spec.stdout_path, std::strerror(saved)));
    }
    stdout_fd = moveHigh(fd0);
  }
  Child child;
  child.spec = spec;
  int ready_write = -1, progress_write = -1;
  std::vector<std::string> extra_env;
  if (!spec.stats_path.empty()) {
    std::error_code ignored;
    std::filesystem::remove(spec.stats_path, ignored);  // (never a previous run's stats)
    extra_env.push_back(fmt::format("{}={}", kStatsFileEnvVar, spec.stats_path));
  }
  try {
    if (spec.ready_pipe) {
      std::tie(child.ready_fd, ready_write) = makePipe();
      extra_env.push_back(fmt::format("{}={}", kReadyFdEnvVar, kChildReadyFd));
    }
    if (spec.progress_pipe) {
      std::tie(child.progress_fd, progress_write) = makePipe();
      ::fcntl(child.progress_fd, F_SETFL, O_NONBLOCK);
      extra_env.push_back(fmt::format("{}={}", kProgressFdEnvVar, kChildProgressFd));
    }
  } catch (...) {
    if (log_fd >= 0) ::close(log_fd);
    if (stdout_fd != log_fd) ::close(stdout_fd);
    closeFds(child);
    throw;
  }

  SpawnSetup setup;
  posix_spawn_file_actions_addopen(&setup.actions, 0, "/dev/null", O_RDONLY, 0);
  if (stdout_fd >= 0) posix_spawn_file_actions_adddup2(&setup.actions, stdout_fd, 1);
  if (log_fd >= 0) posix_spawn_file_actions_adddup2(&setup.actions, log_fd, 2);
  if (ready_write >= 0) posix_spawn_file_actions_adddup2(&setup.actions, ready_write, kChildReadyFd);
  if (progress_write >= 0) posix_spawn_file_actions_adddup2(&setup.actions, progress_write, kChildProgressFd);
  // Own process group (stopped as a group, and not hit by the terminal's Ctrl-C: the launcher
  // forwards it); default dispositions and an empty mask (the launcher ignores SIGPIPE).
  posix_spawnattr_setpgroup(&setup.attr, 0);
  sigset_t defaults, empty;
  sigemptyset(&defaults);
  for (int s : {SIGINT, SIGTERM, SIGPIPE, SIGHUP, SIGQUIT, SIGCHLD}) sigaddset(&defaults, s);
  sigemptyset(&empty);
  posix_spawnattr_setsigdefault(&setup.attr, &defaults);
  posix_spawnattr_setsigmask(&setup.attr, &empty);
  posix_spawnattr_setflags(&setup.attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK);

  // The guard: deepbin_child_guard PARENT_PID PROGRAM ARGS... (PR_SET_PDEATHSIG, then exec).
  std::vector<std::string> argv{options_.guard_path, std::to_string(::getpid())};
  argv.insert(argv.end(), spec.argv.begin(), spec.argv.end());
  std::vector<std::string> env = childEnvironment(extra_env);
  std::vector<char*> c_argv = cStrings(argv), c_env = cStrings(env);
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, options_.guard_path.c_str(), &setup.actions, &setup.attr, c_argv.data(), c_env.data());
  if (log_fd >= 0) ::close(log_fd);
  if (stdout_fd != log_fd) ::close(stdout_fd);
  if (ready_write >= 0) ::close(ready_write);
  if (progress_write >= 0) ::close(progress_write);
  if (rc != 0) {
    closeFds(child);
    throw std::runtime_error(fmt::format("{}: posix_spawn of '{}' failed: {}", spec.name, spec.argv[0], std::strerror(rc)));
  }
  child.pid = pid;
  children_.push_back(std::move(child));
  return children_.size() - 1;
}

void Supervisor::closeFds(Child& child) {
  if (child.ready_fd >= 0) ::close(child.ready_fd);
  if (child.progress_fd >= 0) ::close(child.progress_fd);
  child.ready_fd = child.progress_fd = -1;
}

bool Supervisor::reapIfExited(Child& child) {
  if (child.status) return true;
  siginfo_t info{};
  // Seen without reaping first: the group is killed while its pid cannot be reused, so a
  // straggler the child left in its group (a grandchild) goes with it.
  if (::waitid(P_PID, static_cast<id_t>(child.pid), &info, WEXITED | WNOHANG | WNOWAIT) != 0) {
    if (errno == ECHILD) {
      child.status = ExitStatus{-1, 0};
      return true;
    }
    return false;
  }
  if (info.si_pid != child.pid) return false;
  killProcessGroup(child.pid);
  int status = 0;
  while (::waitpid(child.pid, &status, 0) < 0 && errno == EINTR) {
  }
  drainProgress(child);
  child.status = fromWaitStatus(status);
  closeFds(child);
  return true;
}

void Supervisor::drainProgress(Child& child) {
  if (child.progress_fd < 0) return;
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::read(child.progress_fd, buffer, sizeof buffer);
    if (n <= 0) break;
    child.progress_partial.append(buffer, static_cast<std::size_t>(n));
  }
  std::size_t newline;
  while ((newline = child.progress_partial.find('\n')) != std::string::npos) {
    child.progress_lines.push_back(child.progress_partial.substr(0, newline));
    child.progress_partial.erase(0, newline + 1);
  }
  constexpr std::size_t kKeptLines = 10000;  // a launcher that never reads must not grow without bound
  if (child.progress_lines.size() > kKeptLines) {
    child.progress_lines.erase(child.progress_lines.begin(),
                               child.progress_lines.end() - static_cast<std::ptrdiff_t>(kKeptLines));
  }
}

std::vector<std::string> Supervisor::takeProgress(Id id) {
  Child& child = children_.at(id);
  drainProgress(child);
  std::vector<std::string> lines;
  lines.swap(child.progress_lines);
  return lines;
}

void Supervisor::sendSignal(Id id, int signal) {
  Child& child = children_.at(id);
  child.stopping = true;
  if (!reapIfExited(child)) ::kill(-child.pid, signal);
}

std::string Supervisor::logTail(Id id, int lines) const {
  const ChildSpec& spec = children_.at(id).spec;
  if (spec.log_path.empty()) return "  (output not logged to a file)\n";
  std::ifstream in(spec.log_path, std::ios::binary);
  // Only the end of a long log is read (a training's agent.log grows for hours).
  constexpr std::streamoff kTailBytes = 64 * 1024;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(size > kTailBytes ? size - kTailBytes : 0);
  std::deque<std::string> tail;
  std::string line;
  if (size > kTailBytes) std::getline(in, line);  // (a partial first line)
  while (std::getline(in, line)) {
    tail.push_back(line);
    if (tail.size() > static_cast<std::size_t>(lines)) tail.pop_front();
  }
  std::string text;
  for (const std::string& l : tail) text += "  | " + l + "\n";
  return text;
}

void Supervisor::fail(const Child& child, const std::string& what) {
  const Id id = static_cast<Id>(&child - children_.data());
  throw ChildFailed(fmt::format("{} (pid {}) {}; last {} lines of {}:\n{}", child.spec.name, child.pid, what,
                                options_.log_tail_lines, child.spec.log_path, logTail(id, options_.log_tail_lines)),
                    child.status);
}

void Supervisor::throwIfStopRequested() const {
  if (const int signal = stopSignalReceived()) throw StopRequested(signal);
}

void Supervisor::checkServices() {
  for (Child& child : children_) {
    if (!child.spec.service || child.stopping || child.status) continue;
    if (reapIfExited(child)) fail(child, child.status->describe() + " while it should have been running");
  }
}

std::optional<ExitStatus> Supervisor::exited(Id id) {
  Child& child = children_.at(id);
  if (reapIfExited(child)) return child.status;
  return std::nullopt;
}

void Supervisor::waitReady(Id id, double timeout_s) {
  Child& child = children_.at(id);
  if (child.ready) return;
  if (child.ready_fd < 0 && !child.status) throw std::logic_error(child.spec.name + ": started without a ready pipe");
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  std::string received;
  bool eof = false;
  for (;;) {
    throwIfStopRequested();
    if (!eof) {
      pollfd p{child.ready_fd, POLLIN, 0};
      if (::poll(&p, 1, 50) > 0) {
        char buffer[64];
        const ssize_t n = ::read(child.ready_fd, buffer, sizeof buffer);
        if (n > 0) received.append(buffer, static_cast<std::size_t>(n));
        if (n == 0) eof = true;  // closed without a line: it exited (or exec'd something that closed it)
      }
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (received.find('\n') != std::string::npos) {
      child.ready = true;
      ::close(child.ready_fd);
      child.ready_fd = -1;
      return;
    }
    if (reapIfExited(child)) fail(child, child.status->describe() + " before it was ready");
    for (Child& other : children_) {
      if (&other != &child && other.spec.service && !other.stopping && !other.status && reapIfExited(other)) {
        fail(other, other.status->describe() + fmt::format(" while {} was starting", child.spec.name));
      }
    }
    if (Clock::now() > deadline) {
      fail(child, eof ? fmt::format("closed its ready pipe without announcing readiness")
                      : fmt::format("not ready after {:.0f} s", timeout_s));
    }
  }
}

ExitStatus Supervisor::waitExit(Id id, const std::function<void()>& tick) {
  for (;;) {
    if (reapIfExited(children_.at(id))) return *children_.at(id).status;
    throwIfStopRequested();
    for (Child& other : children_) {
      if (&other != &children_.at(id) && other.spec.service && !other.stopping && !other.status &&
          reapIfExited(other)) {
        fail(other, other.status->describe() + fmt::format(" while {} was running", children_.at(id).spec.name));
      }
    }
    if (tick) tick();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

ExitStatus Supervisor::stop(Id id) {
  Child& child = children_.at(id);
  child.stopping = true;
  if (reapIfExited(child)) return *child.status;
  ::kill(-child.pid, SIGTERM);
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.grace_s));
  while (Clock::now() < deadline) {
    if (reapIfExited(child)) return *child.status;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  killProcessGroup(child.pid);
  while (!reapIfExited(child)) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return *child.status;
}

void Supervisor::stopAll() {
  for (Child& child : children_) {
    child.stopping = true;
    if (!reapIfExited(child)) ::kill(-child.pid, SIGTERM);
  }
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.grace_s));
  for (;;) {
    bool all = true;
    for (Child& child : children_) all = reapIfExited(child) && all;
    if (all) return;
    if (Clock::now() >= deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (Child& child : children_) {
    if (!child.status) killProcessGroup(child.pid);
  }
  for (Child& child : children_) {
    while (!reapIfExited(child)) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace deepbin::supervisor
