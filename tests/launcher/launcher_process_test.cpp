// build/apps/deepbin run as a process: a run's LCM log holds every message of the run (the
// first sim_info_t, a state per step); a child dying at start or mid-run is reported at once
// with its log tail and the launcher exits non-zero; SIGTERM and SIGKILL of the launcher
// leave no process behind; two launchers side by side never share a bus; --set overrides reach
// every child and the run folder's config.toml.
#include "apps/process_harness.hpp"
#include "transport/messages.hpp"

#include "scratch_dir.hpp"

#include <deepbin/sim_info_t.hpp>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <sys/prctl.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
namespace th = deepbin::test_harness;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kLauncher = th::kApps + "deepbin";

fs::path scratch(const std::string& name) {
  const fs::path dir = deepbin::test::processScratchDir("deepbin_launcher_test") / name;
  fs::remove_all(dir);
  fs::create_directories(dir.parent_path());
  return dir;
}

/// Starts the launcher with `args`, its stdout and stderr into `log`; LCM_DEFAULT_URL unset.
pid_t startLauncher(const std::vector<std::string>& args, const fs::path& log) {
  ::unsetenv("LCM_DEFAULT_URL");
  std::vector<std::string> argv{kLauncher};
  argv.insert(argv.end(), args.begin(), args.end());
  return th::spawn(argv, log.string());
}

struct ProcInfo {
  pid_t pid;
  pid_t ppid;
  char state;
  std::string cmdline;
};

std::vector<ProcInfo> processes() {
  std::vector<ProcInfo> out;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat_in(entry.path() / "stat");
    std::string stat;
    std::getline(stat_in, stat);
    const std::size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream fields(stat.substr(close + 2));
    ProcInfo p{static_cast<pid_t>(std::stol(name)), 0, 0, ""};
    fields >> p.state >> p.ppid;
    std::ifstream cmd_in(entry.path() / "cmdline");
    std::getline(cmd_in, p.cmdline, '\0');
    out.push_back(p);
  }
  return out;
}

/// Every descendant of `root` (children, their children, ...), zombies left out.
std::vector<ProcInfo> descendants(pid_t root) {
  const std::vector<ProcInfo> all = processes();
  std::set<pid_t> family{root};
  std::vector<ProcInfo> found;
  for (bool grew = true; grew;) {
    grew = false;
    for (const ProcInfo& p : all) {
      if (p.state != 'Z' && family.count(p.ppid) && !family.count(p.pid)) {
        family.insert(p.pid);
        found.push_back(p);
        grew = true;
      }
    }
  }
  return found;
}

