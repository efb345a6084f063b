// A recorded run with tilted grasps and pushes (deepbin_sim + deepbin_planner + deepbin_agent
// --policy random over LCM, recorded by lcm-logger) re-executes bit for bit through
// deepbin_sim --replay with the run's config, and its log holds both kinds of action.
#include "process_harness.hpp"

#include "files/tool_paths.hpp"
#include "transport/messages.hpp"

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <csignal>
#include <filesystem>
#include <thread>

namespace deepbin {
namespace {

namespace fs = std::filesystem;
using namespace test_harness;

TEST(PushReplay, ARunWithTiltedGraspsAndPushesReplaysBitForBit) {
  for (const char* app : {"deepbin_sim", "deepbin_planner", "deepbin_agent"}) {
    ASSERT_TRUE(fs::exists(kApps + app)) << kApps + app << " is not built";
  }
  const fs::path dir = fs::temp_directory_path() / ("deepbin_push_replay_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path config = dir / "run.toml";
  writeFile(config, "[planner]\nmax_approach_tilt_deg = 30.0\napproach_tilt_levels = 1\npushes = true\n");
  const std::string cache = (dir / "graspdb.bin").string();
  std::error_code ec;
  fs::copy_file(fs::path(DEEPBIN_SOURCE_DIR) / "build/graspdb/builtin.bin", cache, ec);  // else it is built

  const std::string url = isolatedUrl(5);
  const fs::path log = dir / "run.lcmlog";
  const pid_t logger = spawn({deepbin::resolveDebianTool("lcm-logger", "liblcm-bin"), "-q", "-f", "--lcm-url=" + url,
                              log.string()},
                             (dir / "logger.log").string());
  const pid_t planner = spawn({kApps + "deepbin_planner", "--lcm-url", url, "--threads", "1", "--graspdb-cache", cache,
                               "--config", config.string()},
                              (dir / "planner.log").string());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the logger subscribes
  const pid_t sim = spawn({kApps + "deepbin_sim", "--lcm-url", url, "--seed", "4", "--items", "6", "--config",
                           config.string()},
                          (dir / "sim.log").string());
  const pid_t agent = spawn({kApps + "deepbin_agent", "--lcm-url", url, "--policy", "random", "--episodes", "3", "--seed",
                             "4", "--config", config.string(), "--out", (dir / "eval").string(),
                             "--first-candidates-timeout-s", "120"},
                            (dir / "agent.log").string());
  const int agent_rc = waitExitCodeFor(agent, 300);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (pid_t p : {sim, planner, logger}) {
    ::kill(p, SIGTERM);
    waitExitCodeFor(p, 20);
  }
  ASSERT_EQ(agent_rc, 0) << readFile(dir / "agent.log") << readFile(dir / "planner.log");

  // The log holds pushes and tilted grasps that were executed.
  int pushes = 0, tilted = 0;
  {
    lcm::LogFile in(log.string(), "r");
    ASSERT_TRUE(in.good());
    while (const lcm::LogEvent* event = in.readNextEvent()) {
      if (event->channel != transport::kActionChannel) continue;
      const auto decoded = transport::decodeMessage<grasp_action_t>(event->data, static_cast<std::size_t>(event->datalen));
      ASSERT_TRUE(decoded.message) << decoded.error;
      const GraspAction action = transport::fromMessage(*decoded.message);
      if (action.kind == GraspAction::Kind::Push) ++pushes;
      if (action.kind == GraspAction::Kind::Grasp && approachTiltRad(action) > 0.1) ++tilted;
    }
  }
  EXPECT_GT(pushes, 0);
  EXPECT_GT(tilted, 0);

  // Re-executed from the logged seeds and actions, every state and result is the same.
  const pid_t replay = spawn({kApps + "deepbin_sim", "--replay", log.string(), "--config", config.string()},
                             (dir / "replay.log").string());
  ASSERT_EQ(waitExitCodeFor(replay, 120), 0) << readFile(dir / "replay.log");
  EXPECT_NE(readFile(dir / "replay.log").find("replay OK"), std::string::npos) << readFile(dir / "replay.log");
  // Without the run's config (no pushes' gripper, other planner) the pushes still replay: the
  // sim needs only the gripper and [sim]; a different gripper would differ, so check that.
  const fs::path other = dir / "other.toml";
  writeFile(other, "[gripper]\nwrist_length_m = 0.0\nfinger_length_m = 0.03\n");
  const pid_t mismatched = spawn({kApps + "deepbin_sim", "--replay", log.string(), "--config", other.string()},
                                 (dir / "replay_other.log").string());
  EXPECT_NE(waitExitCodeFor(mismatched, 120), 0) << readFile(dir / "replay_other.log");
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace deepbin
