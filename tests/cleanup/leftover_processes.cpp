// The ctest cleanup fixture's check that no process started by the test suite outlives it
// (tests/test_processes.cmake). Every test runs with DEEPBIN_TEST_SUITE_RUN=<build folder> in
// its environment, which every process it starts inherits (also one that escapes its parent
// and is re-parented to init); this program runs after the last test (FIXTURES_CLEANUP), scans
// /proc/*/environ for that entry, gives the processes it finds a short bounded grace time to
// end, then fails listing the survivors (pid, parent, age, command line) and stops them
// (SIGTERM, then SIGKILL), so that nothing is left either way.
//
// Not reported: this program and its ancestors (ctest, the shell that ran it), zombies, and
// processes older than the ctest run this program belongs to (a concurrent or interrupted run
// of the same build: listed as a note, left alone).
//
// Usage: deepbin_test_leftovers MARKER_VALUE [--grace-s S (5)]
//        deepbin_test_leftovers --self-test   (starts a stray process and checks it is found)
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

constexpr const char* kMarkerVariable = "DEEPBIN_TEST_SUITE_RUN";

std::string readWhole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// What /proc/<pid>/stat says of a process (fields after the command name in parentheses,
/// which may itself hold spaces and parentheses: the last ')' ends it).
struct ProcStat {
  std::string comm;
  char state = '?';
  pid_t ppid = 0;
  unsigned long long start_ticks = 0;  // field 22: start time after boot [clock ticks]
};

std::optional<ProcStat> readStat(pid_t pid) {
  const std::string text = readWhole("/proc/" + std::to_string(pid) + "/stat");
  const std::size_t open = text.find('('), close = text.rfind(')');
  if (open == std::string::npos || close == std::string::npos || close < open) return std::nullopt;
  ProcStat s;
  s.comm = text.substr(open + 1, close - open - 1);
  std::istringstream rest(text.substr(close + 1));
  std::vector<std::string> fields;  // fields[0] is field 3 (state)
  for (std::string f; rest >> f;) fields.push_back(f);
  if (fields.size() < 20) return std::nullopt;
  s.state = fields[0].empty() ? '?' : fields[0][0];
  s.ppid = static_cast<pid_t>(std::atol(fields[1].c_str()));
  s.start_ticks = std::strtoull(fields[19].c_str(), nullptr, 10);
  return s;
}

/// Whether the process's initial environment holds exactly `entry` ("NAME=value").
bool environHolds(pid_t pid, const std::string& entry) {
  const std::string env = readWhole("/proc/" + std::to_string(pid) + "/environ");
  std::size_t start = 0;
  while (start < env.size()) {
    std::size_t end = env.find('\0', start);
    if (end == std::string::npos) end = env.size();
    if (env.compare(start, end - start, entry) == 0) return true;
    start = end + 1;
  }
  return false;
}

std::string commandLine(pid_t pid) {
  std::string cmd = readWhole("/proc/" + std::to_string(pid) + "/cmdline");
  while (!cmd.empty() && cmd.back() == '\0') cmd.pop_back();
  for (char& c : cmd) {
    if (c == '\0') c = ' ';
  }
  return cmd.empty() ? "(no command line)" : cmd;
}

std::vector<pid_t> allPids() {
  std::vector<pid_t> pids;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (!name.empty() && name.find_first_not_of("0123456789") == std::string::npos) pids.push_back(std::atoi(name.c_str()));
  }
  return pids;
}

struct Scan {
  std::vector<pid_t> leftovers;  // started during this run
  std::vector<pid_t> older;      // started before this run's ctest
};

class LeftoverCheck {
 public:
  explicit LeftoverCheck(std::string marker_value) : entry_(std::string(kMarkerVariable) + "=" + marker_value) {
    // This process and its ancestors are never reported; the nearest ctest among them dates
    // the run (without one, run by hand: every process with the marker counts).
    for (pid_t p = ::getpid(); p > 1;) {
      excluded_.insert(p);
      const std::optional<ProcStat> s = readStat(p);
      if (!s) break;
      if (!run_start_ && p != ::getpid() && s->comm == "ctest") run_start_ = s->start_ticks;
      p = s->ppid;
    }
  }

  Scan scan() const {
    Scan result;
    for (pid_t pid : allPids()) {
      if (excluded_.count(pid) || !environHolds(pid, entry_)) continue;
      const std::optional<ProcStat> s = readStat(pid);
      if (!s || s->state == 'Z' || s->state == 'X') continue;  // gone, or only waiting to be reaped
      (run_start_ && s->start_ticks < *run_start_ ? result.older : result.leftovers).push_back(pid);
    }
    return result;
  }