/// Waits until a descendant of `root` runs `program` (its argv[0] ends so); its pid or -1.
pid_t waitForDescendant(pid_t root, const std::string& program, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    for (const ProcInfo& p : descendants(root)) {
      if (p.cmdline.size() >= program.size() && p.cmdline.compare(p.cmdline.size() - program.size(), program.size(), program) == 0) {
        return p.pid;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return -1;
}

/// True when `pid` is gone (or a zombie, reaped here: this test is the subreaper of orphans).
bool gone(pid_t pid) {
  ::waitpid(pid, nullptr, WNOHANG);
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  if (!std::getline(in, stat)) return true;
  const std::size_t close = stat.rfind(')');
  return close != std::string::npos && stat.size() > close + 2 && stat[close + 2] == 'Z';
}

/// Pids of `pids` still alive after `timeout_s`.
std::vector<pid_t> survivors(const std::vector<ProcInfo>& pids, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  std::vector<pid_t> alive;
  do {
    alive.clear();
    for (const ProcInfo& p : pids) {
      if (!gone(p.pid)) alive.push_back(p.pid);
    }
    if (alive.empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  } while (Clock::now() < end);
  for (pid_t pid : alive) ::kill(pid, SIGKILL);  // (not to leave them to the next test)
  return alive;
}

nlohmann::json readJson(const fs::path& path) { return nlohmann::json::parse(std::ifstream(path)); }

/// The recorded episodes of an eval folder: steps per episode id (episodes.csv).
std::map<std::int64_t, int> stepsPerEpisode(const fs::path& dir) {
  std::ifstream in(dir / "episodes.csv");
  std::string line;
  std::getline(in, line);  // header: episode_id,steps,...
  std::map<std::int64_t, int> steps;
  while (std::getline(in, line)) {
    std::istringstream cells(line);
    std::string id, n;
    std::getline(cells, id, ',');
    std::getline(cells, n, ',');
    steps[std::stoll(id)] = std::stoi(n);
  }
  return steps;
}

class LauncherProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    // Orphans come to this process (not to init), so a survivor is seen and reaped here.
    ASSERT_EQ(::prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  }
};

}  // namespace

TEST_F(LauncherProcess, RunLogHoldsEveryMessageOfTheRun) {
  const fs::path out = scratch("complete");
  const pid_t launcher = startLauncher({"eval", "--policy", "highest", "--episodes", "3", "--seed", "5", "--workers", "1",
                                        "--lcm-url", th::isolatedUrl(1), "--out", out.string()},
                                       out.string() + ".log");
  ASSERT_EQ(th::waitExitCodeFor(launcher, 300), 0) << th::readFile(out.string() + ".log");
  // The agent's progress reached the launcher (a line at the end when stderr is no terminal).
  EXPECT_NE(th::readFile(out.string() + ".log").find("eval highest: 3/3 episodes (100%)"), std::string::npos)
      << th::readFile(out.string() + ".log");
  const std::map<std::int64_t, int> steps = stepsPerEpisode(out);
  ASSERT_EQ(steps.size(), 3u);
  int total_steps = 0;
  for (const auto& [episode, n] : steps) total_steps += n;
  EXPECT_EQ(readJson(out / "summary.json").at("steps").get<int>(), total_steps);

  lcm::LogFile log((out / "run.lcmlog").string(), "r");
  ASSERT_TRUE(log.good());
  std::set<std::int64_t> info_episodes;
  std::set<std::pair<std::int64_t, int>> states;
  int probes = 0;
  bool first_is_probe = false, first = true;
  while (const lcm::LogEvent* event = log.readNextEvent()) {
    if (first) first_is_probe = event->channel == "DEEPBIN_LOGGER_PROBE";
    first = false;
    if (event->channel == "DEEPBIN_LOGGER_PROBE") ++probes;
    if (event->channel == deepbin::transport::kSimInfoChannel) {
      deepbin::sim_info_t info;
      ASSERT_GT(info.decode(event->data, 0, event->datalen), 0);
      info_episodes.insert(info.episode_id);
    }
    if (event->channel == deepbin::transport::kPileStateChannel) {
      deepbin::pile_state_t state;
      ASSERT_GT(state.decode(event->data, 0, event->datalen), 0);
      if (steps.count(state.episode_id)) states.insert({state.episode_id, state.step_index});
    }
  }
  EXPECT_TRUE(first_is_probe) << "the logger recorded before anything else was published";
  EXPECT_GE(probes, 1);
  for (const auto& [episode, n] : steps) EXPECT_TRUE(info_episodes.count(episode)) << "sim_info_t of episode " << episode;
  EXPECT_TRUE(info_episodes.count(0)) << "episode 0's sim_info_t is missing: the logger started late";
  EXPECT_EQ(static_cast<int>(states.size()), total_steps) << "one pile state per step of the recorded episodes";
  EXPECT_TRUE(states.count({0, 0})) << "the very first state";
}

// --set reaches every child through the run folder's config.toml (the effective config, the
// --config of each child), and a bad override is refused before any child starts.
TEST_F(LauncherProcess, SetOverridesReachEveryChildThroughTheRunFoldersConfig) {
  const fs::path out = scratch("set");
  const pid_t launcher = startLauncher({"eval", "--policy", "highest", "--episodes", "2", "--seed", "5", "--workers", "1",
                                        "--lcm-url", th::isolatedUrl(6), "--out", out.string(), "--set",
                                        "sim.items_per_episode=3", "--set", "metrics.sense_plan_s=7.5"},
                                       out.string() + ".log");
  ASSERT_EQ(th::waitExitCodeFor(launcher, 300), 0) << th::readFile(out.string() + ".log");
  const std::string config = th::readFile((out / "config.toml").string());
  EXPECT_NE(config.find("items_per_episode = 3\n"), std::string::npos) << config;
  EXPECT_NE(config.find("sense_plan_s = 7.5\n"), std::string::npos) << config;
  const std::string sim_log = th::readFile((out / "sim.log").string());
  EXPECT_NE(sim_log.find(", 3 per episode,"), std::string::npos) << "the simulator ran the override: " << sim_log;
  // The agent's robot time model (summary.json) is the override's.
  const nlohmann::json summary = readJson(out / "summary.json");
  EXPECT_EQ(summary.at("robot_time_model").at("sense_plan_s").get<double>(), 7.5) << summary.dump();

  const fs::path bad = scratch("set_bad");
  const pid_t refused = startLauncher({"eval", "--policy", "highest", "--episodes", "2", "--seed", "5", "--workers", "1",
                                       "--lcm-url", th::isolatedUrl(6), "--out", bad.string(), "--set", "sim.crate.inner=0.2"},
                                      bad.string() + ".log");
  EXPECT_EQ(th::waitExitCodeFor(refused, 60), 1);
  const std::string error = th::readFile(bad.string() + ".log");
  EXPECT_NE(error.find("unknown key (known keys: inner_size_m, wall_m)"), std::string::npos) << error;
  EXPECT_FALSE(fs::exists(bad / "sim.log")) << "no child started";
}

TEST_F(LauncherProcess, ChildDyingAtStartIsReported) {
  const fs::path out = scratch("dies_at_start");
  const fs::path empty_catalog = scratch("empty_catalog");
  fs::create_directories(empty_catalog);
  const auto started = Clock::now();
  const pid_t launcher = startLauncher({"eval", "--policy", "highest", "--episodes", "3", "--seed", "1", "--workers", "1",
                                        "--catalog", empty_catalog.string(), "--lcm-url", th::isolatedUrl(2),
                                        "--out", out.string()},
                                       out.string() + ".log");
  const int code = th::waitExitCodeFor(launcher, 120);
  const std::string text = th::readFile(out.string() + ".log");
  EXPECT_NE(code, 0) << text;
  EXPECT_NE(code, -1) << "the launcher hung: " << text;
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - started).count(), 60.0);
  EXPECT_NE(text.find("deepbin_sim (worker 0)"), std::string::npos) << text;
  EXPECT_NE(text.find("before it was ready"), std::string::npos) << text;
  EXPECT_NE(text.find("  | "), std::string::npos) << "the tail of the sim's log: " << text;
  EXPECT_FALSE(fs::exists(out / "summary.json"));
}

