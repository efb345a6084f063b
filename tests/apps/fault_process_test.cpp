// Fault tests with real processes (sim + planner + training agent on an isolated LCM port):
// kill -9 of the agent, the simulator and the planner mid-training, an unwritable run folder
// and checkpoint, and a flood of junk messages during an evaluation.
#include "apps/process_harness.hpp"
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <random>
#include <csignal>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <sys/mount.h>
#include <sys/wait.h>
#include <sched.h>
#include <unistd.h>

namespace {

using namespace deepbin::test_harness;

// Restarted processes append to their logs, so every kill and restart stays readable.
pid_t spawnLogged(const std::vector<std::string>& argv, const std::string& log_file) {
  return spawn(argv, log_file, /*append=*/true);
}


void killHard(pid_t pid) {
  ::kill(pid, SIGKILL);
  waitExitCode(pid);
}

/// Polls `done` every 50 ms for up to `timeout_s`.
bool waitFor(double timeout_s, const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return done();
}

/// Every number N of the lines matching `pattern` (one capture group) in the log, in order.
std::vector<long> loggedNumbers(const std::filesystem::path& log, const std::string& pattern) {
  const std::string text = readFile(log);
  const std::regex re(pattern);
  std::vector<long> numbers;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it) {
    numbers.push_back(std::stol((*it)[1].str()));
  }
  return numbers;
}

long lastCheckpointSteps(const std::filesystem::path& agent_log) {
  const std::vector<long> n = loggedNumbers(agent_log, "checkpoint at ([0-9]+) steps");
  return n.empty() ? -1 : n.back();
}

std::vector<std::string> csvRows(const std::filesystem::path& path) {
  std::istringstream in(readFile(path));
  std::vector<std::string> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (!line.empty()) rows.push_back(line);
  }
  return rows;
}

long rowStep(const std::string& row) {  // curve.csv: episode,step,return,running_average,epsilon,loss
  std::stringstream ls(row);
  std::string episode, step;
  std::getline(ls, episode, ',');
  std::getline(ls, step, ',');
  return std::stol(step);
}

struct TempDir {
  std::filesystem::path path = std::filesystem::temp_directory_path() /
                               ("deepbin_fault_test_" + std::to_string(::getpid()));
  TempDir() { std::filesystem::create_directories(path); }
  ~TempDir() { std::filesystem::remove_all(path); }
};

/// One training setup: planner, simulator and agent on one isolated URL, logs in `dir`.
struct TrainingRun {
  std::filesystem::path dir;
  std::string url;
  std::filesystem::path out;
  std::string graspdb_cache;
  pid_t planner = -1, sim = -1, agent = -1;
  int sim_starts = 0;

