// Tests of episode records and the evaluation summary: discounted return of a known reward
// sequence, Student-t quantiles against known values, a summary of known episodes, clearance
// and picks-per-hour accounting on constructed episodes, CSV/JSON (and the CSV row round trip).
#include "evaluation/episode_stats.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <tuple>
#include <sstream>
#include <unistd.h>

namespace deepbin {
namespace {

StepResult stepWithReward(double reward, int removed, int fell_out, bool done = false,
                          GraspAction::Kind kind = GraspAction::Kind::OracleRemove) {
  StepResult r;
  r.action_kind = kind;
  r.reward = reward;
  for (int i = 0; i < removed; ++i) r.removed_ids.push_back(i);
  for (int i = 0; i < fell_out; ++i) r.fell_out_ids.push_back(100 + i);
  r.done = done;
  r.termination = done ? Termination::CrateEmpty : Termination::NotDone;
  return r;
}

std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(DiscountedReturn, KnownSequence) {
  // 1 + 0.9 * 1 + 0.81 * (-9) + 0.729 * 1 = 1 + 0.9 - 7.29 + 0.729
  EXPECT_NEAR(discountedReturn({1, 1, -9, 1}, 0.9), 1 + 0.9 - 7.29 + 0.729, 1e-12);
  EXPECT_DOUBLE_EQ(discountedReturn({}, 0.9), 0.0);
  EXPECT_DOUBLE_EQ(discountedReturn({2, 3, 4}, 1.0), 9.0);
  // Ten removals in a row: the geometric sum (1 - 0.9^10) / (1 - 0.9).
  EXPECT_NEAR(discountedReturn(std::vector<double>(10, 1.0), 0.9), (1 - std::pow(0.9, 10)) / 0.1, 1e-12);
}

TEST(StudentT, QuantilesMatchTables) {
  // Closed forms: dof 1 is Cauchy, dof 2 has t = (2p - 1) / sqrt(2 p (1 - p)).
  EXPECT_NEAR(studentTQuantile(0.975, 1), std::tan(M_PI * (0.975 - 0.5)), 1e-9);
  EXPECT_NEAR(studentTQuantile(0.975, 2), (2 * 0.975 - 1) / std::sqrt(2 * 0.975 * 0.025), 1e-10);
  // Table values.
  EXPECT_NEAR(studentTQuantile(0.975, 9), 2.262157163, 1e-8);
  EXPECT_NEAR(studentTQuantile(0.975, 30), 2.042272456, 1e-8);
  EXPECT_NEAR(studentTQuantile(0.975, 99), 1.984216952, 1e-8);
  EXPECT_NEAR(studentTQuantile(0.995, 4), 4.604094871, 1e-8);
  EXPECT_NEAR(studentTQuantile(0.975, 1e7), 1.959963985, 1e-6);  // -> normal
  EXPECT_NEAR(studentTQuantile(0.025, 9), -2.262157163, 1e-8);  // symmetry
  EXPECT_DOUBLE_EQ(studentTQuantile(0.5, 5), 0.0);
  EXPECT_NEAR(studentTCdf(studentTQuantile(0.9, 3.5), 3.5), 0.9, 1e-12);
  EXPECT_THROW(studentTQuantile(1.0, 5), std::invalid_argument);
  EXPECT_THROW(studentTQuantile(0.9, 0), std::invalid_argument);
}

TEST(EpisodeAccumulator, CountsRewardsRemovalsAndAttempts) {
  EpisodeAccumulator acc(12, kDefaultGamma, 4);
  acc.addStep(stepWithReward(1, 1, 0));
  acc.addStep(stepWithReward(0, 0, 0, false, GraspAction::Kind::Grasp));  // failed grasp
  acc.addStep(stepWithReward(1 - 10, 1, 1));
  acc.addStep(stepWithReward(0, 0, 0, true, GraspAction::Kind::NoCandidate));
  const EpisodeRecord r = acc.record(2.5);
  EXPECT_EQ(r.episode_id, 12);
  EXPECT_EQ(r.steps, 4);
  EXPECT_EQ(r.removed, 2);
  EXPECT_EQ(r.fell_out, 1);
  EXPECT_EQ(r.grasp_attempts, 3);
  EXPECT_EQ(r.termination, Termination::CrateEmpty);
  EXPECT_NEAR(r.discounted_return, 1 + 0 - 9 * 0.81, 1e-12);
  EXPECT_DOUBLE_EQ(r.undiscounted_return, -8.0);
  EXPECT_DOUBLE_EQ(r.wall_s, 2.5);
  EXPECT_THROW(acc.addStep(stepWithReward(1, 1, 0)), std::logic_error);  // after the end
}

// A non-default time model whose cycles are round numbers: successful grasp 0.25 + 1.5 + 0.5 +
// 0.75 + 2 + 1 = 6 s, failed grasp 0.25 + 1.5 + 0.5 + 0.75 = 3 s, push 0.25 + 1.5 + 1.25 + 0.5 =
// 3.5 s, no candidate 0.25 s.
RobotTimeModel roundTimeModel() {
  RobotTimeModel m;
  m.sense_plan_s = 0.25;
  m.approach_s = 1.5;
  m.close_s = 0.5;
  m.lift_s = 0.75;
  m.place_s = 2.0;
  m.return_s = 1.0;
  m.push_s = 1.25;
  m.retreat_s = 0.5;
  return m;
}

TEST(RobotTimeModel, DefaultCyclesAndValidation) {
  const RobotTimeModel m;
  EXPECT_DOUBLE_EQ(m.successfulGrasp_s(), 1.0 + 2.0 + 0.5 + 1.0 + 2.0 + 1.5);  // 8 s: 450 picks/h at 100 %
  EXPECT_DOUBLE_EQ(m.failedGrasp_s(), 1.0 + 2.0 + 0.5 + 1.0);
  EXPECT_DOUBLE_EQ(m.pushCycle_s(), 1.0 + 2.0 + 1.0 + 1.0);
  EXPECT_DOUBLE_EQ(picksPerHour(1, m.successfulGrasp_s()), 450.0);
  EXPECT_TRUE(std::isnan(picksPerHour(3, 0.0)));
  StepResult push;
  push.action_kind = GraspAction::Kind::Push;
  EXPECT_DOUBLE_EQ(roundTimeModel().stepTime_s(push), 3.5);
  StepResult stuck_deleted;  // a removal is a successful grasp's time whether lifted or deleted as stuck
  stuck_deleted.action_kind = GraspAction::Kind::OracleRemove;
  stuck_deleted.removed_ids = {3};
  stuck_deleted.target_was_stuck = true;
  EXPECT_DOUBLE_EQ(roundTimeModel().stepTime_s(stuck_deleted), 6.0);
  RobotTimeModel bad;
  bad.place_s = -1.0;
  try {
    bad.validate();
    ADD_FAILURE() << "a negative phase time was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("place_s = -1"), std::string::npos) << e.what();
  }
  bad = RobotTimeModel{};
  bad.push_s = std::numeric_limits<double>::infinity();
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  EXPECT_THROW(EpisodeAccumulator(0, 0.9, 10, bad), std::invalid_argument);
  EXPECT_THROW(EpisodeAccumulator(0, 0.9, -1), std::invalid_argument);
}

// 10 items at reset; grasp (removes 1), failed grasp, push (1 item falls out), grasp (removes 1),
// no candidate: 3 grasp attempts of which 2 succeed, 1 push, 4 actions, 5 steps.
EpisodeRecord constructedEpisode(std::int64_t id) {
  EpisodeAccumulator acc(id, 0.9, 10, roundTimeModel());
  acc.addStep(stepWithReward(1, 1, 0, false, GraspAction::Kind::Grasp));
  acc.addStep(stepWithReward(0, 0, 0, false, GraspAction::Kind::Grasp));
  acc.addStep(stepWithReward(-10, 0, 1, false, GraspAction::Kind::Push));
  acc.addStep(stepWithReward(1, 1, 0, false, GraspAction::Kind::Grasp));
  acc.addStep(stepWithReward(0, 0, 0, true, GraspAction::Kind::NoCandidate));
  return acc.record(0.5);
}

TEST(EpisodeAccumulator, ClearanceSuccessEfficiencyAndRobotTimeOfAConstructedEpisode) {
  const EpisodeRecord r = constructedEpisode(3);
  EXPECT_EQ(r.items_at_start, 10);
  EXPECT_EQ(r.steps, 5);
  EXPECT_EQ(r.removed, 2);
  EXPECT_EQ(r.fell_out, 1);
  EXPECT_EQ(r.grasp_attempts, 3);
  EXPECT_EQ(r.grasp_successes, 2);
  EXPECT_EQ(r.pushes, 1);
  EXPECT_EQ(r.actions, 4);  // the no-candidate step is not an action
  EXPECT_DOUBLE_EQ(r.clearance, 0.2);
  // success 6 + failed 3 + push 3.5 + success 6 + no candidate 0.25
  EXPECT_DOUBLE_EQ(r.robot_time_s, 18.75);
  EXPECT_DOUBLE_EQ(r.picksPerHour(), 3600.0 * 2 / 18.75);  // 384
  EXPECT_DOUBLE_EQ(r.undiscounted_return, -8.0);
  // With the default model: 8 + 4.5 + 5 + 8 + 1.
  EpisodeAccumulator with_defaults(0, 0.9, 10);
  for (const auto& [reward, removed, fell, kind] :
       std::vector<std::tuple<double, int, int, GraspAction::Kind>>{{1, 1, 0, GraspAction::Kind::Grasp},
                                                                    {0, 0, 0, GraspAction::Kind::Grasp},
                                                                    {-10, 0, 1, GraspAction::Kind::Push},
                                                                    {1, 1, 0, GraspAction::Kind::Grasp}}) {
    with_defaults.addStep(stepWithReward(reward, removed, fell, false, kind));
  }
  with_defaults.addStep(stepWithReward(0, 0, 0, true, GraspAction::Kind::NoCandidate));
  EXPECT_DOUBLE_EQ(with_defaults.record(0).robot_time_s, 26.5);
  // An episode whose crate started empty is clear.
  EpisodeAccumulator empty(1, 0.9, 0);
  empty.addStep(stepWithReward(0, 0, 0, true, GraspAction::Kind::NoCandidate));
  EXPECT_DOUBLE_EQ(empty.record(0).clearance, 1.0);
  EXPECT_EQ(empty.record(0).actions, 0);
}

TEST(Summary, ClearingMetricsAreMeansWithIntervalsAndRatiosOfSums) {
  // A: the constructed episode (clearance 0.2, 2 of 3 grasps, 4 actions, 18.75 s).
  // B: 5 items, all removed by 5 of 6 grasps, no push, 36 s.
  EpisodeRecord b;
  b.episode_id = 4;
  b.steps = 6;
  b.items_at_start = 5;
  b.removed = 5;
  b.grasp_attempts = 6;
  b.grasp_successes = 5;
  b.actions = 6;
  b.clearance = 1.0;
  b.robot_time_s = 36.0;
  b.termination = Termination::CrateEmpty;
  const std::vector<EpisodeRecord> episodes = {constructedEpisode(3), b};
  const EvaluationSummary s = summarize(episodes, 2.0);
  EXPECT_DOUBLE_EQ(s.mean_clearance, 0.6);
  EXPECT_NEAR(s.sd_clearance, std::sqrt(2 * 0.4 * 0.4), 1e-12);
  EXPECT_NEAR(s.ci95_clearance, 12.706204736174707 * std::sqrt(2 * 0.4 * 0.4) / std::sqrt(2.0), 1e-9);
  EXPECT_DOUBLE_EQ(s.cleared_fraction, 0.5);
  EXPECT_EQ(s.grasp_attempts, 9);
  EXPECT_EQ(s.grasp_successes, 7);
  EXPECT_DOUBLE_EQ(s.grasp_success_rate, 7.0 / 9.0);
  EXPECT_EQ(s.actions, 10);
  EXPECT_DOUBLE_EQ(s.actions_per_episode, 5.0);
  EXPECT_DOUBLE_EQ(s.action_efficiency, 7.0 / 10.0);
  EXPECT_EQ(s.pushes, 1);
  EXPECT_DOUBLE_EQ(s.pushes_per_episode, 0.5);
  EXPECT_DOUBLE_EQ(s.fell_out_per_episode, 0.5);
  EXPECT_DOUBLE_EQ(s.extraneous_per_episode, 0.5);  // the older name, kept
  EXPECT_DOUBLE_EQ(s.robot_time_s, 54.75);
  // A ratio of sums (460.3), not the mean of the episodes' 384 and 500.
  EXPECT_DOUBLE_EQ(s.picks_per_hour, 3600.0 * 7 / 54.75);
  EXPECT_NE(s.picks_per_hour, (384.0 + 500.0) / 2);
  // No attempts, no actions, no robot time: NaN, not 0 or a division by zero.
  EpisodeRecord idle;
  idle.items_at_start = 3;
  const EvaluationSummary none = summarize({idle}, 1.0);
  EXPECT_TRUE(std::isnan(none.grasp_success_rate));
  EXPECT_TRUE(std::isnan(none.action_efficiency));
  EXPECT_TRUE(std::isnan(none.picks_per_hour));
  EXPECT_TRUE(std::isnan(none.ci95_clearance));
  EXPECT_DOUBLE_EQ(none.cleared_fraction, 0.0);
}

TEST(Summary, KnownEpisodes) {
  // Returns 1..10: mean 5.5, sample sd sqrt(110/12) = 3.02765..., ci = t_{.975,9} sd / sqrt(10).
  std::vector<EpisodeRecord> episodes(10);
  for (int i = 0; i < 10; ++i) {
    episodes[i].episode_id = i;
    episodes[i].discounted_return = i + 1;
    episodes[i].undiscounted_return = 2 * (i + 1);
    episodes[i].removed = i % 2 == 0 ? 10 : 8;
    episodes[i].fell_out = i == 3 ? 2 : 0;
    episodes[i].grasp_attempts = 10;
    episodes[i].steps = 10;
  }
  const EvaluationSummary s = summarize(episodes, 4.0);
  EXPECT_EQ(s.episodes, 10);
  EXPECT_DOUBLE_EQ(s.mean_return, 5.5);
  EXPECT_NEAR(s.sd_return, std::sqrt(110.0 / 12.0), 1e-12);
  EXPECT_NEAR(s.ci95, 2.262157163 * std::sqrt(110.0 / 12.0) / std::sqrt(10.0), 1e-8);
  EXPECT_DOUBLE_EQ(s.mean_undiscounted, 11.0);
  EXPECT_DOUBLE_EQ(s.removed_per_episode, 9.0);
  EXPECT_DOUBLE_EQ(s.extraneous_per_episode, 0.2);
  EXPECT_EQ(s.grasp_attempts, 100);
  EXPECT_EQ(s.steps, 100);
  EXPECT_DOUBLE_EQ(s.steps_per_s, 25.0);

  const EvaluationSummary one = summarize({episodes[0]}, 1.0);
  EXPECT_TRUE(std::isnan(one.ci95));  // no interval from one episode
  EXPECT_DOUBLE_EQ(one.mean_return, 1.0);
}

TEST(Writers, JsonAndCsvAreWrittenAtomicallyWithAllFields) {
  const auto dir = std::filesystem::temp_directory_path() / ("deepbin_stats_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::vector<EpisodeRecord> episodes(2);
  episodes[0].episode_id = 0;
  episodes[0].discounted_return = 1.5;
  episodes[0].termination = Termination::CrateEmpty;
  episodes[1].episode_id = 1;
  episodes[1].discounted_return = -0.5;
  episodes[1].termination = Termination::NoRemovalStreak;
  EvaluationInfo info;
  info.policy = "lowest";
  info.seed = 7;
  info.lcm_url = "memq://";
  info.catalog_hash = 0xabcULL;
  writeSummaryJson(dir / "summary.json", summarize(episodes, 1.0), info);
  writeEpisodesCsv(dir / "episodes.csv", episodes);

  const nlohmann::json j = nlohmann::json::parse(readFile(dir / "summary.json"));
  for (const char* key : {"policy", "episodes", "mean_return", "ci95", "mean_undiscounted", "removed_per_episode",
                          "extraneous_per_episode", "grasp_attempts", "wall_s", "steps_per_s", "seed", "lcm_url",
                          "catalog_hash", "mean_clearance", "ci95_clearance", "sd_clearance", "cleared_fraction",
                          "grasp_successes", "grasp_success_rate", "actions", "actions_per_episode",
                          "action_efficiency", "pushes", "pushes_per_episode", "fell_out_per_episode", "robot_time_s",
                          "picks_per_hour", "robot_time_model"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["robot_time_model"]["place_s"].get<double>(), RobotTimeModel{}.place_s);
  EXPECT_EQ(j["policy"], "lowest");
  EXPECT_EQ(j["episodes"], 2);
  EXPECT_DOUBLE_EQ(j["mean_return"].get<double>(), 0.5);
  EXPECT_EQ(j["catalog_hash"], "0000000000000abc");

  const std::string csv = readFile(dir / "episodes.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3);  // header + 2 rows
  // The first eight columns of before in their places, the new ones, and wall_s last as before
  // (readers that compare rows without their last column, the wall time, keep working).
  EXPECT_EQ(csv.rfind("episode_id,steps,discounted_return,undiscounted_return,removed,fell_out,grasp_attempts,"
                      "termination,items_at_start,grasp_successes,pushes,actions,clearance,robot_time_s,"
                      "picks_per_hour,seed,worker_id,wall_s\n",
                      0),
            0u);
  EXPECT_NE(csv.find("\n1,0,-0.5,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",,,0\n"), std::string::npos) << csv;  // seed and worker unknown: empty cells
  // Nothing left behind but the two files.
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()), 2);
  EXPECT_THROW(writeEpisodesCsv(dir / "no_such_dir" / "x.csv", episodes), std::runtime_error);
  std::filesystem::remove_all(dir);
}


std::string fileText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<EpisodeRecord> syntheticEpisodes(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> ret(3.0, 1.7);
  std::uniform_int_distribution<int> small(0, 9);
  std::vector<EpisodeRecord> episodes;
  for (int i = 0; i < n; ++i) {
    EpisodeRecord e;
    e.episode_id = i;
    e.steps = 1 + small(rng);
    e.discounted_return = ret(rng);
    e.undiscounted_return = e.discounted_return * 1.3;
    e.removed = small(rng);
    e.fell_out = small(rng) / 4;
    e.grasp_attempts = small(rng);
    e.termination = i % 7 == 0 ? Termination::StepLimit : Termination::CrateEmpty;
    e.wall_s = 0.01 * small(rng);
    e.items_at_start = 9;
    e.clearance = e.removed / 9.0;
    e.grasp_successes = std::min(e.removed, e.grasp_attempts);
    e.pushes = small(rng) / 3;
    e.actions = e.grasp_attempts + e.pushes;
    e.robot_time_s = 0.37 * e.steps + 2.9 * e.actions;
    episodes.push_back(e);
  }
  return episodes;
}

TEST(EpisodeTotals, StreamedSummaryEqualsTheOneOfAllRecords) {
  for (const int n : {1, 2, 3, 347}) {
    const std::vector<EpisodeRecord> episodes = syntheticEpisodes(n, 17 + n);
    EpisodeTotals totals;
    for (const EpisodeRecord& e : episodes) totals.add(e);
    // The reference, computed here from all records: sums in order, two-pass sd.
    EvaluationSummary all;
    double sum = 0, sum_u = 0, sum_removed = 0, sum_fell = 0, sum_clearance = 0, robot_time = 0;
    int cleared = 0;
    for (const EpisodeRecord& e : episodes) {
      sum += e.discounted_return;
      sum_u += e.undiscounted_return;
      sum_removed += e.removed;
      sum_fell += e.fell_out;
      all.grasp_attempts += e.grasp_attempts;
      all.steps += e.steps;
      sum_clearance += e.clearance;
      robot_time += e.robot_time_s;
      all.grasp_successes += e.grasp_successes;
      all.actions += e.actions;
      all.pushes += e.pushes;
      cleared += e.removed == e.items_at_start ? 1 : 0;
    }
    all.mean_clearance = sum_clearance / n;
    all.cleared_fraction = static_cast<double>(cleared) / n;
    all.grasp_success_rate = static_cast<double>(all.grasp_successes) / all.grasp_attempts;
    all.action_efficiency = sum_removed / all.actions;
    all.pushes_per_episode = static_cast<double>(all.pushes) / n;
    all.actions_per_episode = static_cast<double>(all.actions) / n;
    all.robot_time_s = robot_time;
    all.picks_per_hour = 3600.0 * sum_removed / robot_time;
    all.mean_return = sum / n;
    all.mean_undiscounted = sum_u / n;
    all.removed_per_episode = sum_removed / n;
    all.extraneous_per_episode = sum_fell / n;
    all.grasp_attempts_per_episode = static_cast<double>(all.grasp_attempts) / n;
    all.steps_per_s = all.steps / 12.5;
    if (n >= 2) {
      double sq = 0;
      for (const EpisodeRecord& e : episodes) sq += (e.discounted_return - all.mean_return) * (e.discounted_return - all.mean_return);
      all.sd_return = std::sqrt(sq / (n - 1.0));
      all.ci95 = studentTQuantile(0.975, n - 1.0) * all.sd_return / std::sqrt(static_cast<double>(n));
      double sq_c = 0;
      for (const EpisodeRecord& e : episodes) sq_c += (e.clearance - all.mean_clearance) * (e.clearance - all.mean_clearance);
      all.sd_clearance = std::sqrt(sq_c / (n - 1.0));
      all.ci95_clearance = studentTQuantile(0.975, n - 1.0) * all.sd_clearance / std::sqrt(static_cast<double>(n));
    }
    const EvaluationSummary streamed = totals.summary(12.5);
    EXPECT_EQ(summarize(episodes, 12.5).mean_return, streamed.mean_return);  // summarize() is the same totals
    EXPECT_EQ(streamed.episodes, n);
    EXPECT_EQ(streamed.mean_return, all.mean_return) << "same sums in the same order: bit for bit";
    EXPECT_EQ(streamed.mean_undiscounted, all.mean_undiscounted);
    EXPECT_EQ(streamed.removed_per_episode, all.removed_per_episode);
    EXPECT_EQ(streamed.extraneous_per_episode, all.extraneous_per_episode);
    EXPECT_EQ(streamed.grasp_attempts, all.grasp_attempts);
    EXPECT_EQ(streamed.grasp_attempts_per_episode, all.grasp_attempts_per_episode);
    EXPECT_EQ(streamed.steps, all.steps);
    EXPECT_EQ(streamed.steps_per_s, all.steps_per_s);
    EXPECT_EQ(streamed.mean_clearance, all.mean_clearance);
    EXPECT_EQ(streamed.cleared_fraction, all.cleared_fraction);
    EXPECT_EQ(streamed.grasp_successes, all.grasp_successes);
    EXPECT_EQ(streamed.actions, all.actions);
    EXPECT_EQ(streamed.pushes, all.pushes);
    EXPECT_EQ(streamed.pushes_per_episode, all.pushes_per_episode);
    EXPECT_EQ(streamed.actions_per_episode, all.actions_per_episode);
    EXPECT_EQ(streamed.fell_out_per_episode, all.extraneous_per_episode);
    EXPECT_EQ(streamed.robot_time_s, all.robot_time_s);
    EXPECT_EQ(streamed.picks_per_hour, all.picks_per_hour);
    if (all.grasp_attempts > 0) {
      EXPECT_EQ(streamed.grasp_success_rate, all.grasp_success_rate);
    }
    if (all.actions > 0) {
      EXPECT_EQ(streamed.action_efficiency, all.action_efficiency);
    }
    const EvaluationSummary batch = summarize(episodes, 12.5);
    EXPECT_EQ(batch.mean_clearance, streamed.mean_clearance);
    EXPECT_EQ(batch.picks_per_hour, streamed.picks_per_hour);
    if (n < 2) {
      EXPECT_TRUE(std::isnan(streamed.sd_return));
      EXPECT_TRUE(std::isnan(streamed.ci95));
      EXPECT_TRUE(std::isnan(streamed.ci95_clearance));
    } else {
      EXPECT_NEAR(streamed.sd_return, all.sd_return, 1e-12);
      EXPECT_NEAR(streamed.ci95, all.ci95, 1e-12);
      EXPECT_GT(streamed.sd_return, 0.0);
      EXPECT_NEAR(streamed.sd_clearance, all.sd_clearance, 1e-12);
      EXPECT_NEAR(streamed.ci95_clearance, all.ci95_clearance, 1e-12);
    }
    std::int64_t step_limit = 0;
    for (const EpisodeRecord& e : episodes) step_limit += e.termination == Termination::StepLimit ? 1 : 0;
    EXPECT_EQ(totals.terminations().at("step_limit"), step_limit) << toString(Termination::StepLimit);
  }
  const EvaluationSummary none = EpisodeTotals().summary(1.0);
  EXPECT_EQ(none.episodes, 0);
  EXPECT_TRUE(std::isnan(none.mean_return));
}

TEST(EpisodesCsv, RowsParseBackToTheSameRecord) {
  std::vector<EpisodeRecord> episodes = syntheticEpisodes(50, 3);
  episodes.push_back(constructedEpisode(77));
  episodes.back().termination = Termination::NoRemovalStreak;
  episodes.back().discounted_return = 0.1 + 0.2;  // not a short decimal
  for (const EpisodeRecord& e : episodes) {
    const std::string row = episodesCsvRow(e);
    const EpisodeRecord r = parseEpisodesCsvRow(row);
    EXPECT_EQ(r.episode_id, e.episode_id);
    EXPECT_EQ(r.steps, e.steps);
    EXPECT_EQ(r.discounted_return, e.discounted_return) << row;  // bit for bit
    EXPECT_EQ(r.undiscounted_return, e.undiscounted_return);
    EXPECT_EQ(r.removed, e.removed);
    EXPECT_EQ(r.fell_out, e.fell_out);
    EXPECT_EQ(r.grasp_attempts, e.grasp_attempts);
    EXPECT_EQ(r.termination, e.termination);
    EXPECT_EQ(r.wall_s, e.wall_s);
    EXPECT_EQ(r.items_at_start, e.items_at_start);
    EXPECT_EQ(r.grasp_successes, e.grasp_successes);
    EXPECT_EQ(r.pushes, e.pushes);
    EXPECT_EQ(r.actions, e.actions);
    EXPECT_EQ(r.clearance, e.clearance);
    EXPECT_EQ(r.robot_time_s, e.robot_time_s);
    EXPECT_EQ(r.seed, e.seed);
    EXPECT_EQ(r.worker_id, e.worker_id);
    EXPECT_EQ(episodesCsvRow(r), row);
  }
  const std::string row = episodesCsvRow(constructedEpisode(5));
  EXPECT_NE(row.find(",10,2,1,4,0.2,18.75,384,,,0.5\n"), std::string::npos) << row;  // the hand-computed figures
  try {
    parseEpisodesCsvRow("1,2,0.5,0.5,1,0,1,crate_empty,10,1,0,x,0.1,8,450,0.1");
    ADD_FAILURE() << "a row with a non-number was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("actions = 'x'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parseEpisodesCsvRow("1,2,0.5,0.5,1,0,1,crate_empty,0.1"), std::invalid_argument);  // old, short row
  EXPECT_THROW(parseEpisodesCsvRow("1,2,0.5,0.5,1,0,1,crate_empty,10,1,0,1,0.1,8,450,7,0.1"), std::invalid_argument);
  try {
    parseEpisodesCsvRow("1,2,0.5,0.5,1,0,1,crate_empty,10,1,0,1,0.1,8,450,-7,2,0.1");
    ADD_FAILURE() << "a negative seed was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("seed = '-7'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parseEpisodesCsvRow("1,2,0.5,0.5,1,0,1,crate_full,10,1,0,1,0.1,8,450,0.1"), std::invalid_argument);
}

TEST(EpisodesCsv, PileKeysRoundTripAndOldRowsStillParse) {
  EpisodeRecord e = constructedEpisode(5);
  e.seed = 18446744073709551615ULL;  // any 64-bit seed
  e.worker_id = 3;
  const std::string row = episodesCsvRow(e);
  EXPECT_NE(row.find(",384,18446744073709551615,3,0.5\n"), std::string::npos) << row;
  const EpisodeRecord back = parseEpisodesCsvRow(row);
  EXPECT_EQ(back.seed, e.seed);
  EXPECT_EQ(back.worker_id, 3);
  EXPECT_EQ(back.episode_id, 5);
  // A pile seed without a worker (in-process episodes).
  e.worker_id.reset();
  e.seed = 7;
  const EpisodeRecord no_worker = parseEpisodesCsvRow(episodesCsvRow(e));
  EXPECT_EQ(no_worker.seed, std::optional<std::uint64_t>(7));
  EXPECT_FALSE(no_worker.worker_id.has_value());
  // A row of the 16 columns from before seed and worker_id: the record without them.
  const EpisodeRecord old = parseEpisodesCsvRow("4,2,0.5,0.5,1,0,1,crate_empty,10,1,0,1,0.1,8,450,0.25\n");
  EXPECT_EQ(old.episode_id, 4);
  EXPECT_EQ(old.robot_time_s, 8.0);
  EXPECT_EQ(old.wall_s, 0.25);
  EXPECT_FALSE(old.seed.has_value());
  EXPECT_FALSE(old.worker_id.has_value());
}

TEST(StreamedCsvFile, AppearsWholeOnCommitWithTheContentOfTheAtomicWriter) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("deepbin_streamed_csv_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const std::vector<EpisodeRecord> episodes = syntheticEpisodes(300, 5);
  writeEpisodesCsv(dir.string() + "_reference.csv", episodes);  // (creates nothing in dir)
  {
    StreamedCsvFile uncommitted(dir / "gone.csv", episodesCsvHeader());
    uncommitted.append(episodesCsvRow(episodes[0]));
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "gone.csv"));
  for (const auto& entry : std::filesystem::directory_iterator(dir)) ADD_FAILURE() << "left behind: " << entry.path();
  StreamedCsvFile streamed(dir / "episodes.csv", episodesCsvHeader());
  for (const EpisodeRecord& e : episodes) streamed.append(episodesCsvRow(e));
  EXPECT_FALSE(std::filesystem::exists(dir / "episodes.csv")) << "visible before commit";
  streamed.commit();
  EXPECT_EQ(fileText(dir / "episodes.csv"), fileText(dir.string() + "_reference.csv"));
  std::filesystem::remove(dir.string() + "_reference.csv");
  std::filesystem::remove_all(dir);
}

TEST(RewriteCsvKeepingRows, KeepsTheFirstRowsCutsTheRestAndRefusesAShortFile) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("deepbin_rewrite_csv_" + std::to_string(::getpid()) + ".csv");
  writeFileAtomically(path, "a,b\n1,x\n2,y\n3,z\n");
  rewriteCsvKeepingRows(path, "a,b\n", 2, "9,w\n");
  EXPECT_EQ(fileText(path), "a,b\n1,x\n2,y\n9,w\n");
  try {
    rewriteCsvKeepingRows(path, "a,b\n", 5, "");
    ADD_FAILURE() << "no error for a file with fewer rows than kept";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(fileText(path), "a,b\n1,x\n2,y\n9,w\n") << "a failed rewrite must leave the file as it was";
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace deepbin