TEST_F(LauncherProcess, ChildDyingMidRunIsReportedAtOnce) {
  const fs::path out = scratch("dies_mid_run");
  const pid_t launcher = startLauncher({"eval", "--policy", "highest", "--episodes", "100000", "--seed", "1", "--workers",
                                        "1", "--lcm-url", th::isolatedUrl(3), "--out", out.string()},
                                       out.string() + ".log");
  ASSERT_GT(waitForDescendant(launcher, "deepbin_agent", 120), 0) << th::readFile(out.string() + ".log");
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const pid_t sim = waitForDescendant(launcher, "deepbin_sim", 1);
  ASSERT_GT(sim, 0);
  const std::vector<ProcInfo> family = descendants(launcher);
  const auto killed_at = Clock::now();
  ::kill(sim, SIGKILL);
  const int code = th::waitExitCodeFor(launcher, 30);
  const double took_s = std::chrono::duration<double>(Clock::now() - killed_at).count();
  const std::string text = th::readFile(out.string() + ".log");
  EXPECT_NE(code, 0) << text;
  EXPECT_NE(code, -1) << "the launcher did not end: " << text;
  EXPECT_LT(took_s, 10.0) << "reported at once, not after the agent's stall timeout";
  EXPECT_NE(text.find("deepbin_sim (worker 0)"), std::string::npos) << text;
  EXPECT_NE(text.find("killed by signal 9"), std::string::npos) << text;
  EXPECT_NE(text.find("  | "), std::string::npos) << "the tail of the sim's log: " << text;
  EXPECT_TRUE(survivors(family, 10).empty()) << text;
}

/// Starts a long eval, waits until every child runs, sends `signal` to the launcher; checks
/// the launcher ends and no process it started survives.
void stopLauncherWith(int signal, const std::string& name, int url_offset) {
  const fs::path out = scratch(name);
  const pid_t launcher = startLauncher({"eval", "--policy", "greedy", "--episodes", "100000", "--seed", "1", "--workers",
                                        "2", "--lcm-url", th::isolatedUrl(url_offset), "--out", out.string()},
                                       out.string() + ".log");
  ASSERT_GT(waitForDescendant(launcher, "deepbin_agent", 600), 0) << th::readFile(out.string() + ".log");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::vector<ProcInfo> family = descendants(launcher);
  // lcm-logger, 2 planners, 2 sims, the agent
  ASSERT_GE(family.size(), 6u) << th::readFile(out.string() + ".log");
  ::kill(launcher, signal);
  const int code = th::waitExitCodeFor(launcher, 30);
  EXPECT_EQ(code, 128 + signal) << th::readFile(out.string() + ".log");
  const std::vector<pid_t> alive = survivors(family, 10);
  std::string names;
  for (pid_t pid : alive) {
    for (const ProcInfo& p : family) {
      if (p.pid == pid) names += " " + p.cmdline;
    }
  }
  EXPECT_TRUE(alive.empty()) << alive.size() << " processes survived the launcher:" << names;
}

