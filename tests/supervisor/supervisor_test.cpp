// The supervisor with small shell children: readiness only when the child says so, a child
// dying before it is ready or while another runs (reported with its log tail), stop by
// process group (grandchildren included, SIGKILL after the grace period), progress lines
// and stop signals.
#include "supervisor/child_channel.hpp"
#include "supervisor/stop_signals.hpp"
#include "supervisor/supervisor.hpp"

#include "scratch_dir.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace sv = deepbin::supervisor;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = deepbin::test::processScratchDir("deepbin_supervisor_test");
  return dir / name;
}

sv::Supervisor::Options options(double grace_s = 2.0) {
  sv::Supervisor::Options o;
  o.guard_path = std::string(DEEPBIN_BUILD_DIR) + "/apps/deepbin_child_guard";
  o.grace_s = grace_s;
  o.log_tail_lines = 5;
  return o;
}

sv::ChildSpec shell(const std::string& name, const std::string& script, bool ready = false, bool service = true) {
  sv::ChildSpec spec;
  spec.name = name;
  spec.argv = {"/bin/sh", "-c", script};
  spec.log_path = scratch(name + ".log").string();
  spec.ready_pipe = ready;
  spec.service = service;
  return spec;
}

/// Pids of the processes in process group `pgid` (from /proc), zombies left out.
std::vector<pid_t> groupMembers(pid_t pgid) {
  std::vector<pid_t> pids;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(entry.path() / "stat");
    std::string stat;
    std::getline(in, stat);
    const std::size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream fields(stat.substr(close + 2));
    char state = 0;
    long ppid = 0, group = 0;
    fields >> state >> ppid >> group;
    if (group == pgid && state != 'Z') pids.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return pids;
}

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

TEST(Supervisor, ReadyOnlyWhenTheChildSaysSo) {
  sv::Supervisor supervisor(options());
  const auto started = Clock::now();
  const auto id = supervisor.start(shell("late_ready", "sleep 0.4; echo ready >&3; exec sleep 30", true));
  supervisor.waitReady(id, 10.0);
  EXPECT_GE(secondsSince(started), 0.35) << "ready before the child wrote its line";
  EXPECT_FALSE(supervisor.exited(id).has_value());
  EXPECT_EQ(groupMembers(supervisor.pid(id)).size(), 1u) << "the child is alone in its own process group";
  EXPECT_NE(::getpgid(supervisor.pid(id)), ::getpgid(0));
}

TEST(Supervisor, SilentChildIsNotReadyAndTimesOut) {
  sv::Supervisor supervisor(options());
  const auto id = supervisor.start(shell("silent", "echo starting up; exec sleep 30", true));
  try {
    supervisor.waitReady(id, 0.5);
    FAIL() << "a child that never announced itself counted as ready";
  } catch (const sv::ChildFailed& e) {
    EXPECT_NE(std::string(e.what()).find("not ready after"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("starting up"), std::string::npos) << "the log tail: " << e.what();
  }
}

TEST(Supervisor, ChildDyingAtStartIsReportedWithItsLogTail) {
  sv::Supervisor supervisor(options());
  const auto started = Clock::now();
  const auto id = supervisor.start(shell("dies_at_start", "echo cannot load the catalog >&2; exit 3", true));
  try {
    supervisor.waitReady(id, 30.0);
    FAIL() << "no error for a child that exited before it was ready";
  } catch (const sv::ChildFailed& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("dies_at_start"), std::string::npos) << what;
    EXPECT_NE(what.find("exit status 3 before it was ready"), std::string::npos) << what;
    EXPECT_NE(what.find("cannot load the catalog"), std::string::npos) << what;
    ASSERT_TRUE(e.status().has_value());
    EXPECT_EQ(e.status()->code, 3);
  }
  EXPECT_LT(secondsSince(started), 5.0) << "reported at once, not after the timeout";
}

TEST(Supervisor, ServiceDyingMidRunStopsTheWaitAtOnce) {
  sv::Supervisor supervisor(options());
  const auto service = supervisor.start(shell("service", "echo ready >&3; sleep 0.5; echo segfault here; kill -SEGV $$", true));
  supervisor.waitReady(service, 10.0);
  const auto job = supervisor.start(shell("job", "exec sleep 30", false, false));
  const auto started = Clock::now();
  try {
    supervisor.waitExit(job);
    FAIL() << "the job's wait did not notice the service dying";
  } catch (const sv::ChildFailed& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("service"), std::string::npos) << what;
    EXPECT_NE(what.find("killed by signal 11"), std::string::npos) << what;
    EXPECT_NE(what.find("while job was running"), std::string::npos) << what;
    EXPECT_NE(what.find("segfault here"), std::string::npos) << what;
  }
  EXPECT_LT(secondsSince(started), 3.0);
  supervisor.stopAll();
  EXPECT_TRUE(supervisor.exited(job).has_value());
}