  /// Scans until no leftover is left or `grace_s` has passed; the last scan.
  Scan waitForLeftoversToEnd(double grace_s) const {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_s);
    for (;;) {
      Scan s = scan();
      if (s.leftovers.empty() || std::chrono::steady_clock::now() >= deadline) return s;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  static void describe(const std::vector<pid_t>& pids) {
    const double ticks_per_s = static_cast<double>(::sysconf(_SC_CLK_TCK));
    const std::optional<double> uptime = [] () -> std::optional<double> {
      std::ifstream in("/proc/uptime");
      double s = 0;
      if (in >> s) return s;
      return std::nullopt;
    }();
    for (pid_t pid : pids) {
      const std::optional<ProcStat> s = readStat(pid);
      std::string age = "?";
      if (s && uptime) age = std::to_string(static_cast<long>(*uptime - s->start_ticks / ticks_per_s)) + " s";
      std::printf("  pid %d (parent %d, running for %s): %s\n", pid, s ? s->ppid : -1, age.c_str(),
                  commandLine(pid).c_str());
    }
  }

  /// SIGTERM to each, up to 3 s for them to end, SIGKILL to those left; the pids still there.
  std::vector<pid_t> stop(const std::vector<pid_t>& pids) const {
    for (pid_t pid : pids) ::kill(pid, SIGTERM);
    const auto still_there = [&] {
      std::vector<pid_t> left;
      const Scan s = scan();
      for (pid_t pid : pids) {
        for (pid_t l : s.leftovers) {
          if (l == pid) left.push_back(pid);
        }
      }
      return left;
    };
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    std::vector<pid_t> left = still_there();
    while (!left.empty() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      left = still_there();
    }
    for (pid_t pid : left) ::kill(pid, SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    return still_there();
  }

  const std::string& entry() const { return entry_; }
  bool dated() const { return run_start_.has_value(); }

 private:
  std::string entry_;
  std::set<pid_t> excluded_;
  std::optional<unsigned long long> run_start_;
};

/// The check itself: 0 when nothing outlived the suite, 1 when something did (then stopped).
int check(const std::string& marker_value, double grace_s) {
  const LeftoverCheck check(marker_value);
  const Scan s = check.waitForLeftoversToEnd(grace_s);
  if (!s.older.empty()) {
    std::printf("note: %zu process(es) with %s from before this ctest run (another or an interrupted run of "
                "the same build; not this run's, left alone):\n", s.older.size(), check.entry().c_str());
    LeftoverCheck::describe(s.older);
  }
  if (s.leftovers.empty()) {
    std::printf("no process started by the suite (%s) outlived it%s\n", check.entry().c_str(),
                check.dated() ? "" : " (no ctest above this process: every process with the marker checked)");
    return 0;
  }
  std::printf("FAILED: %zu process(es) started by the suite (%s) still running %.1f s after its last test:\n",
              s.leftovers.size(), check.entry().c_str(), grace_s);
  LeftoverCheck::describe(s.leftovers);
  const std::vector<pid_t> left = check.stop(s.leftovers);
  if (left.empty()) {
    std::printf("all of them stopped now (SIGTERM, then SIGKILL after 3 s)\n");
  } else {
    std::printf("could not stop %zu of them\n", left.size());
  }
  return 1;
}

/// The self-test's expectation: prints the condition and where when it fails, and counts it.
#define SELF_TEST_CHECK(condition)                                                                 \
  do {                                                                                             \
    if (!(condition)) {                                                                            \
      std::printf("self-test: %s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #condition);         \
      ++self_test_failures;                                                                        \
    }                                                                                              \
  } while (false)

/// Starts /bin/sleep with a marker of its own and checks that the check finds it (exit 1), stops
/// it, and then passes (exit 0).
int selfTest() {
  int self_test_failures = 0;
  const std::string marker_value = "self-test-" + std::to_string(::getpid());
  const std::string entry = std::string(kMarkerVariable) + "=" + marker_value;
  const pid_t child = ::fork();
  if (child == 0) {
    char* argv[] = {const_cast<char*>("/bin/sleep"), const_cast<char*>("600"), nullptr};
    char* envp[] = {const_cast<char*>(entry.c_str()), nullptr};
    ::execve(argv[0], argv, envp);
    ::_exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // (its exec done)
  const int found = check(marker_value, 0.5);
  int status = 0;
  const bool stopped = ::waitpid(child, &status, WNOHANG) == child;
  if (!stopped) {
    ::kill(child, SIGKILL);
    ::waitpid(child, &status, 0);
  }
  const int clean = check(marker_value, 0.5);
  SELF_TEST_CHECK(found == 1);  // the stray process was reported
  SELF_TEST_CHECK(stopped);     // ... and stopped by the check
  SELF_TEST_CHECK(clean == 0);  // nothing left afterwards
  std::printf("self-test: %s\n", self_test_failures == 0 ? "passed" : "FAILED");
  return self_test_failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && std::strcmp(argv[1], "--self-test") == 0) return selfTest();
  double grace_s = 5.0;
  if (argc == 4 && std::strcmp(argv[2], "--grace-s") == 0) {
    grace_s = std::atof(argv[3]);
  } else if (argc != 2) {
    std::fprintf(stderr, "usage: %s MARKER_VALUE [--grace-s S] | --self-test\n", argv[0]);
    return 2;
  }
  return check(argv[1], grace_s);
}