TEST_F(LauncherProcess, SigtermLeavesNoProcessBehind) { stopLauncherWith(SIGTERM, "sigterm", 4); }

TEST_F(LauncherProcess, SigkillLeavesNoProcessBehind) { stopLauncherWith(SIGKILL, "sigkill", 5); }

TEST_F(LauncherProcess, TwoLaunchersSideBySideNeverShareABus) {
  const fs::path a = scratch("side_a"), b = scratch("side_b");
  // No --lcm-url and no LCM_DEFAULT_URL: each launcher picks its own private URL.
  const pid_t first = startLauncher({"eval", "--policy", "highest", "--episodes", "4", "--seed", "11", "--workers", "1",
                                     "--out", a.string()}, a.string() + ".log");
  const pid_t second = startLauncher({"eval", "--policy", "lowest", "--episodes", "4", "--seed", "12", "--workers", "1",
                                      "--out", b.string()}, b.string() + ".log");
  ASSERT_EQ(th::waitExitCodeFor(first, 300), 0) << th::readFile(a.string() + ".log");
  ASSERT_EQ(th::waitExitCodeFor(second, 300), 0) << th::readFile(b.string() + ".log");
  const nlohmann::json sa = readJson(a / "summary.json"), sb = readJson(b / "summary.json");
  EXPECT_NE(sa.at("lcm_url"), sb.at("lcm_url"));
  EXPECT_EQ(sa.at("episodes"), 4);
  EXPECT_EQ(sb.at("episodes"), 4);
  // Each log holds its own simulator only: sim_info_t with its own seed, never the other's.
  for (const auto& [dir, seed] : {std::pair{a, 11}, std::pair{b, 12}}) {
    lcm::LogFile log((dir / "run.lcmlog").string(), "r");
    ASSERT_TRUE(log.good());
    int infos = 0;
    while (const lcm::LogEvent* event = log.readNextEvent()) {
      if (event->channel != deepbin::transport::kSimInfoChannel) continue;
      deepbin::sim_info_t info;
      ASSERT_GT(info.decode(event->data, 0, event->datalen), 0);
      EXPECT_EQ(info.base_seed, seed) << dir << ": a message of the other launcher's bus";
      ++infos;
    }
    EXPECT_GE(infos, 4) << dir;
  }
}

TEST_F(LauncherProcess, RunGivesTrainingAndEachEvaluationItsOwnBus) {
  // The main job, small, with two trainings and LCM_DEFAULT_URL set: its background trainings
  // and its evaluations must still each get a private URL (not one bus, all as worker 0), and
  // the report judges each trained network against the rules.
  const fs::path root = scratch("run_root");
  fs::create_directories(root);
  ::setenv("DEEPBIN_ROOT", root.c_str(), 1);
  ::setenv("LCM_DEFAULT_URL", th::isolatedUrl(6).c_str(), 1);
  const pid_t launcher = th::spawn({kLauncher, "run", "--quick", "--episodes", "2", "--train-steps", "520", "--trainings", "2"},
                                   root.string() + "/run.log");
  ::unsetenv("DEEPBIN_ROOT");
  ::unsetenv("LCM_DEFAULT_URL");
  ASSERT_EQ(th::waitExitCodeFor(launcher, 900), 0) << th::readFile(root.string() + "/run.log");
  std::vector<fs::path> runs;
  for (const auto& entry : fs::directory_iterator(root / "runs")) runs.push_back(entry.path());
  ASSERT_EQ(runs.size(), 1u);
  const fs::path dir = runs.front();
  std::set<std::string> urls;
  const std::vector<std::string> evaluations{"lowest", "random", "greedy", "greedy_highest", "highest", "dqn_s2", "dqn_s3"};
  for (const std::string& name : evaluations) {
    const nlohmann::json summary = readJson(dir / name / "summary.json");
    EXPECT_EQ(summary.at("episodes"), 2) << name;
    urls.insert(summary.at("lcm_url").get<std::string>());
  }
  for (const char* training : {"dqn_s2_train", "dqn_s3_train"}) {
    const nlohmann::json summary = readJson(dir / training / "train_summary.json");
    EXPECT_EQ(summary.at("seed"), training == std::string("dqn_s2_train") ? 2 : 3) << training;
    urls.insert(summary.at("lcm_url").get<std::string>());
  }
  EXPECT_EQ(urls.size(), evaluations.size() + 2) << "the trainings and the evaluations shared a bus";
  for (const std::string& url : urls) EXPECT_EQ(url.find(th::isolatedUrl(6)), std::string::npos) << url;
  const std::string report = th::readFile(dir / "report.md");
  EXPECT_NE(report.find("2 episodes per policy, evaluation seed 1"), std::string::npos) << report;
  EXPECT_NE(report.find("| dqn (dqn_s2) |"), std::string::npos) << report;
  EXPECT_NE(report.find("| dqn (dqn_s3) | 3 |"), std::string::npos) << "the criterion's row of the seed-3 network: " << report;
  EXPECT_NE(report.find(" of 2 trainings meet it"), std::string::npos) << report;
  EXPECT_NE(report.find("520 environment steps"), std::string::npos) << report;
  EXPECT_NE(report.find("successful grasp 8 s"), std::string::npos) << "the time model from summary.json: " << report;
  EXPECT_NE(report.find("grasps on 96 items"), std::string::npos) << report;
  EXPECT_TRUE(fs::exists(dir / "greedy_highest" / "replay_snapshots" / "index.md"));
  EXPECT_TRUE(fs::exists(dir / "compare.json"));
  // Each training's progress, passed on by its launcher, shown while the run waits for it.
  const std::string log = th::readFile(root.string() + "/run.log");
  EXPECT_NE(log.find("run: training dqn_s2 (1/2)"), std::string::npos) << log;
  EXPECT_NE(log.find("run: training dqn_s3 (2/2)"), std::string::npos) << log;
}

