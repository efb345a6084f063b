// Process-level tests of the candidate policies and the comparison: deepbin_sim +
// deepbin_planner + deepbin_agent (greedy) for 2 episodes on an isolated LCM port, and
// deepbin_compare's statistics on evaluation folders with known values.
#include "apps/process_harness.hpp"
#include "transport/lcm_url.hpp"
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

namespace {

using namespace deepbin::test_harness;

namespace fs = std::filesystem;

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("deepbin_policy_test_" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

TEST(PolicyProcess, GreedyWithPlannerRunsTwoEpisodes) {
  for (const char* app : {"deepbin_sim", "deepbin_planner", "deepbin_agent"}) {
    ASSERT_TRUE(fs::exists(kApps + app)) << "build app_" << app << " first";
  }
  TempDir dir;
  const std::string url = isolatedUrl(5);
  const std::string out = (dir.path / "out").string();
  const pid_t planner = spawn({kApps + "deepbin_planner", "--lcm-url", url, "--threads", "1"},
                              (dir.path / "planner.log").string());
  const pid_t sim = spawn({kApps + "deepbin_sim", "--lcm-url", url, "--seed", "3", "--items", "6"},
                          (dir.path / "sim.log").string());
  const pid_t agent = spawn({kApps + "deepbin_agent", "--lcm-url", url, "--policy", "greedy", "--episodes", "2",
                             "--seed", "3", "--out", out, "--first-candidates-timeout-s", "120"},
                            (dir.path / "agent.log").string());
  const int agent_code = waitExitCode(agent);
  ::kill(sim, SIGTERM);
  ::kill(planner, SIGTERM);
  EXPECT_EQ(waitExitCode(sim), 0) << readFile(dir.path / "sim.log");
  EXPECT_EQ(waitExitCode(planner), 0) << readFile(dir.path / "planner.log");
  ASSERT_EQ(agent_code, 0) << readFile(dir.path / "agent.log") << readFile(dir.path / "planner.log");

  const nlohmann::json s = nlohmann::json::parse(readFile(out + "/summary.json"));
  EXPECT_EQ(s["policy"], "greedy");
  EXPECT_EQ(s["episodes"], 2);
  EXPECT_EQ(s["seed"], 3);
  EXPECT_EQ(s["lcm_url"], deepbin::transport::withDefaultReceiveBuffer(url));  // the URL opened
  EXPECT_EQ(s["catalog_hash"].get<std::string>().size(), 16u);
  const double removed = s["removed_per_episode"], extraneous = s["extraneous_per_episode"];
  EXPECT_LE(removed + extraneous, 6.0 + 1e-12);  // 6 items per pile at most
  EXPECT_NEAR(s["mean_undiscounted"].get<double>(), removed - 10.0 * extraneous, 1e-9);
  // Every step is a grasp attempt or a push except the final NO_CANDIDATE of an episode, if any.
  const int steps = s["steps"], attempts = s["grasp_attempts"], pushes = s["pushes"];
  EXPECT_LE(attempts + pushes, steps);
  EXPECT_GE(attempts + pushes, steps - 2);
  // A greedy grasp never exceeds p = 0.9, so removals <= attempts.
  EXPECT_LE(removed * 2, attempts + 1e-9);
  EXPECT_LE(s["mean_return"].get<double>(), (1 - std::pow(0.9, 6)) / 0.1 + 1e-9);
  // Clearing the bin: at most 6 items at reset, so clearance >= removed / 6; the grasps are the
  // actions with the pushes; picks per hour from the default time model.
  EXPECT_GE(s["mean_clearance"].get<double>(), removed / 6.0 - 1e-12);
  EXPECT_LE(s["mean_clearance"].get<double>(), 1.0);
  EXPECT_EQ(s["actions"].get<int>(), attempts + s["pushes"].get<int>());
  EXPECT_NEAR(s["fell_out_per_episode"].get<double>(), extraneous, 1e-12);
  const double robot_time_s = s["robot_time_s"];
  EXPECT_GT(robot_time_s, 0.0);
  if (removed > 0) {
    EXPECT_NEAR(s["picks_per_hour"].get<double>(), 3600.0 * removed * 2 / robot_time_s, 1e-6);
  }
}

// Two folders whose returns give Welch's test with 2 degrees of freedom, where Student's t
// has the closed form F(t) = 1/2 + t / (2 sqrt(2 + t^2)).
TEST(CompareProcess, WelchStatisticsOnKnownInputs) {
  ASSERT_TRUE(fs::exists(kApps + "deepbin_compare")) << "build app_deepbin_compare first";
  TempDir dir;
  const std::string header =
      "episode_id,steps,discounted_return,undiscounted_return,removed,fell_out,grasp_attempts,termination,wall_s\n";
  const auto evaluation = [&](const std::string& name, const std::string& policy, double r0, double r1) {
    writeFile(dir.path / name / "episodes.csv",
              header + "0,1," + std::to_string(r0) + ",0,0,0,1,crate_empty,0.1\n1,1," + std::to_string(r1) +
                  ",0,0,0,1,crate_empty,0.1\n");
    writeFile(dir.path / name / "summary.json",
              "{\"policy\": \"" + policy + "\", \"mean_return\": " + std::to_string((r0 + r1) / 2) + ", \"wall_s\": 2.0}\n");
  };
  evaluation("b", "random", -2.0, 0.0);  // mean -1, variance 2
  evaluation("a", "greedy", 0.0, 2.0);   // mean  1, variance 2
  const fs::path out = dir.path / "cmp";
  const pid_t p = spawn({kApps + "deepbin_compare", (dir.path / "b").string(), (dir.path / "a").string(), "--out",
                         out.string()},
                        (dir.path / "compare.log").string());
  ASSERT_EQ(waitExitCode(p), 0) << readFile(dir.path / "compare.log");
  const nlohmann::json j = nlohmann::json::parse(readFile(out / "compare.json"));
  ASSERT_EQ(j["evaluations"].size(), 2u);
  EXPECT_EQ(j["evaluations"][0]["policy"], "greedy");  // sorted by mean, highest first
  EXPECT_NEAR(j["evaluations"][0]["mean_return"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(j["evaluations"][0]["ci95"].get<double>(), 12.706204736174707, 1e-6);  // t_{0.975,1} * sqrt(2)/sqrt(2)
  EXPECT_NEAR(j["evaluations"][0]["episodes_per_s"].get<double>(), 1.0, 1e-12);
  ASSERT_EQ(j["pairs"].size(), 1u);
  const nlohmann::json& pair = j["pairs"][0];
  const double t = std::sqrt(2.0);
  EXPECT_NEAR(pair["t"].get<double>(), t, 1e-12);
  EXPECT_NEAR(pair["dof"].get<double>(), 2.0, 1e-12);
  const double p_one = 0.5 - t / (2.0 * std::sqrt(2.0 + t * t));
  EXPECT_NEAR(pair["p_one_tailed"].get<double>(), p_one, 1e-9);
  EXPECT_NEAR(pair["p_two_tailed"].get<double>(), 2.0 * p_one, 1e-9);
  // random <= greedy holds (the reverse is not significant).
  ASSERT_EQ(j["paper_ordering"].size(), 1u);
  EXPECT_TRUE(j["paper_ordering"][0]["holds"].get<bool>());
  EXPECT_TRUE(fs::exists(out / "compare.md"));
  EXPECT_TRUE(fs::exists(out / "compare.gp"));
}

/// Runs deepbin_compare on the evaluations a, b and c of `dir` (into dir/cmp) and reads its
/// compare.json into `j`; fails when compare does.
void compareThree(const fs::path& dir, nlohmann::json& j) {
  const fs::path out = dir / "cmp";
  const pid_t p = spawn({kApps + "deepbin_compare", (dir / "a").string(), (dir / "b").string(), (dir / "c").string(),
                         "--out", out.string()},
                        (dir / "compare.log").string());
  ASSERT_EQ(waitExitCode(p), 0) << readFile(dir / "compare.log");
  j = nlohmann::json::parse(readFile(out / "compare.json"));
}

// Evaluations of the same piles (same seed, catalog and config apart from [learner]) are
// also compared pair by pair over their shared (worker, episode) keys; another seed is not.
// Differences 1, 2, 3: t = 2 / (1 / sqrt 3) with 2 dof, F(t) = 1/2 + t / (2 sqrt(2 + t^2)).
TEST(CompareProcess, PairedTestOverTheSamePilesOnly) {
  ASSERT_TRUE(fs::exists(kApps + "deepbin_compare"));
  TempDir dir;
  const std::string header =
      "episode_id,steps,discounted_return,undiscounted_return,removed,fell_out,grasp_attempts,termination,wall_s\n";
  const auto evaluation = [&](const std::string& name, const std::string& policy, int seed, const std::string& learner,
                              const std::vector<std::tuple<int, int, double>>& episodes) {
    std::string csv = header, workers = "row,worker_id,episode_id,steps,return\n";
    double sum = 0.0;
    for (std::size_t i = 0; i < episodes.size(); ++i) {
      const auto [worker, episode, r] = episodes[i];
      csv += std::to_string(episode) + ",1," + std::to_string(r) + ",0,0,0,1,crate_empty,0.1\n";
      workers += std::to_string(i) + "," + std::to_string(worker) + "," + std::to_string(episode) + ",1," +
                 std::to_string(r) + "\n";
      sum += r;
    }
    writeFile(dir.path / name / "episodes.csv", csv);
    writeFile(dir.path / name / "episode_workers.csv", workers);
    writeFile(dir.path / name / "config.toml", "[sim]\nitems_per_episode = 10\n\n[learner]\n" + learner + "\n");
    writeFile(dir.path / name / "summary.json",
              "{\"policy\": \"" + policy + "\", \"mean_return\": " + std::to_string(sum / episodes.size()) +
                  ", \"seed\": " + std::to_string(seed) + ", \"catalog_hash\": \"00000000000000aa\"}\n");
  };
  evaluation("a", "dqn", 1, "batch_size = 50", {{0, 0, 1.0}, {0, 1, 5.0}, {1, 0, 10.0}});
  evaluation("b", "greedy", 1, "batch_size = 10", {{0, 0, 0.0}, {0, 1, 3.0}, {1, 0, 7.0}, {1, 1, 100.0}});
  evaluation("c", "random", 2, "batch_size = 50", {{0, 0, 0.0}, {0, 1, 3.0}, {1, 0, 7.0}});
  nlohmann::json j;
  ASSERT_NO_FATAL_FAILURE(compareThree(dir.path, j));
  const fs::path out = dir.path / "cmp";
  int checked = 0;
  for (const nlohmann::json& pair : j["pairs"]) {
    const std::string a = pair["a"], b = pair["b"];
    if ((a == "greedy" && b == "dqn") || (a == "dqn" && b == "greedy")) {
      ASSERT_FALSE(pair["paired"].is_null()) << pair.dump();
      EXPECT_EQ(pair["paired"]["n"], 3);
      const double sign = a == "dqn" ? 1.0 : -1.0;
      EXPECT_NEAR(pair["paired"]["mean_difference"].get<double>(), sign * 2.0, 1e-9);
      const double t = 2.0 * std::sqrt(3.0);
      EXPECT_NEAR(pair["paired"]["t"].get<double>(), sign * t, 1e-9);
      const double p_one = 0.5 - t / (2.0 * std::sqrt(2.0 + t * t));
      EXPECT_NEAR(pair["paired"]["p_two_tailed"].get<double>(), 2.0 * p_one, 1e-9);
      ++checked;
    } else {
      EXPECT_TRUE(pair["paired"].is_null()) << "seed 2 ran other piles: " << pair.dump();
    }
  }
  EXPECT_EQ(checked, 1);
  EXPECT_NE(readFile(out / "compare.md").find("paired p one-tailed"), std::string::npos);
  // A worker file that does not hold episodes.csv's returns is refused, naming it.
  writeFile(dir.path / "b" / "episode_workers.csv",
            "row,worker_id,episode_id,steps,return\n0,0,0,1,0.5\n1,0,1,1,3\n2,1,0,1,7\n3,1,1,1,100\n");
  const pid_t q = spawn({kApps + "deepbin_compare", (dir.path / "a").string(), (dir.path / "b").string(), "--out",
                         out.string()},
                        (dir.path / "compare2.log").string());
  EXPECT_NE(waitExitCode(q), 0);
  const std::string log = readFile(dir.path / "compare2.log");
  EXPECT_NE(log.find("episode_workers.csv' line 2: return 0.5 differs from episodes.csv"), std::string::npos) << log;
}

// episodes.csv's own seed and worker_id columns pair two evaluations without episode_workers.csv;
// the rows are matched by (worker, episode), not by their order; the file's seed must be the
// summary's, and an evaluation whose rows leave the keys empty falls back to the worker file.
TEST(CompareProcess, PairsByTheWorkerColumnOfEpisodesCsv) {
  ASSERT_TRUE(fs::exists(kApps + "deepbin_compare"));
  TempDir dir;
  const std::string header =
      "episode_id,steps,discounted_return,undiscounted_return,removed,fell_out,grasp_attempts,termination,"
      "items_at_start,grasp_successes,pushes,actions,clearance,robot_time_s,picks_per_hour,seed,worker_id,wall_s\n";
  // episodes: (worker, episode, return); seed_cell "" leaves the keys empty.
  const auto evaluation = [&](const std::string& name, const std::string& policy, int summary_seed,
                              const std::string& seed_cell, const std::vector<std::tuple<int, int, double>>& episodes) {
    std::string csv = header, workers = "row,worker_id,episode_id,steps,return\n";
    double sum = 0.0;
    for (std::size_t i = 0; i < episodes.size(); ++i) {
      const auto [worker, episode, r] = episodes[i];
      csv += std::to_string(episode) + ",1," + std::to_string(r) + ",0,1,0,1,crate_empty,1,1,0,1,1,8,450," +
             seed_cell + "," + (seed_cell.empty() ? "" : std::to_string(worker)) + ",0.1\n";
      workers += std::to_string(i) + "," + std::to_string(worker) + "," + std::to_string(episode) + ",1," +
                 std::to_string(r) + "\n";
      sum += r;
    }
    writeFile(dir.path / name / "episodes.csv", csv);
    if (seed_cell.empty()) writeFile(dir.path / name / "episode_workers.csv", workers);
    writeFile(dir.path / name / "config.toml", "[sim]\nitems_per_episode = 10\n");
    writeFile(dir.path / name / "summary.json",
              "{\"policy\": \"" + policy + "\", \"mean_return\": " + std::to_string(sum / episodes.size()) +
                  ", \"seed\": " + std::to_string(summary_seed) + ", \"catalog_hash\": \"00000000000000aa\"}\n");
  };
  // Worker 1's episode 0 and worker 0's episode 1 swap places between a and b: pairing by row
  // order would give differences 1, 5, 3 (mean 3), by key 1, 2, 3 (mean 2).
  evaluation("a", "dqn", 9, "9", {{0, 0, 1.0}, {0, 1, 5.0}, {1, 0, 10.0}});
  evaluation("b", "greedy", 9, "9", {{0, 0, 0.0}, {1, 0, 7.0}, {0, 1, 3.0}, {1, 1, 100.0}});
  evaluation("c", "random", 9, "", {{0, 0, 0.0}, {0, 1, 4.0}, {1, 0, 8.0}});  // keys from episode_workers.csv
  nlohmann::json j;
  ASSERT_NO_FATAL_FAILURE(compareThree(dir.path, j));
  const fs::path out = dir.path / "cmp";
  int checked = 0;
  for (const nlohmann::json& pair : j["pairs"]) {
    const std::string a = pair["a"], b = pair["b"];
    ASSERT_FALSE(pair["paired"].is_null()) << "all three ran the piles of seed 9: " << pair.dump();
    if ((a == "greedy" && b == "dqn") || (a == "dqn" && b == "greedy")) {
      EXPECT_EQ(pair["paired"]["n"], 3);
      EXPECT_NEAR(pair["paired"]["mean_difference"].get<double>(), (a == "dqn" ? 1.0 : -1.0) * 2.0, 1e-9);
      ++checked;
    }
    if ((a == "random" && b == "dqn") || (a == "dqn" && b == "random")) {
      EXPECT_NEAR(pair["paired"]["mean_difference"].get<double>(), (a == "dqn" ? 1.0 : -1.0) * 4.0 / 3.0, 1e-9);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2);
  // A file whose seed column is not its summary's seed is refused, naming both.
  evaluation("d", "lowest", 8, "9", {{0, 0, 1.0}, {0, 1, 2.0}});
  const pid_t q = spawn({kApps + "deepbin_compare", (dir.path / "a").string(), (dir.path / "d").string(), "--out",
                         out.string()},
                        (dir.path / "compare2.log").string());
  EXPECT_NE(waitExitCode(q), 0);
  const std::string log = readFile(dir.path / "compare2.log");
  EXPECT_NE(log.find("seed 8 differs from the seed 9 of episodes.csv"), std::string::npos) << log;
}

// The bin-clearing columns of episodes.csv: clearance mean with its Student-t interval, ratios of
// sums for grasp success, action efficiency and picks per hour; a folder with the old columns
// only is still compared (its cells "–"), and a summary that disagrees with its rows is refused.
TEST(CompareProcess, ClearingMetricsFromTheEpisodeColumns) {
  ASSERT_TRUE(fs::exists(kApps + "deepbin_compare"));
  TempDir dir;
  const std::string header =
      "episode_id,steps,discounted_return,undiscounted_return,removed,fell_out,grasp_attempts,termination,"
      "items_at_start,grasp_successes,pushes,actions,clearance,robot_time_s,picks_per_hour,wall_s\n";
  // Episode 0: 10 items, 2 removed by 3 grasps, 1 push, 1 fell out, 18.75 s; episode 1: 5 items,
  // all removed by 6 grasps, 36 s. Clearance 0.2 and 1: mean 0.6, ci95 = t_{.975,1} * 0.5657 / sqrt 2.
  writeFile(dir.path / "new" / "episodes.csv",
            header + "0,5,1.5,-8,2,1,3,no_candidate,10,2,1,4,0.2,18.75,384,0.1\n"
                     "1,6,3.5,5,5,0,6,crate_empty,5,5,0,6,1,36,500,0.1\n");
  const std::string summary_keys = ", \"mean_clearance\": 0.6, \"picks_per_hour\": " + std::to_string(3600.0 * 7 / 54.75);
  writeFile(dir.path / "new" / "summary.json", "{\"policy\": \"greedy\", \"mean_return\": 2.5" + summary_keys + "}\n");
  writeFile(dir.path / "old" / "episodes.csv",
            "episode_id,steps,discounted_return,undiscounted_return,removed,fell_out,grasp_attempts,termination,wall_s\n"
            "0,1,0.5,0,0,0,1,crate_empty,0.1\n1,1,1.5,0,0,0,1,crate_empty,0.1\n");
  writeFile(dir.path / "old" / "summary.json", "{\"policy\": \"random\", \"mean_return\": 1.0}\n");
  const fs::path out = dir.path / "cmp";
  const pid_t p = spawn({kApps + "deepbin_compare", (dir.path / "new").string(), (dir.path / "old").string(), "--out",
                         out.string()},
                        (dir.path / "compare.log").string());
  ASSERT_EQ(waitExitCode(p), 0) << readFile(dir.path / "compare.log");
  const nlohmann::json j = nlohmann::json::parse(readFile(out / "compare.json"));
  ASSERT_EQ(j["evaluations"].size(), 2u);
  const nlohmann::json& e = j["evaluations"][0];
  ASSERT_EQ(e["policy"], "greedy");
  EXPECT_NEAR(e["mean_clearance"].get<double>(), 0.6, 1e-12);
  EXPECT_NEAR(e["ci95_clearance"].get<double>(), 12.706204736174707 * std::sqrt(2 * 0.4 * 0.4) / std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(e["grasp_success_rate"].get<double>(), 7.0 / 9.0, 1e-12);
  EXPECT_NEAR(e["action_efficiency"].get<double>(), 7.0 / 10.0, 1e-12);
  EXPECT_NEAR(e["fell_out_per_episode"].get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(e["pushes_per_episode"].get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(e["picks_per_hour"].get<double>(), 3600.0 * 7 / 54.75, 1e-9);  // not the mean of 384 and 500
  EXPECT_FALSE(j["evaluations"][1].contains("mean_clearance")) << "the old file has no clearing columns";
  const std::string md = readFile(out / "compare.md");
  EXPECT_NE(md.find("| clearance (± ci95) | grasp success | action efficiency | fell out/ep | pushes/ep | picks/h |"),
            std::string::npos) << md;
  EXPECT_NE(md.find("| 0.600 ± 5.082 | 0.778 | 0.700 | 0.50 | 0.50 | 460 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| – | – | – | – | – | – |"), std::string::npos) << md;
  // A summary whose clearance is not that of its rows is refused, naming the key.
  writeFile(dir.path / "new" / "summary.json", "{\"policy\": \"greedy\", \"mean_return\": 2.5, \"mean_clearance\": 0.7}\n");
  const pid_t q = spawn({kApps + "deepbin_compare", (dir.path / "new").string(), (dir.path / "old").string(), "--out",
                         out.string()},
                        (dir.path / "compare2.log").string());
  EXPECT_NE(waitExitCode(q), 0);
  EXPECT_NE(readFile(dir.path / "compare2.log").find("mean_clearance 0.7 differs"), std::string::npos)
      << readFile(dir.path / "compare2.log");
}

TEST(CompareProcess, SummaryThatDisagreesWithItsCsvIsRejected) {
  ASSERT_TRUE(fs::exists(kApps + "deepbin_compare"));
  TempDir dir;
  writeFile(dir.path / "x" / "episodes.csv",
            "episode_id,discounted_return\n0,1.0\n1,3.0\n");
  writeFile(dir.path / "x" / "summary.json", "{\"policy\": \"greedy\", \"mean_return\": 5.0}\n");
  const pid_t p = spawn({kApps + "deepbin_compare", (dir.path / "x").string(), "--out", (dir.path / "o").string()},
                        (dir.path / "compare.log").string());
  EXPECT_NE(waitExitCode(p), 0);
  EXPECT_NE(readFile(dir.path / "compare.log").find("differs from the mean"), std::string::npos)
      << readFile(dir.path / "compare.log");
}

}  // namespace
