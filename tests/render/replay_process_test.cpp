// End-to-end with the real processes on isolated multicast ports: a short run recorded by
// lcm-logger while deepbin_render (started with no DISPLAY) draws it live; the log played
// by lcm-logplayer into a second renderer gives the same files; deepbin_sim --replay passes
// on the log, catches one flipped pose double (episode, step, item, field) and a truncated log.
// lcm-logger and lcm-logplayer are Debian's, resolved as the launcher does (never from PATH,
// where PyPI's lcm puts wrappers of its own).
#include "files/tool_paths.hpp"
#include "transport/messages.hpp"

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace deepbin {
namespace {

namespace fs = std::filesystem;
const std::string kApps = std::string(DEEPBIN_BUILD_DIR) + "/apps/";

// Ports of this test process's own: 20000 + (pid * 8 + k) % 40000, as the apps tests do,
// so parallel test processes (distinct pids) never share one.
std::string isolatedUrl(int k) {
  return "udpm://239.255.76.67:" + std::to_string(20000 + (::getpid() * 8 + k) % 40000) + "?ttl=0";
}

/// The children started and not yet waited for: a test that stops half-way (a failed ASSERT)
/// leaves none running (ReplayProcessTest::TearDown stops them).
std::set<pid_t>& running() {
  static std::set<pid_t> pids;
  return pids;
}

/// Starts `argv` (argv[0] a path, never looked up on PATH) with stdout and stderr into
/// `log_file` and no DISPLAY; returns its pid.
pid_t spawn(const std::vector<std::string>& argv, const fs::path& log_file) {
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::unsetenv("DISPLAY");
    ::unsetenv("WAYLAND_DISPLAY");
    const int fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  if (pid > 0) running().insert(pid);
  return pid;
}

/// Waits for the process; its exit status, or -1 after `timeout_s` (then it is killed).
int waitExit(pid_t pid, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      running().erase(pid);
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  running().erase(pid);
  return -1;
}

int stop(pid_t pid, double timeout_s = 20.0) {
  ::kill(pid, SIGTERM);
  return waitExit(pid, timeout_s);
}

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool waitForText(const fs::path& log_file, const std::string& text, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (readText(log_file).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

class ReplayProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (const char* app : {"deepbin_sim", "deepbin_agent", "deepbin_render"}) {
      ASSERT_TRUE(fs::exists(kApps + app)) << kApps + app << " is not built";
    }
    dir_ = fs::temp_directory_path() / ("deepbin_render_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    for (const pid_t pid : std::set<pid_t>(running())) stop(pid);
    if (!HasFailure()) fs::remove_all(dir_);
  }

  /// Records one short run (2 episodes, 4 items) into dir_/run.lcmlog; with `live_out`
  /// a renderer draws it live.
  void recordRun(const fs::path& live_out) {
    const std::string url = isolatedUrl(0);
    const pid_t logger = spawn({deepbin::resolveDebianTool("lcm-logger", "liblcm-bin"), "-q", "-f",
                                "--lcm-url=" + url, (dir_ / "run.lcmlog").string()},
                               dir_ / "logger.log");
    pid_t render = -1;
    if (!live_out.empty()) {
      render = spawn({kApps + "deepbin_render", "--lcm-url", url, "--out", live_out.string(), "--queue", "1000"},
                     dir_ / "render_live.log");
      ASSERT_TRUE(waitForText(dir_ / "render_live.log", "listening on", 30)) << readText(dir_ / "render_live.log");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the logger subscribes
    const pid_t sim = spawn({kApps + "deepbin_sim", "--lcm-url", url, "--seed", "7", "--items", "4"}, dir_ / "sim.log");
    const pid_t agent = spawn({kApps + "deepbin_agent", "--lcm-url", url, "--policy", "highest", "--episodes", "2",
                               "--seed", "7", "--out", dir_.string()},
                              dir_ / "agent.log");
    ASSERT_EQ(waitExit(agent, 60), 0) << readText(dir_ / "agent.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(stop(sim), 0) << readText(dir_ / "sim.log");
    if (render > 0) {
      EXPECT_EQ(stop(render), 0) << readText(dir_ / "render_live.log");
    }
    stop(logger);
    ASSERT_TRUE(fs::exists(dir_ / "run.lcmlog"));
  }

  /// deepbin_sim --replay LOG: (exit status, output).
  std::pair<int, std::string> replay(const fs::path& log) {
    const fs::path out = dir_ / "replay.log";
    const pid_t pid = spawn({kApps + "deepbin_sim", "--replay", log.string()}, out);
    const int rc = waitExit(pid, 120);
    return {rc, readText(out)};
  }

  fs::path dir_;
};

std::set<std::string> pngNames(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".png" || e.path().extension() == ".html" || e.path().filename() == "index.md") {
      names.insert(e.path().filename().string());
    }
  }
  return names;
}

TEST_F(ReplayProcessTest, LogPlayedIntoTheRendererGivesTheSameFilesAsTheLiveRun) {
  const fs::path live = dir_ / "live", replayed = dir_ / "replayed";
  recordRun(live);
  const std::set<std::string> live_files = pngNames(live);
  ASSERT_TRUE(live_files.count("ep0000_step00_before.png")) << "live renderer wrote no snapshots";
  ASSERT_TRUE(live_files.count("ep0000_step00_after.png"));
  ASSERT_TRUE(live_files.count("ep0000_sheet.png"));
  ASSERT_TRUE(live_files.count("ep0001_sheet.png"));
  ASSERT_TRUE(live_files.count("index.md"));

  const std::string url = isolatedUrl(1);
  const pid_t render = spawn({kApps + "deepbin_render", "--lcm-url", url, "--out", replayed.string(), "--queue", "1000",
                              "--idle-exit-s", "30"},
                             dir_ / "render_replay.log");
  ASSERT_TRUE(waitForText(dir_ / "render_replay.log", "listening on", 30));
  const pid_t player = spawn({deepbin::resolveDebianTool("lcm-logplayer", "liblcm-bin"), "-s", "4",
                              "--lcm-url=" + url, (dir_ / "run.lcmlog").string()},
                             dir_ / "player.log");
  ASSERT_EQ(waitExit(player, 60), 0) << readText(dir_ / "player.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(stop(render), 0) << readText(dir_ / "render_replay.log");

  EXPECT_EQ(pngNames(replayed), live_files);
  for (const std::string& name : live_files) {
    EXPECT_TRUE(readText(live / name) == readText(replayed / name)) << name << " differs";
  }
  const std::string summary = readText(replayed / "render_summary.json");
  EXPECT_NE(summary.find("\"removals_dropped\": 0"), std::string::npos) << summary;
}

TEST_F(ReplayProcessTest, SimReplayMatchesTheLogAndCatchesOneFlippedPoseDouble) {
  recordRun({});
  const auto [rc, out] = replay(dir_ / "run.lcmlog");
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("replay OK"), std::string::npos) << out;

  // Alter episode 0, step 1, slot 0, position_m[0] by one ulp in every copy of that state.
  int altered = 0, item_id = -1;
  {
    lcm::LogFile in((dir_ / "run.lcmlog").string(), "r");
    lcm::LogFile out_log((dir_ / "altered.lcmlog").string(), "w");
    ASSERT_TRUE(in.good() && out_log.good());
    while (const lcm::LogEvent* event = in.readNextEvent()) {
      lcm::LogEvent copy = *event;
      std::vector<std::uint8_t> bytes(static_cast<const std::uint8_t*>(event->data),
                                      static_cast<const std::uint8_t*>(event->data) + event->datalen);
      if (event->channel == transport::kPileStateChannel) {
        auto decoded = transport::decodeMessage<pile_state_t>(event->data, static_cast<std::size_t>(event->datalen));
        ASSERT_TRUE(decoded) << decoded.error;
        pile_state_t msg = *decoded.message;
        if (msg.episode_id == 0 && msg.step_index == 1 && msg.num_items > 0) {
          msg.items[0].position_m[0] = std::nextafter(msg.items[0].position_m[0], 1.0);
          item_id = msg.items[0].item_id;
          bytes = transport::encodeMessage(msg);
          ++altered;
        }
      }
      copy.data = bytes.data();
      copy.datalen = static_cast<std::int32_t>(bytes.size());
      ASSERT_EQ(out_log.writeEvent(&copy), 0);
    }
  }
  ASSERT_GT(altered, 0) << "the run has no step 1 in episode 0";
  const auto [bad_rc, bad_out] = replay(dir_ / "altered.lcmlog");
  EXPECT_EQ(bad_rc, 1) << bad_out;
  EXPECT_NE(bad_out.find("episode 0 step 1 item " + std::to_string(item_id) + " (slot 0): field position_m[0]"),
            std::string::npos)
      << bad_out;

  // A log cut in the middle of an event: a clear error, not a crash.
  const std::string full = readText(dir_ / "run.lcmlog");
  std::ofstream(dir_ / "truncated.lcmlog", std::ios::binary) << full.substr(0, full.size() * 2 / 3 + 7);
  const auto [cut_rc, cut_out] = replay(dir_ / "truncated.lcmlog");
  EXPECT_EQ(cut_rc, 1) << cut_out;
  EXPECT_NE(cut_out.find("truncated"), std::string::npos) << cut_out;
}

}  // namespace
}  // namespace deepbin