TEST_F(LauncherProcess, LcmToolsAreDebiansNotTheFirstOnPath) {
  // A wrapper named lcm-logger first on PATH (as the PyPI lcm package installs one) must not
  // be what the launcher starts.
  const fs::path out = scratch("tools"), fake_bin = scratch("fake_bin");
  fs::create_directories(fake_bin);
  const fs::path marker = fake_bin / "wrapper_ran";
  th::writeFile(fake_bin / "lcm-logger", "#!/bin/sh\ntouch '" + marker.string() + "'\nexec /usr/bin/lcm-logger \"$@\"\n");
  fs::permissions(fake_bin / "lcm-logger", fs::perms::owner_all);
  const std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  ::setenv("PATH", (fake_bin.string() + ":" + path).c_str(), 1);
  const pid_t launcher = startLauncher({"eval", "--policy", "lowest", "--episodes", "1", "--seed", "2", "--workers", "1",
                                        "--lcm-url", th::isolatedUrl(7), "--out", out.string()},
                                       out.string() + ".log");
  ::setenv("PATH", path.c_str(), 1);
  ASSERT_EQ(th::waitExitCodeFor(launcher, 300), 0) << th::readFile(out.string() + ".log");
  EXPECT_FALSE(fs::exists(marker)) << "the lcm-logger first on PATH was started";
  EXPECT_TRUE(fs::exists(out / "run.lcmlog"));
}

// eval --snapshots renders every removal live beside the simulator; the images are byte for
// byte those of a replay of the run's log, and the renderer dropped nothing.
TEST_F(LauncherProcess, LiveSnapshotsEqualTheReplayedOnes) {
  const fs::path out = scratch("live");
  const pid_t launcher = startLauncher({"eval", "--policy", "highest", "--episodes", "2", "--seed", "3", "--workers", "1",
                                        "--lcm-url", th::isolatedUrl(0), "--snapshots", "--out", out.string()},
                                       out.string() + ".log");
  ASSERT_EQ(th::waitExitCodeFor(launcher, 300), 0) << th::readFile(out.string() + ".log");
  const nlohmann::json live = readJson(out / "snapshots" / "render_summary.json");
  EXPECT_EQ(live.at("removals_dropped").get<int>(), 0);
  const nlohmann::json summary = readJson(out / "summary.json");
  const int removed =
      static_cast<int>(std::lround(summary.at("removed_per_episode").get<double>() * summary.at("episodes").get<int>()));
  ASSERT_GT(removed, 0);
  EXPECT_EQ(live.at("removals_rendered").get<int>(), removed);
  const pid_t replay = startLauncher({"replay", out.string()}, out.string() + "_replay.log");
  ASSERT_EQ(th::waitExitCodeFor(replay, 300), 0) << th::readFile(out.string() + "_replay.log");
  int compared = 0;
  for (const auto& entry : fs::directory_iterator(out / "snapshots")) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".png" || name.find("_step") == std::string::npos) continue;
    const fs::path replayed = out / "replay_snapshots" / name;
    ASSERT_TRUE(fs::exists(replayed)) << name;
    EXPECT_EQ(th::readFile(entry.path().string()), th::readFile(replayed.string())) << name;
    ++compared;
  }
  EXPECT_EQ(compared, 2 * removed);  // before and after of every removal
}
