// Starts and watches the launcher's child processes. Each child is spawned (posix_spawn)
// through the child guard (dies with the launcher: PR_SET_PDEATHSIG) in a process group of
// its own, stdout and stderr into its log file, optionally with a readiness pipe (ready only
// when it says so) and a progress pipe; stopped as a group (SIGTERM, then SIGKILL after a
// grace period) and always reaped. A service that dies before it is stopped is a failure,
// reported at once with the tail of its log.
#pragma once

#include <sys/types.h>

#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace deepbin::supervisor {

/// One child to start.
struct ChildSpec {
  std::string name;               // for messages, e.g. "deepbin_sim (worker 1)"
  std::vector<std::string> argv;  // argv[0]: the executable's path (not looked up on PATH)
  std::string log_path;           // stdout and stderr go here (empty: the launcher's own)
  std::string stdout_path;        // when set, stdout goes here instead (a program that prints its result)
  bool append_log = false;        // else the log is truncated
  bool ready_pipe = false;        // the child announces readiness (announceReady)
  bool progress_pipe = false;     // the child reports progress (reportProgress)
  std::string stats_path;         // when set: DEEPBIN_STATS_FILE for its exit stats (an old file removed)
  /// A service runs until stopped: its exit before stop() fails the wait loops. A job (the
  /// agent) is expected to exit; its status is the caller's to judge.
  bool service = true;
};

/// How a child ended.
struct ExitStatus {
  int code = 0;    // exit code when it exited
  int signal = 0;  // the signal that ended it, 0 when it exited
  bool success() const { return signal == 0 && code == 0; }
  /// "exit status 3" or "killed by signal 9 (Killed)".
  std::string describe() const;
  /// The shell's convention: the code, or 128 + the signal.
  int shellCode() const { return signal != 0 ? 128 + signal : code; }
};

/// A child failed (exited early, before readiness, or not ready in time); the message names
/// the child, its pid, how it ended and the tail of its log.
class ChildFailed : public std::runtime_error {
 public:
  ChildFailed(const std::string& what, std::optional<ExitStatus> status)
      : std::runtime_error(what), status_(status) {}
  const std::optional<ExitStatus>& status() const { return status_; }

 private:
  std::optional<ExitStatus> status_;
};

/// The launcher got SIGINT or SIGTERM while waiting.
class StopRequested : public std::runtime_error {
 public:
  explicit StopRequested(int signal);
  int signal() const { return signal_; }

 private:
  int signal_;
};

class Supervisor {
 public:
  using Id = std::size_t;

  struct Options {
    std::string guard_path;      // the child guard executable (apps/deepbin_child_guard)
    double grace_s = 5.0;        // SIGTERM to SIGKILL
    int log_tail_lines = 20;     // lines of a failed child's log in its error
  };

  explicit Supervisor(Options options);
  ~Supervisor();  // stops every child still running
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  /// Spawns the child; throws std::runtime_error naming the program when it cannot.
  Id start(const ChildSpec& spec);
  /// Waits until the child has written its ready line. Throws ChildFailed when it exits
  /// first or is not ready within `timeout_s`, StopRequested on a stop signal; any service
  /// dying meanwhile throws ChildFailed too.
  void waitReady(Id id, double timeout_s);
  /// Waits until the child exits (reaped), calling `tick` about every 50 ms. Throws
  /// ChildFailed when a service dies meanwhile, StopRequested on a stop signal.
  ExitStatus waitExit(Id id, const std::function<void()>& tick = {});
  /// Throws ChildFailed when any service has exited without being stopped.
  void checkServices();
  /// The status when the child has exited (it is then reaped), else nothing.
  std::optional<ExitStatus> exited(Id id);
  /// SIGTERM to the child's process group, SIGKILL after the grace period; reaped.
  ExitStatus stop(Id id);
  /// Stops every child still running, all at once (SIGTERM to every group, one grace period).
  void stopAll();
  /// Sends `signal` to the child's process group without waiting (e.g. SIGTERM to a renderer
  /// that then drains its queue for as long as it needs; waitExit after it). The child is
  /// then no longer a service (its exit is expected).
  void sendSignal(Id id, int signal);

  pid_t pid(Id id) const { return children_.at(id).pid; }
  const ChildSpec& spec(Id id) const { return children_.at(id).spec; }
  /// Complete progress lines received since the last call (progress_pipe children).
  std::vector<std::string> takeProgress(Id id);
  /// The last `lines` lines of the child's log.
  std::string logTail(Id id, int lines) const;
  /// Every child started (their pids, e.g. for a test's orphan check).
  std::size_t size() const { return children_.size(); }

 private:
  struct Child {
    ChildSpec spec;
    pid_t pid = -1;
    int ready_fd = -1;     // read end, -1 when none or closed
    int progress_fd = -1;  // read end
    bool ready = false;
    bool stopping = false;
    std::optional<ExitStatus> status;  // set once reaped
    std::string progress_partial;
    std::vector<std::string> progress_lines;
  };

  bool reapIfExited(Child& child);
  void drainProgress(Child& child);
  void closeFds(Child& child);
  [[noreturn]] void fail(const Child& child, const std::string& what);
  void throwIfStopRequested() const;

  Options options_;
  std::vector<Child> children_;
};

/// Kills the whole process group `pgid` with SIGKILL (a no-op when it is empty).
void killProcessGroup(pid_t pgid);

}  // namespace deepbin::supervisor