TEST(Supervisor, JobExitStatusIsReturned) {
  sv::Supervisor supervisor(options());
  const auto job = supervisor.start(shell("job7", "exit 7", false, false));
  int ticks = 0;
  const sv::ExitStatus status = supervisor.waitExit(job, [&] { ++ticks; });
  EXPECT_EQ(status.code, 7);
  EXPECT_EQ(status.shellCode(), 7);
  EXPECT_FALSE(status.success());
}

TEST(Supervisor, StopKillsTheWholeProcessGroup) {
  sv::Supervisor supervisor(options());
  const auto id = supervisor.start(shell("parent_of_two", "sleep 60 & sleep 60 & echo ready >&3; wait", true));
  supervisor.waitReady(id, 10.0);
  const pid_t pgid = supervisor.pid(id);
  for (int i = 0; i < 100 && groupMembers(pgid).size() < 3; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(groupMembers(pgid).size(), 3u) << "the shell and its two sleeps";
  supervisor.stop(id);
  for (int i = 0; i < 100 && !groupMembers(pgid).empty(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(groupMembers(pgid).empty()) << "a grandchild survived the stop";
}

TEST(Supervisor, ChildIgnoringSigtermIsKilledAfterTheGracePeriod) {
  sv::Supervisor supervisor(options(0.5));
  const auto id = supervisor.start(shell("stubborn", "trap '' TERM; echo ready >&3; while :; do sleep 0.05; done", true));
  supervisor.waitReady(id, 10.0);
  const auto started = Clock::now();
  const sv::ExitStatus status = supervisor.stop(id);
  EXPECT_EQ(status.signal, SIGKILL);
  EXPECT_GE(secondsSince(started), 0.45);
  EXPECT_LT(secondsSince(started), 3.0);
}

TEST(Supervisor, ProgressLinesArriveWhole) {
  sv::Supervisor supervisor(options());
  sv::ChildSpec spec = shell("progress", "printf '{\"a\":' >&4; sleep 0.2; printf '1}\\n{\"b\":2}\\n' >&4", false, false);
  spec.progress_pipe = true;
  const auto id = supervisor.start(spec);
  std::vector<std::string> lines;
  supervisor.waitExit(id, [&] {
    for (std::string& l : supervisor.takeProgress(id)) lines.push_back(l);
  });
  for (std::string& l : supervisor.takeProgress(id)) lines.push_back(l);
  EXPECT_EQ(lines, (std::vector<std::string>{"{\"a\":1}", "{\"b\":2}"}));
}

TEST(Supervisor, ChildrenDoNotInheritTheHandshakeOfOthers) {
  sv::Supervisor supervisor(options());
  ::setenv(sv::kReadyFdEnvVar, "3", 1);  // as if the launcher itself had been started by one
  const auto id = supervisor.start(shell("plain", "echo \"ready_fd=[${DEEPBIN_READY_FD:-}]\"", false, false));
  supervisor.waitExit(id);
  ::unsetenv(sv::kReadyFdEnvVar);
  std::ifstream in(supervisor.spec(id).log_path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "ready_fd=[]");
}

TEST(Supervisor, StopSignalEndsTheWait) {
  sv::Supervisor supervisor(options());
  const auto id = supervisor.start(shell("long", "exec sleep 30", false, false));
  std::thread later([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    sv::requestStop(SIGTERM);
  });
  EXPECT_THROW(supervisor.waitExit(id), sv::StopRequested);
  later.join();
  sv::clearStopRequestForTesting();
  supervisor.stopAll();
  EXPECT_TRUE(groupMembers(supervisor.pid(id)).empty());
}

TEST(Supervisor, BadProgramIsAClearError) {
  sv::Supervisor supervisor(options());
  sv::ChildSpec spec = shell("missing", "");
  spec.argv = {"/nonexistent/deepbin_sim"};
  try {
    supervisor.start(spec);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/deepbin_sim"), std::string::npos) << e.what();
  }
}