  TrainingRun(const std::filesystem::path& d, int url_offset) : dir(d), url(isolatedUrl(url_offset)), out(d / "train") {
    // A copy of the cached grasp database of the main build, if any (else the planner builds one).
    graspdb_cache = (dir / "graspdb.bin").string();
    const std::filesystem::path shared_cache = std::filesystem::path(DEEPBIN_SOURCE_DIR) / "build/graspdb/builtin.bin";
    std::error_code ec;
    if (std::filesystem::exists(shared_cache)) std::filesystem::copy_file(shared_cache, graspdb_cache, ec);
  }
  ~TrainingRun() {
    for (pid_t p : {agent, sim, planner}) {
      if (p > 0) killHard(p);
    }
  }
  void startPlanner() {
    planner = spawnLogged({kApps + "deepbin_planner", "--lcm-url", url, "--threads", "1", "--graspdb-cache", graspdb_cache},
                    (dir / "planner.log").string());
  }
  void startSim(const std::vector<std::string>& extra = {}) {
    // A restarted simulator starts at a new episode id (as the README advises).
    std::vector<std::string> argv = {kApps + "deepbin_sim", "--lcm-url", url, "--seed", "3", "--items", "4",
                                     "--first-episode", std::to_string(10000 * sim_starts++)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    sim = spawnLogged(argv, (dir / "sim.log").string());
  }
  void startAgent(long steps, long checkpoint_every, bool resume, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv = {kApps + "deepbin_agent", "--lcm-url", url, "--policy", "dqn", "--train",
                                     "--features", "simple", "--model", "mlp", "--steps", std::to_string(steps),
                                     "--checkpoint-every", std::to_string(checkpoint_every), "--seed", "2",
                                     "--out", out.string(), "--first-state-timeout-s", "50",
                                     "--first-candidates-timeout-s", "50"};
    if (resume) argv.push_back("--resume");
    argv.insert(argv.end(), extra.begin(), extra.end());
    agent = spawnLogged(argv, (dir / "agent.log").string());
  }
  std::string logs() const {
    return "--- agent.log\n" + readFile(dir / "agent.log") + "--- sim.log (tail)\n" + tail(dir / "sim.log") +
           "--- planner.log (tail)\n" + tail(dir / "planner.log");
  }
  static std::string tail(const std::filesystem::path& p) {
    const std::string t = readFile(p);
    return t.size() > 3000 ? t.substr(t.size() - 3000) : t;
  }
};

bool appsBuilt() {
  for (const char* app : {"deepbin_sim", "deepbin_planner", "deepbin_agent"}) {
    if (!std::filesystem::exists(kApps + app)) return false;
  }
  return true;
}

// kill -9 of the agent after a few checkpoints; --resume continues from the last one: its
// steps, the replay (no transition older than the checkpoint lost) and the learning curve.
TEST(FaultProcess, AgentKilledMidTrainingResumesFromItsLastCheckpoint) {
  ASSERT_TRUE(appsBuilt()) << "build app_deepbin_sim, app_deepbin_planner, app_deepbin_agent first";
  TempDir temp;
  TrainingRun run(temp.path, 5);
  run.startPlanner();
  run.startSim();
  run.startAgent(1000000, 20, false);
  ASSERT_TRUE(waitFor(50, [&] { return lastCheckpointSteps(temp.path / "agent.log") >= 40; })) << run.logs();
  killHard(run.agent);
  run.agent = -1;
  const long logged_steps = lastCheckpointSteps(temp.path / "agent.log");
  // What was on disk at the kill (the checkpoint may be one newer than the last log line).
  const std::vector<std::string> curve_at_kill = csvRows(run.out / "curve.csv");
  const std::vector<std::string> workers_at_kill = csvRows(run.out / "curve_workers.csv");
  const auto replay_size_at_kill = std::filesystem::file_size(run.out / "replay.bin");
  ASSERT_FALSE(curve_at_kill.empty());

  std::filesystem::rename(temp.path / "agent.log", temp.path / "agent_killed.log");
  const long target = logged_steps + 40;
  run.startAgent(target, 20, true);
  const int code = waitExitCodeFor(run.agent, 50);
  run.agent = -1;
  ASSERT_EQ(code, 0) << run.logs();

  // The resume started at the checkpoint's steps with every transition of them in replay.
  const std::vector<long> resumed_steps = loggedNumbers(temp.path / "agent.log", "resumed from .* at ([0-9]+) steps");
  const std::vector<long> resumed_replay = loggedNumbers(temp.path / "agent.log", "updates, ([0-9]+) transitions in replay");
  ASSERT_EQ(resumed_steps.size(), 1u) << run.logs();
  ASSERT_EQ(resumed_replay.size(), 1u) << run.logs();
  const long checkpoint_steps = resumed_steps[0];
  EXPECT_GE(checkpoint_steps, logged_steps);
  EXPECT_GE(resumed_replay[0], checkpoint_steps);  // one transition per step; the capacity (1e5) is far away
  EXPECT_GE(lastCheckpointSteps(temp.path / "agent.log"), target);
  EXPECT_GE(std::filesystem::file_size(run.out / "replay.bin"), replay_size_at_kill);

  // The curve: every row on disk up to the checkpoint's step is still there, unchanged and in
  // order, and rows after it continue (steps grow, episode numbers consecutive).
  const std::vector<std::string> curve_after = csvRows(run.out / "curve.csv");
  std::size_t kept = 0;
  for (const std::string& row : curve_at_kill) {
    if (rowStep(row) > checkpoint_steps) break;
    ASSERT_LT(kept, curve_after.size());
    EXPECT_EQ(curve_after[kept], row) << "row " << kept;
    ++kept;
  }
  EXPECT_GT(kept, 0u);
  EXPECT_GT(curve_after.size(), kept) << "no episode after the resume";
  for (std::size_t i = 1; i < curve_after.size(); ++i) {
    EXPECT_GE(rowStep(curve_after[i]), rowStep(curve_after[i - 1])) << curve_after[i];
    EXPECT_EQ(std::stol(curve_after[i]), std::stol(curve_after[i - 1]) + 1) << curve_after[i];
  }
  // curve_workers.csv continues too: one row per curve row, the kept ones unchanged, numbered on.
  const std::vector<std::string> workers_after = csvRows(run.out / "curve_workers.csv");
  ASSERT_EQ(workers_after.size(), curve_after.size());
  ASSERT_GE(workers_at_kill.size(), kept);
  for (std::size_t i = 0; i < kept; ++i) EXPECT_EQ(workers_after[i], workers_at_kill[i]) << "row " << i;
  for (std::size_t i = 0; i < workers_after.size(); ++i) EXPECT_EQ(std::stol(workers_after[i]), static_cast<long>(i));
}

// kill -9 of the simulator, then of the planner, each restarted: the same agent goes on
// training (its step counter keeps growing) and finishes normally.
TEST(FaultProcess, SimulatorAndPlannerKilledMidTrainingTrainingGoesOn) {
  ASSERT_TRUE(appsBuilt()) << "build app_deepbin_sim, app_deepbin_planner, app_deepbin_agent first";
  TempDir temp;
  TrainingRun run(temp.path, 6);
  run.startPlanner();
  run.startSim();
  run.startAgent(1000000, 10, false);
  const std::filesystem::path log = temp.path / "agent.log";
  ASSERT_TRUE(waitFor(40, [&] { return lastCheckpointSteps(log) >= 20; })) << run.logs();

  killHard(run.sim);
  const long steps_at_sim_kill = lastCheckpointSteps(log);
  run.startSim();
  ASSERT_TRUE(waitFor(40, [&] { return lastCheckpointSteps(log) >= steps_at_sim_kill + 20; }))
      << "no training after the simulator's restart\n" << run.logs();

  killHard(run.planner);
  const long steps_at_planner_kill = lastCheckpointSteps(log);
  run.startPlanner();
  ASSERT_TRUE(waitFor(40, [&] { return lastCheckpointSteps(log) >= steps_at_planner_kill + 20; }))
      << "no training after the planner's restart\n" << run.logs();

  // Episodes of the restarted simulator (ids from 10000) were recorded. (Whether the kill
  // left an episode unfinished, to be discarded, depends on timing: not asserted.)
  EXPECT_FALSE(loggedNumbers(log, "worker 0 episode (1[0-9]{4}): [0-9]+ steps").empty()) << run.logs();
  int status = 0;
  EXPECT_EQ(::waitpid(run.agent, &status, WNOHANG), 0) << "the agent exited\n" << run.logs();
}

// Unwritable outputs (tests run as root, who ignores permission bits, so: paths that fail for
// root too). A run folder under a regular file fails with an error naming the path; a
// checkpoint that cannot be replaced (a directory where its temporary file goes) fails with an
// error naming the file, and the last good checkpoint still resumes.
TEST(FaultProcess, UnwritableRunFolderAndCheckpointGiveClearErrorsAndKeepTheLastCheckpoint) {
  ASSERT_TRUE(appsBuilt()) << "build app_deepbin_sim, app_deepbin_planner, app_deepbin_agent first";
  TempDir temp;
  TrainingRun run(temp.path, 7);
  run.startPlanner();
  run.startSim();

  // 1. --out below a regular file.
  const std::filesystem::path blocker = temp.path / "not_a_folder";
  std::ofstream(blocker) << "a file\n";
  const std::filesystem::path good_out = run.out;
  run.out = blocker / "train";
  run.startAgent(1000000, 5, false);
  const int bad_code = waitExitCodeFor(run.agent, 50);
  run.agent = -1;
  const std::string bad_log = readFile(temp.path / "agent.log");
  EXPECT_NE(bad_code, 0) << run.logs();
  EXPECT_LT(bad_code, 128) << "killed by a signal (crash?)\n" << run.logs();
  EXPECT_NE(bad_log.find((blocker / "train").string()), std::string::npos) << "error does not name the folder\n" << bad_log;
  EXPECT_EQ(bad_log.find("recording from episode"), std::string::npos) << "not refused at the start\n" << bad_log;
  std::filesystem::rename(temp.path / "agent.log", temp.path / "agent_bad_out.log");

  // 2. The second checkpoint cannot be written.
  run.out = good_out;
  run.startAgent(1000000, 10, false);
  const std::filesystem::path log = temp.path / "agent.log";
  ASSERT_TRUE(waitFor(50, [&] { return lastCheckpointSteps(log) >= 10; })) << run.logs();
  const std::filesystem::path checkpoint_tmp =
      run.out / ("checkpoint.bin.tmp-" + std::to_string(run.agent));  // files/atomic_file's temporary name
  // (Retried: the agent may be writing that very temporary file at this moment.)
  std::error_code blocked_error;
  for (int i = 0; i < 500 && !std::filesystem::create_directories(checkpoint_tmp / "blocked", blocked_error); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(std::filesystem::is_directory(checkpoint_tmp / "blocked"));
  const int code = waitExitCodeFor(run.agent, 50);
  const long good_steps = lastCheckpointSteps(log);  // the last checkpoint written (logged after its rename)
  run.agent = -1;
  EXPECT_NE(code, 0) << run.logs();
  EXPECT_LT(code, 128) << "killed by a signal (crash?)\n" << run.logs();
  const std::string failed_log = readFile(log);
  EXPECT_NE(failed_log.find(checkpoint_tmp.string()), std::string::npos) << "error does not name the file\n" << failed_log;
  std::filesystem::remove_all(checkpoint_tmp);
  std::filesystem::rename(log, temp.path / "agent_failed_save.log");

  // The last good checkpoint resumes, at its steps.
  run.startAgent(good_steps + 10, 10, true);
  EXPECT_EQ(waitExitCodeFor(run.agent, 50), 0) << run.logs();
  run.agent = -1;
  const std::vector<long> resumed = loggedNumbers(log, "resumed from .* at ([0-9]+) steps");
  ASSERT_EQ(resumed.size(), 1u) << run.logs();
  EXPECT_EQ(resumed[0], good_steps);
  EXPECT_GE(lastCheckpointSteps(log), good_steps + 10);
}

// An oracle evaluation (sim + agent) on its own URL; with `flood`, a thread publishes random
// junk bytes on every channel the two read (kFloodedChannels), `junk_per_s` messages per
// second on each. Returns the episodes.csv rows without their wall-time column; logs in `dir`.
const std::vector<std::string> kFloodedChannels = {"DEEPBIN_ACTION", "DEEPBIN_PILE_STATE", "DEEPBIN_STEP_RESULT"};

struct EvalResult {
  std::vector<std::string> rows;
  double wall_s = 0.0;
  long junk_sent = 0;
  int agent_code = -1, sim_code = -1;
};

EvalResult floodedEval(const std::filesystem::path& dir, int url_offset, double junk_per_s) {
  std::filesystem::create_directories(dir);
  const std::string url = isolatedUrl(url_offset);
  EvalResult result;
  const auto started = std::chrono::steady_clock::now();
  const pid_t sim = spawnLogged({kApps + "deepbin_sim", "--lcm-url", url, "--seed", "11", "--items", "4"},
                          (dir / "sim.log").string());
  std::atomic<bool> stop{false};
  std::atomic<long> sent{0};
  std::thread flood;
  if (junk_per_s > 0) {
    flood = std::thread([&] {
      lcm::LCM lcm(url);
      if (!lcm.good()) return;
      std::mt19937_64 rng(0x5eed);
      std::uniform_int_distribution<int> length(0, 400), byte(0, 255);
      const auto period = std::chrono::duration<double>(1.0 / junk_per_s);
      auto next = std::chrono::steady_clock::now();
      std::vector<std::uint8_t> junk;
      while (!stop) {
        for (const std::string& channel : kFloodedChannels) {
          junk.resize(static_cast<std::size_t>(length(rng)));
          for (auto& b : junk) b = static_cast<std::uint8_t>(byte(rng));
          lcm.publish(channel, junk.data(), static_cast<unsigned int>(junk.size()));
          ++sent;
        }
        next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
        std::this_thread::sleep_until(next);
        // (Behind schedule, e.g. on a loaded machine: catch up in a burst, but not for ever.)
        if (std::chrono::steady_clock::now() - next > std::chrono::seconds(2)) next = std::chrono::steady_clock::now();
      }
    });
  }
  const pid_t agent = spawnLogged({kApps + "deepbin_agent", "--lcm-url", url, "--policy", "highest", "--episodes", "20",
                             "--seed", "11", "--out", (dir / "out").string(), "--first-state-timeout-s", "50"},
                            (dir / "agent.log").string());
  result.agent_code = waitExitCodeFor(agent, 50);
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  ::kill(sim, SIGTERM);
  result.sim_code = waitExitCodeFor(sim, 20);
  stop = true;
  if (flood.joinable()) flood.join();
  result.junk_sent = sent;
  std::istringstream csv(readFile(dir / "out/episodes.csv"));
  for (std::string line; std::getline(csv, line);) result.rows.push_back(line.substr(0, line.rfind(',')));
  return result;
}

// A flood of junk on our channels (well over 10x the clean run's message rate) changes
// nothing: the same episodes as a clean run with the same seed; both processes count the
// junk they rejected.
TEST(FaultProcess, JunkFloodOnOurChannelsLeavesTheEpisodesUnchanged) {
  ASSERT_TRUE(appsBuilt()) << "build app_deepbin_sim, app_deepbin_agent first";
  TempDir temp;
  const EvalResult clean = floodedEval(temp.path / "clean", 3, 0.0);
  ASSERT_EQ(clean.agent_code, 0) << readFile(temp.path / "clean/agent.log");
  ASSERT_EQ(clean.rows.size(), 21u) << readFile(temp.path / "clean/agent.log");  // header + 20 episodes
  long clean_steps = 0;
  for (std::size_t i = 1; i < clean.rows.size(); ++i) clean_steps += std::stol(clean.rows[i].substr(clean.rows[i].find(',') + 1));
  // Normal traffic on the two channels: one state and one action per step.
  const double clean_rate_per_channel = clean_steps / clean.wall_s;
  const double junk_per_s = std::max(2000.0, 20.0 * clean_rate_per_channel);  // 2x headroom

  const EvalResult flooded = floodedEval(temp.path / "flooded", 4, junk_per_s);
  const std::string sim_log = readFile(temp.path / "flooded/sim.log");
  const std::string agent_log = readFile(temp.path / "flooded/agent.log");
  ASSERT_EQ(flooded.agent_code, 0) << agent_log;
  EXPECT_EQ(flooded.sim_code, 0) << sim_log;
  EXPECT_EQ(flooded.rows, clean.rows);
  // The junk really went out at well over 10x the normal rate on each channel during the run.
  const double channels = static_cast<double>(kFloodedChannels.size());
  EXPECT_GT(flooded.junk_sent / channels / flooded.wall_s, 10.0 * clean_rate_per_channel)
      << "junk rate too low to test anything";
  const std::vector<long> sim_rejected = loggedNumbers(temp.path / "flooded/sim.log", "([0-9]+) x malformed action rejected");
  ASSERT_EQ(sim_rejected.size(), 1u) << sim_log;
  EXPECT_GT(sim_rejected[0], 0);
  EXPECT_NE(agent_log.find("malformed pile state rejected"), std::string::npos) << agent_log;
  EXPECT_NE(agent_log.find("malformed step result rejected"), std::string::npos) << agent_log;
  const nlohmann::json summary = nlohmann::json::parse(readFile(temp.path / "flooded/out/summary.json"));
  EXPECT_GT(summary.value("malformed_messages", 0L), 0L) << summary.dump();
  EXPECT_EQ(nlohmann::json::parse(readFile(temp.path / "clean/out/summary.json")).value("malformed_messages", -1L), 0L);
  const std::vector<long> republished = loggedNumbers(temp.path / "flooded/sim.log", "([0-9]+) state re-publishes");
  std::printf("junk flood: %ld junk messages, %.1f/s per channel (clean %.1f steps/s); wall %.2f s (clean %.2f s); "
              "the simulator rejected %ld, re-published its state %ld times\n",
              flooded.junk_sent, flooded.junk_sent / channels / flooded.wall_s, clean_rate_per_channel, flooded.wall_s,
              clean.wall_s, sim_rejected[0], republished.empty() ? -1L : republished[0]);
}

// One oracle evaluation (sim + agent, 8 episodes) on its own URL, the simulator given `sim_extra`;
// returns the episodes.csv rows without their wall-time column (header first).
std::vector<std::string> oracleEvalRows(const std::filesystem::path& dir, int url_offset,
                                        const std::vector<std::string>& sim_extra) {
  std::filesystem::create_directories(dir);
  const std::string url = isolatedUrl(url_offset);
  std::vector<std::string> sim_argv = {kApps + "deepbin_sim", "--lcm-url", url, "--seed", "11", "--items", "4"};
  sim_argv.insert(sim_argv.end(), sim_extra.begin(), sim_extra.end());
  const pid_t sim = spawnLogged(sim_argv, (dir / "sim.log").string());
  const pid_t agent = spawnLogged({kApps + "deepbin_agent", "--lcm-url", url, "--policy", "highest", "--episodes", "8",
                                   "--seed", "11", "--out", (dir / "out").string(), "--first-state-timeout-s", "50"},
                                  (dir / "agent.log").string());
  const int agent_code = waitExitCodeFor(agent, 50);
  ::kill(sim, SIGTERM);
  const int sim_code = waitExitCodeFor(sim, 20);
  EXPECT_EQ(agent_code, 0) << readFile(dir / "agent.log");
  EXPECT_EQ(sim_code, 0) << readFile(dir / "sim.log");
  std::vector<std::string> rows;
  std::istringstream csv(readFile(dir / "out/episodes.csv"));
  for (std::string line; std::getline(csv, line);) rows.push_back(line.substr(0, line.rfind(',')));
  return rows;
}

// A physics explosion forced inside a process run (deepbin_sim --inject-explosion: every item
// thrown up far above the explosion speed, found by the simulator's own check) ends just that
// episode with physics_failure; the agent goes on to the next, the other episodes are those of
// a clean run, and the summary counts the failures.
TEST(FaultProcess, ForcedExplosionEndsOnlyThatEpisodeWithPhysicsFailure) {
  ASSERT_TRUE(appsBuilt()) << "build app_deepbin_sim, app_deepbin_agent first";
  TempDir temp;
  const std::vector<std::string> clean = oracleEvalRows(temp.path / "clean", 0, {});
  const std::vector<std::string> exploded =
      oracleEvalRows(temp.path / "exploded", 1, {"--inject-explosion", "2:1", "--inject-explosion", "5:0"});
  ASSERT_EQ(clean.size(), 9u) << readFile(temp.path / "clean/agent.log");
  ASSERT_EQ(exploded.size(), 9u) << readFile(temp.path / "exploded/agent.log");
  for (std::size_t row = 1; row < clean.size(); ++row) {
    const long episode = std::stol(exploded[row]);
    EXPECT_EQ(episode, static_cast<long>(row) - 1);
    const bool forced = episode == 2 || episode == 5;
    EXPECT_EQ(exploded[row].find(",physics_failure") != std::string::npos, forced) << exploded[row];
    if (!forced) {
      EXPECT_EQ(exploded[row], clean[row]) << "episode " << episode << " changed";
    }
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(temp.path / "exploded/out/summary.json"));
  EXPECT_EQ(summary["terminations"].value("physics_failure", 0), 2) << summary.dump();
  EXPECT_EQ(summary.value("episodes", 0), 8) << summary.dump();
  const std::string sim_log = readFile(temp.path / "exploded/sim.log");
  EXPECT_NE(sim_log.find("episode 2 step 1: physics exploded"), std::string::npos) << sim_log;
  EXPECT_EQ(nlohmann::json::parse(readFile(temp.path / "clean/out/summary.json"))["terminations"].value("physics_failure", 0), 0);
}

// The same in training: the exploded step's transition is not learned from (counted), the
// episode is recorded as physics_failure, training goes on and finishes, and its checkpoint
// resumes.
TEST(FaultProcess, ForcedExplosionInTrainingIsNotLearnedFromAndTrainingGoesOn) {
  ASSERT_TRUE(appsBuilt()) << "build app_deepbin_sim, app_deepbin_planner, app_deepbin_agent first";
  TempDir temp;
  TrainingRun run(temp.path, 2);
  run.startPlanner();
  // (A failed grasp simulates nothing: the explosion then happens at the next step that does.)
  run.startSim({"--inject-explosion", "2:0", "--inject-explosion", "4:1", "--inject-explosion", "6:0"});
  run.startAgent(100, 30, false);
  ASSERT_EQ(waitExitCodeFor(run.agent, 60), 0) << run.logs();
  run.agent = -1;
  const nlohmann::json summary = nlohmann::json::parse(readFile(run.out / "train_summary.json"));
  const int failures = summary["terminations"].value("physics_failure", 0);
  EXPECT_GE(failures, 1) << summary.dump() << run.logs();
  EXPECT_EQ(summary.value("physics_failure_transitions_dropped", -1), failures) << summary.dump();
  // Recorded as physics_failure, and episodes after the last forced one were played.
  const std::string episodes = readFile(run.out / "train_episodes.csv");
  EXPECT_NE(episodes.find(",physics_failure,"), std::string::npos) << episodes;
  const std::vector<std::string> rows = csvRows(run.out / "train_episodes.csv");
  ASSERT_FALSE(rows.empty());
  EXPECT_GT(std::stol(rows.back()), 6) << episodes;
  // The checkpoint is whole: a resume loads it and trains on.
  std::filesystem::rename(temp.path / "agent.log", temp.path / "agent_first.log");
  run.startAgent(110, 30, true);
  EXPECT_EQ(waitExitCodeFor(run.agent, 60), 0) << run.logs();
  run.agent = -1;
  EXPECT_EQ(loggedNumbers(temp.path / "agent.log", "resumed from .* at ([0-9]+) steps").size(), 1u) << run.logs();
}

/// A small tmpfs mounted at `dir` in this process's own mount namespace (so nothing outside
/// this test process sees it; its children do), unmounted again on destruction. Needs root;
/// `error` says why when it could not be made.
struct PrivateTmpfs {
  std::filesystem::path dir;
  bool mounted = false;
  std::string error;
  PrivateTmpfs(const std::filesystem::path& d, const std::string& size) : dir(d) {
    if (::geteuid() != 0) {
      error = "not root";
      return;
    }
    if (::unshare(CLONE_NEWNS) != 0) {
      error = std::string("unshare(CLONE_NEWNS): ") + std::strerror(errno);
      return;
    }
    // Our mounts must not propagate back to the host's namespace.
    if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
      error = std::string("making / private: ") + std::strerror(errno);
      return;
    }
    std::filesystem::create_directories(dir);
    const std::string options = "size=" + size;
    if (::mount("deepbin_fault_test", dir.c_str(), "tmpfs", 0, options.c_str()) != 0) {
      error = std::string("mount -t tmpfs: ") + std::strerror(errno);
      return;
    }
    mounted = true;
  }
  ~PrivateTmpfs() {
    if (mounted) ::umount2(dir.c_str(), MNT_DETACH);
  }
};

/// Writes zeros to `path` until the file system is full (ENOSPC); returns the bytes written.
std::size_t fillUp(const std::filesystem::path& path) {
  const std::vector<char> chunk(1 << 16, 0);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return 0;
  std::size_t total = 0;
  while (true) {
    const std::size_t n = std::fwrite(chunk.data(), 1, chunk.size(), f);
    total += n;
    if (n < chunk.size() || std::fflush(f) != 0) break;
  }
  std::fclose(f);
  return total;
}

// A full disk: the run folder on a tiny file system of its own, filled up after the first
// checkpoints. The next save fails with an error naming the file and the cause (ENOSPC) and
// the agent stops; the curve rows already on disk stay, and the last good checkpoint (with its
// replay) resumes once there is space again.
TEST(FaultProcess, FullDiskFailsTheSaveClearlyAndKeepsTheLastGoodCheckpoint) {
  ASSERT_TRUE(appsBuilt()) << "build app_deepbin_sim, app_deepbin_planner, app_deepbin_agent first";
  TempDir temp;
  PrivateTmpfs disk(temp.path / "disk", "64m");  // (destroyed before temp: unmounted first)
  if (!disk.mounted) GTEST_SKIP() << "no private tmpfs for the full-disk test (" << disk.error << ")";
  TrainingRun run(temp.path, 1);
  run.out = disk.dir / "train";
  run.startPlanner();
  run.startSim();
  run.startAgent(1000000, 10, false, {"--replay-capacity", "500"});  // (a replay file of a few MB)
  const std::filesystem::path log = temp.path / "agent.log";
  ASSERT_TRUE(waitFor(50, [&] { return lastCheckpointSteps(log) >= 20; })) << run.logs();
  const std::vector<std::string> curve_before = csvRows(run.out / "curve.csv");
  ASSERT_FALSE(curve_before.empty());
  const std::filesystem::path filler = disk.dir / "filler";
  EXPECT_GT(fillUp(filler), 0u);

  const int code = waitExitCodeFor(run.agent, 50);
  run.agent = -1;
  EXPECT_NE(code, 0) << run.logs();
  EXPECT_LT(code, 128) << "killed by a signal (crash?)\n" << run.logs();
  const std::string failed_log = readFile(log);
  EXPECT_NE(failed_log.find("No space left on device"), std::string::npos) << "error does not say why\n" << failed_log;
  EXPECT_NE(failed_log.find("'" + run.out.string() + "/"), std::string::npos) << "error does not name the file\n"
                                                                                << failed_log;
  const long good_steps = lastCheckpointSteps(log);
  ASSERT_GE(good_steps, 20);
  // Every curve row written before the disk filled is still there.
  const std::vector<std::string> curve_after = csvRows(run.out / "curve.csv");
  ASSERT_GE(curve_after.size(), curve_before.size());
  for (std::size_t i = 0; i < curve_before.size(); ++i) EXPECT_EQ(curve_after[i], curve_before[i]) << "row " << i;

  // Space again: the last good checkpoint and its replay resume.
  std::filesystem::remove(filler);
  std::filesystem::rename(log, temp.path / "agent_full_disk.log");
  run.startAgent(good_steps + 10, 10, true);
  EXPECT_EQ(waitExitCodeFor(run.agent, 50), 0) << run.logs();
  run.agent = -1;
  const std::vector<long> resumed = loggedNumbers(log, "resumed from .* at ([0-9]+) steps");
  const std::vector<long> resumed_replay = loggedNumbers(log, "updates, ([0-9]+) transitions in replay");
  ASSERT_EQ(resumed.size(), 1u) << run.logs();
  ASSERT_EQ(resumed_replay.size(), 1u) << run.logs();
  EXPECT_EQ(resumed[0], good_steps);
  EXPECT_GE(resumed_replay[0], good_steps);
  EXPECT_GE(lastCheckpointSteps(log), good_steps + 10);
}

}  // namespace
