// Benchmarks that print one JSON object each: `deepbin_bench physics` times pile resets
// and removals and measures settling and interpenetration on a catalog; `deepbin_bench
// planner` builds the grasp database and times the candidate search on reset piles.
// `deepbin_bench learner` times DQN updates (batch 50, MLP 200-10, target max over the next
// candidates, each with the learn_every transitions that training adds to replay per update)
// for every feature kind, counts their multiply-adds (flops_per_update,
// gflops_per_s), one action choice, and replay bytes per transition.
// `deepbin_bench render` times one snapshot (render + PNG) and counts frames dropped at full speed.
#include "common/hashing.hpp"
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "evaluation/paper_ordering.hpp"
#include "graspdb/grasp_database.hpp"
#include "graspdb/grasp_statistics.hpp"
#include "gripper/gripper.hpp"
#include "planner/candidate_planner.hpp"
#include "rollout/episode_runner.hpp"
#include "render/snapshot_recorder.hpp"
#include "learner/dqn_agent.hpp"
#include "sim/pile_sim.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <utility>

#include <unistd.h>

namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

struct PhysicsOptions {
  std::string catalog_dir;
  int episodes = 20;
  std::uint64_t seed = 1;
  int items = 10;
  double scale = 1.0;
  double step_s = 0.0;         // > 0: override the physics step
  double drop_height_m = 0.0;  // > 0: override the drop height
  std::string config_path;     // run config file (TOML); the options above override it when given
  deepbin::RunConfig run;      // the effective config (file + command line), set by main
};

nlohmann::json benchPhysics(const PhysicsOptions& opt) {
  const auto t_load = Clock::now();
  deepbin::Catalog catalog = deepbin::loadRunCatalog(opt.catalog_dir, opt.run);  // as deepbin_sim does
  const double load_s = seconds(t_load, Clock::now());
  const deepbin::SimConfig& config = opt.run.sim;
  deepbin::PileSim sim(catalog, config, opt.run.gripper);
  std::mt19937_64 choice_rng(opt.seed);
  // Pushes as the planner proposes them (a database without grasps: pushes only, checked),
  // every other step, when the config has pushes.
  deepbin::GraspDatabase no_grasps;
  no_grasps.items.resize(catalog.items.size());
  deepbin::PlannerConfig push_config = opt.run.planner;
  push_config.pushes = true;
  push_config.push_items = config.items_per_episode;
  deepbin::CandidatePlanner pusher(catalog, no_grasps, opt.run.gripper, config.crate, push_config);

  std::vector<double> reset_s, removal_s, removal_sim_s, push_s;
  int pushes = 0, push_fell_out = 0;
  int settles = 0, capped = 0, explosions = 0, items_lost = 0, drops = 0;
  double max_rest_penetration = 0.0, max_transient_penetration = 0.0;
  long steps = 0;
  const auto t_all = Clock::now();
  for (int e = 0; e < opt.episodes; ++e) {
    const auto t0 = Clock::now();
    sim.reset(opt.seed, e);
    reset_s.push_back(seconds(t0, Clock::now()));
    for (const auto& d : sim.lastResetStats().drops) {
      ++settles;
      ++drops;
      capped += d.hit_cap ? 1 : 0;
      max_transient_penetration = std::max(max_transient_penetration, d.max_penetration_m);
    }
    items_lost += sim.lastResetStats().items_lost;
    explosions += sim.lastResetStats().exploded ? 1 : 0;
    max_rest_penetration = std::max(max_rest_penetration, sim.currentMaxPenetration());
    while (!sim.done()) {
      // Every other step a push (a random one of the planner's, when there is one), else
      // remove a random item unconditionally: every kind of removal and push gets timed.
      const auto& items = sim.state().items;
      deepbin::GraspAction action;
      action.kind = deepbin::GraspAction::Kind::OracleRemove;
      action.item_id = items[choice_rng() % items.size()].item_id;
      if (opt.run.planner.pushes && steps % 2 == 0) {
        const std::vector<deepbin::Candidate> candidates = pusher.plan(sim.state(), deepbin::SearchMode::Heuristic);
        if (!candidates.empty()) action = candidates[choice_rng() % candidates.size()].action;
      }
      const bool is_push = action.kind == deepbin::GraspAction::Kind::Push;
      const auto t1 = Clock::now();
      const deepbin::StepResult r = sim.step(action);
      (is_push ? push_s : removal_s).push_back(seconds(t1, Clock::now()));
      if (is_push) {
        ++pushes;
        push_fell_out += static_cast<int>(r.fell_out_ids.size());
      } else {
        removal_sim_s.push_back(r.settle.sim_s);
      }
      ++steps;
      ++settles;
      capped += r.settle.hit_cap ? 1 : 0;
      explosions += r.settle.exploded ? 1 : 0;
      max_transient_penetration = std::max(max_transient_penetration, r.settle.max_penetration_m);
      if (!sim.done()) max_rest_penetration = std::max(max_rest_penetration, sim.currentMaxPenetration());
    }
  }
  const double wall = seconds(t_all, Clock::now());
  return {
      {"benchmark", "physics"},
      {"catalog", opt.catalog_dir.empty() ? "builtin" : opt.catalog_dir},
      {"catalog_items", catalog.items.size()},
      {"catalog_rejected", catalog.rejected.size()},
      {"catalog_load_s", load_s},
      {"episodes", opt.episodes},
      {"items_per_episode", config.items_per_episode},
      {"reset_s_median", percentile(reset_s, 0.5)},
      {"reset_s_p95", percentile(reset_s, 0.95)},
      {"removal_s_median", percentile(removal_s, 0.5)},
      {"removal_s_p95", percentile(removal_s, 0.95)},
      {"removal_sim_s_median", percentile(removal_sim_s, 0.5)},
      {"pushes", pushes},
      {"push_s_median", push_s.empty() ? nlohmann::json(nullptr) : nlohmann::json(percentile(push_s, 0.5))},
      {"push_s_p95", push_s.empty() ? nlohmann::json(nullptr) : nlohmann::json(percentile(push_s, 0.95))},
      {"push_fell_out_per_push", pushes ? static_cast<double>(push_fell_out) / pushes : 0.0},
      {"settles", settles},
      {"settle_cap_fraction", settles ? static_cast<double>(capped) / settles : 0.0},
      {"max_penetration_m", max_rest_penetration},
      {"max_transient_penetration_m", max_transient_penetration},
      {"explosions", explosions},
      {"items_lost_at_reset_fraction", drops ? static_cast<double>(items_lost) / drops : 0.0},
      {"removals", removal_s.size()},
      {"wall_s", wall},
      {"step_s", config.step_s},
  };
}

struct PlannerBenchOptions {
  std::string catalog_dir;
  int piles = 20;
  int repeats = 20;            // timed heuristic plans per pile (after one warm-up)
  std::uint64_t seed = 1;
  int items = 10;
  int threads = 0;             // grasp database build
  std::string graspdb_cache;   // empty: build (and time) the database in memory
  int min_candidates = deepbin::PlannerConfig{}.min_candidates;
  double approach_distance_m = -1.0;  // < 0: the full sweep (GripperCheckConfig's default)
  std::string config_path;     // run config file (TOML); --items, --min-candidates override it when given
  deepbin::RunConfig run;      // the effective config (file + command line), set by main
};

/// Feeds every field of the candidates that reaches a policy or the simulator into `hash`.
void hashCandidates(deepbin::Fnv1a64& hash, const std::vector<deepbin::Candidate>& candidates) {
  hash.integer(candidates.size());
  for (const deepbin::Candidate& c : candidates) {
    const deepbin::GraspAction& a = c.action;
    for (const int v : {static_cast<int>(a.kind), a.item_id, c.grasp_index, c.slot, c.search_pass}) {
      hash.integer(static_cast<std::uint64_t>(static_cast<std::int64_t>(v)));
    }
    for (const double v : {a.x_m, a.y_m, a.theta_rad, a.depth_m, a.p_grasp, a.opening_m, a.push_length_m}) hash.real(v);
    hash.matrix(a.gripper_orientation.coeffs());
    hash.matrix(a.push_direction);
  }
}

/// What benchPlanner gathers over its piles.
struct PlannerTally {
  std::vector<double> heuristic_ms, exhaustive_ms;
  double heuristic_candidates = 0, exhaustive_candidates = 0, exhaustive_check_s = 0;
  std::uint64_t exhaustive_checks = 0, exhaustive_narrowphase = 0, heuristic_checks = 0;
  std::map<std::string, long> block_counts;  // over all usable grasps of all piles
  std::map<std::string, std::map<std::string, long>> tilt_block_counts;  // the same per approach tilt [deg]
  std::map<std::string, long> push_block_counts;  // over all proposed pushes of all items of all piles
  long top_item_graspable = 0;  // piles whose highest item has a free grasp
  long pairs = 0, pairs_exhaustive_found = 0, pairs_missed = 0, piles_without_candidate = 0, usable_grasps = 0;
  deepbin::Fnv1a64 candidates_hash;  // every candidate of every plan: equal exactly when two builds plan alike

  /// Times `repeats` heuristic plans (after a warm-up) and one exhaustive plan of `state`.
  void timePlans(deepbin::CandidatePlanner& planner, const deepbin::PileState& state, int repeats) {
    pairs += static_cast<long>(state.items.size());
    for (const auto& pose : state.items) usable_grasps += static_cast<long>(planner.usableGrasps(pose).size());
    deepbin::PlanStats stats;
    std::vector<deepbin::Candidate> heuristic = planner.plan(state, deepbin::SearchMode::Heuristic, &stats);  // warm-up
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      heuristic = planner.plan(state, deepbin::SearchMode::Heuristic, &stats);
      heuristic_ms.push_back(1e3 * seconds(t0, Clock::now()));
      heuristic_checks += stats.grasps_checked;
    }
    const auto t1 = Clock::now();
    const std::vector<deepbin::Candidate> exhaustive = planner.plan(state, deepbin::SearchMode::Exhaustive, &stats);
    const double exhaustive_s = seconds(t1, Clock::now());
    exhaustive_ms.push_back(1e3 * exhaustive_s);
    exhaustive_check_s += exhaustive_s;
    exhaustive_checks += stats.grasps_checked;
    exhaustive_narrowphase += stats.narrowphase_queries;
    hashCandidates(candidates_hash, heuristic);
    hashCandidates(candidates_hash, exhaustive);
    heuristic_candidates += static_cast<double>(heuristic.size());
    exhaustive_candidates += static_cast<double>(exhaustive.size());
    if (heuristic.empty()) ++piles_without_candidate;
    std::set<int> heuristic_items;
    for (const auto& c : heuristic) heuristic_items.insert(c.action.item_id);
    const std::size_t top_slot = deepbin::CandidatePlanner::slotsByHeight(state).front();
    for (const auto& c : exhaustive) top_item_graspable += c.slot == static_cast<int>(top_slot) ? 1 : 0;
    for (const auto& c : exhaustive) {
      ++pairs_exhaustive_found;
      if (!heuristic_items.count(c.action.item_id)) ++pairs_missed;
    }
  }

  /// Why grasps fail: every usable grasp and proposed push of every item of `state` checked.
  void countOutcomes(deepbin::CandidatePlanner& planner, const deepbin::PileState& state, bool pushes) {
    planner.checker().setState(state);
    for (std::size_t slot = 0; slot < state.items.size(); ++slot) {
      for (const auto& [index, grasp] : planner.usableGrasps(state.items[slot])) {
        const char* outcome = deepbin::toString(planner.checker().check(slot, grasp));
        ++block_counts[outcome];
        // Per tilt bin: the approach tilt rounded to 5 deg.
        const int bin = static_cast<int>(std::lround(grasp.approach_tilt_rad * 180.0 / M_PI / 5.0)) * 5;
        ++tilt_block_counts[std::to_string(bin)][outcome];
      }
      if (!pushes) continue;
      for (const deepbin::PushPose& push : planner.proposedPushes(state, slot)) {
        ++push_block_counts[deepbin::toString(planner.checker().checkPush(push))];
      }
    }
  }

  void write(nlohmann::json& out, double piles) const {
    out["candidates_ms_median"] = percentile(heuristic_ms, 0.5);
    out["candidates_ms_p95"] = percentile(heuristic_ms, 0.95);
    out["exhaustive_ms_median"] = percentile(exhaustive_ms, 0.5);
    out["exhaustive_ms_p95"] = percentile(exhaustive_ms, 0.95);
    // One query = one full grasp check (approach sweep, target, closing), in the exhaustive search.
    out["collision_queries_per_s"] = exhaustive_check_s > 0 ? static_cast<double>(exhaustive_checks) / exhaustive_check_s : 0.0;
    out["narrowphase_queries_per_grasp_check"] =
        exhaustive_checks ? static_cast<double>(exhaustive_narrowphase) / static_cast<double>(exhaustive_checks) : 0.0;
    out["heuristic_grasp_checks_mean"] =
        heuristic_ms.empty() ? 0.0 : static_cast<double>(heuristic_checks) / heuristic_ms.size();
    out["exhaustive_grasp_checks_mean"] = static_cast<double>(exhaustive_checks) / piles;
    out["heuristic_candidates_mean"] = heuristic_candidates / piles;
    out["exhaustive_candidates_mean"] = exhaustive_candidates / piles;
    out["usable_top_down_grasps_per_item"] = pairs ? static_cast<double>(usable_grasps) / pairs : 0.0;
    out["piles_without_candidate"] = piles_without_candidate;
    out["top_item_graspable_fraction"] = static_cast<double>(top_item_graspable) / piles;
    // (state, item) pairs where the exhaustive search finds a free grasp but the heuristic
    // returns none for that item, over the pairs the exhaustive search finds.
    out["heuristic_loss"] = pairs_exhaustive_found ? static_cast<double>(pairs_missed) / pairs_exhaustive_found : 0.0;
    out["heuristic_loss_over_all_pairs"] = pairs ? static_cast<double>(pairs_missed) / pairs : 0.0;
    out["usable_grasp_check_outcomes"] = block_counts;
    out["usable_grasp_check_outcomes_by_tilt_deg"] = tilt_block_counts;
    out["proposed_push_check_outcomes"] = push_block_counts;
    out["exhaustive_found_fraction"] = pairs ? static_cast<double>(pairs_exhaustive_found) / pairs : 0.0;
    out["candidates_fnv1a"] = fmt::format("{:016x}", candidates_hash.value());
  }
};

nlohmann::json benchPlanner(const PlannerBenchOptions& opt) {
  const deepbin::SimConfig& config = opt.run.sim;
  const deepbin::ParallelJawGripper& gripper = opt.run.gripper;
  deepbin::Catalog catalog = deepbin::loadRunCatalog(opt.catalog_dir, opt.run);  // as deepbin_planner does

  const auto t_db = Clock::now();
  deepbin::GraspDatabaseOrigin origin{true, "no cache file given"};
  const deepbin::GraspSamplingParams& sampling = opt.run.grasps;
  const deepbin::GraspDatabase database =
      opt.graspdb_cache.empty()
          ? deepbin::buildGraspDatabase(catalog, gripper, sampling, opt.threads)
          : deepbin::loadOrBuildGraspDatabase(opt.graspdb_cache, catalog, gripper, sampling, opt.threads, &origin);
  const double graspdb_s = seconds(t_db, Clock::now());
  const deepbin::GraspDatabaseSummary summary = deepbin::summarize(database);

  deepbin::PlannerConfig planner_config = opt.run.planner;
  if (opt.approach_distance_m >= 0.0) planner_config.check.approach_distance_m = opt.approach_distance_m;
  deepbin::CandidatePlanner planner(catalog, database, gripper, config.crate, planner_config);
  deepbin::PileSim sim(catalog, config, opt.run.gripper);

  PlannerTally tally;
  for (int e = 0; e < opt.piles; ++e) {
    const deepbin::PileState state = sim.reset(opt.seed, e);
    tally.timePlans(planner, state, opt.repeats);
    tally.countOutcomes(planner, state, planner_config.pushes);
  }
  nlohmann::json out = {
      {"benchmark", "planner"},
      {"catalog", opt.catalog_dir.empty() ? "builtin" : opt.catalog_dir},
      {"catalog_items", catalog.items.size()},
      {"piles", opt.piles},
      {"items_per_pile", config.items_per_episode},
      {"min_candidates", planner_config.min_candidates},
      {"max_axis_tilt_deg", planner_config.max_axis_tilt_rad * 180.0 / M_PI},
      {"approach_distance_m", std::isfinite(planner_config.check.approach_distance_m)
                                  ? nlohmann::json(planner_config.check.approach_distance_m)
                                  : nlohmann::json("full_sweep")},
      {"graspdb_build_s", graspdb_s},
      {"graspdb_rebuilt", origin.rebuilt},
      {"grasps_per_item", summary.grasps_per_item_mean},
      {"items_without_grasps", summary.items_without_grasps},
      {"fraction_fc_above_0_001", summary.fraction_fc_above_0_001},
      {"fraction_fc_above_0_002", summary.fraction_fc_above_0_002},
      {"fc90", summary.fc90},
      {"max_approach_tilt_deg", planner_config.max_approach_tilt_deg},
      {"pushes", planner_config.pushes},
  };
  tally.write(out, opt.piles);
  return out;
}

struct LearnerBenchOptions {
  int updates = 3000;          // timed gradient updates per block
  int repeats = 3;             // timed blocks per configuration (median, range)
  int selects = 3000;          // timed action choices
  int fill = 100000;           // synthetic transitions put into replay first
  int items = 10;              // items per synthetic state (next state: items - 1)
  int catalog_size = 96;
  std::uint64_t seed = 1;
  std::string features = "all";   // simple | complete | stack | pile | both (simple, complete) | all
  bool adam = true;               // also time Adam updates
};

// Floating-point operations of one DQN update (MLP h1-h2-1, SGD or Adam), counting each
// multiply-add the model's code performs as 2 flops (a lone multiply, e.g. w3 * dq, as 2 as
// well) and nothing else: no bias adds, ReLUs, the target max, the loss, or the optimizer's
// per-parameter step (SGD folds it into the gradient products; Adam's dense pass over all
// parameters is memory-bound and not counted). The first layer is counted as evaluated,
// sparse: nnz(state) columns per distinct state, action_dim columns per sample.
//   online forward    B (nnz h1 + a h1 + h1 h2 + h2)
//   target forward    B nnz' h1 + B C (a h1 + h1 h2 + h2)        (C candidates per next state)
//   backward          B (h2 [D2] + h1 h2 [D1] + h2 [g w3] + h2 h1 [g W2] + a h1 [g W1 action]
//                        + nnz h1 [g W1 state])
// with B the batch, a the action block, nnz / nnz' the non-zeros of a state / next state.
double flopsPerUpdate(int batch, int h1, int h2, int action_dim, int nnz_state, int nnz_next, int candidates) {
  const double b = batch, a = action_dim;
  const double forward = b * (nnz_state * h1 + a * h1 + static_cast<double>(h1) * h2 + h2);
  const double target = b * nnz_next * h1 + b * candidates * (a * h1 + static_cast<double>(h1) * h2 + h2);
  const double backward = b * (h2 + static_cast<double>(h1) * h2 + h2 + static_cast<double>(h2) * h1 + a * h1 +
                               static_cast<double>(nnz_state) * h1);
  return 2.0 * (forward + target + backward);
}


// FNV-1a-64 of a float vector's bytes, as hex: equal figures from two builds mean bit-identical training.
std::string fnv1aHex(const Eigen::VectorXf& v) {
  std::uint64_t h = 1469598103934665603ull;
  const auto* bytes = reinterpret_cast<const unsigned char*>(v.data());
  for (std::size_t i = 0; i < sizeof(float) * static_cast<std::size_t>(v.size()); ++i) {
    h ^= bytes[i];
    h *= 1099511628211ull;
  }
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
  return text;
}

// Synthetic pile: `items` distinct catalog ids at random poses in a 0.3 m crate.
deepbin::PileState syntheticPile(std::mt19937_64& rng, int catalog_size, int items) {
  std::uniform_real_distribution<double> xy(-0.15, 0.15), z(0.02, 0.3), unit(-1.0, 1.0);
  std::vector<int> ids(catalog_size);
  for (int i = 0; i < catalog_size; ++i) ids[i] = i;
  std::shuffle(ids.begin(), ids.end(), rng);
  deepbin::PileState state;
  for (int i = 0; i < items; ++i) {
    deepbin::ItemPose pose;
    pose.item_id = ids[i];
    pose.position_m = Eigen::Vector3d(xy(rng), xy(rng), z(rng));
    pose.orientation = Eigen::Quaterniond(Eigen::Vector4d(unit(rng), unit(rng), unit(rng), unit(rng)).normalized());
    state.items.push_back(pose);
  }
  return state;
}

std::vector<deepbin::ActionFeatures> syntheticCandidates(std::mt19937_64& rng, const deepbin::PileState& state) {
  std::uniform_real_distribution<double> xy(-0.15, 0.15), unit(0.0, 1.0);
  std::vector<deepbin::ActionFeatures> out;
  for (const deepbin::ItemPose& p : state.items) {
    deepbin::ActionFeatures a;
    a.item_id = p.item_id;
    a.x_m = xy(rng);
    a.y_m = xy(rng);
    a.theta_rad = 3.0 * unit(rng);
    a.depth_m = 0.04 * unit(rng);
    a.p_grasp = unit(rng);
    // Every third a push for phi_pile (fields the other feature kinds do not read, drawn from
    // nothing new, so their figures and checksums are those of before).
    if (out.size() % 3 == 2) {
      a.push = true;
      a.push_dx = std::cos(a.theta_rad);
      a.push_dy = std::sin(a.theta_rad);
      a.push_length_m = 0.05;
    } else {
      a.tilt_rad = 0.5 * a.p_grasp;
      a.opening_m = 0.02 + a.depth_m;
    }
    out.push_back(a);
  }
  return out;
}

double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// The pool of synthetic transitions every agent's replay is filled from.
std::vector<deepbin::Transition> syntheticTransitions(std::mt19937_64& rng, const LearnerBenchOptions& opt) {
  std::vector<deepbin::Transition> pool;
  for (int i = 0; i < 2000; ++i) {
    deepbin::Transition t;
    t.state = syntheticPile(rng, opt.catalog_size, opt.items);
    const auto candidates = syntheticCandidates(rng, t.state);
    t.action = candidates[i % candidates.size()];
    t.next_state = t.state;
    t.next_state.items.erase(t.next_state.items.begin() + static_cast<long>(i % candidates.size()));
    t.next_candidates = syntheticCandidates(rng, t.next_state);
    t.reward = (i % 5 == 0) ? -1.0 : 1.0;
    t.done = t.next_state.items.empty();
    pool.push_back(std::move(t));
  }
  return pool;
}

/// Updates per CPU second (and per wall second) of `agent` in `repeats` blocks of `updates`
/// updates after a warm-up; one update as training does it: learn_every new transitions into
/// replay (learning_starts is out of reach, so observe() only stores them), then the gradient
/// update. Others on the core slow a block down, never speed it up.
void timeUpdates(deepbin::DqnAgent& agent, int learn_every, const std::vector<deepbin::Transition>& pool,
                 const LearnerBenchOptions& opt, std::vector<double>& rates, std::vector<double>& wall_rates) {
  std::size_t next = static_cast<std::size_t>(opt.fill);
  auto update = [&]() {
    for (int k = 0; k < learn_every; ++k) agent.observe(pool[next++ % pool.size()]);
    agent.learnOnce();
  };
  for (int i = 0; i < 50; ++i) update();  // warm-up
  for (int r = 0; r < opt.repeats; ++r) {
    const auto t0 = Clock::now();
    const double cpu0 = threadCpuSeconds();
    for (int i = 0; i < opt.updates; ++i) update();
    rates.push_back(opt.updates / (threadCpuSeconds() - cpu0));
    wall_rates.push_back(opt.updates / seconds(t0, Clock::now()));
  }
}

/// What the SGD agent of a feature kind adds: sizes, the replay's memory and the time of one
/// action choice among `candidates`.
void addSgdFigures(deepbin::DqnAgent& agent, deepbin::FeatureKind features, const LearnerBenchOptions& opt,
                   const deepbin::PileState& state, const std::vector<deepbin::ActionFeatures>& candidates,
                   nlohmann::ordered_json& out) {
  const std::string kind = deepbin::toString(features);
  out["input_dim_" + kind] = agent.online().shape().inputDim();
  out["parameters_" + kind] = agent.online().parameterCount();
  out["replay_features_mb_allocated_" + kind] = static_cast<double>(agent.replayFeatures().bytesAllocated()) / 1e6;
  int sink = 0;
  const double cpu1 = threadCpuSeconds();
  for (int i = 0; i < opt.selects; ++i) sink += agent.selectAction(state, candidates, false);
  const double select_ms = 1e3 * (threadCpuSeconds() - cpu1) / opt.selects;  // CPU time
  out[features == deepbin::FeatureKind::Simple ? std::string("select_ms") : "select_ms_" + kind] = select_ms;
  if (sink < 0) out["sink"] = sink;
  if (features == deepbin::FeatureKind::Simple) {
    out["replay_bytes_per_transition"] = agent.replay().bytesPerTransition();
    out["replay_capacity"] = agent.replay().capacity();
    out["replay_mb_allocated"] = static_cast<double>(agent.replay().bytesAllocated()) / 1e6;
  }
}

bool learnerFeaturesWanted(const std::string& wanted, deepbin::FeatureKind features) {
  if (wanted == "both") return features == deepbin::FeatureKind::Stack || features == deepbin::FeatureKind::Pile;
  return wanted == "all" || deepbin::parseFeatureKind(wanted) == features;
}

nlohmann::ordered_json benchLearner(const LearnerBenchOptions& opt) {
  nlohmann::ordered_json out;
  out["benchmark"] = "learner";
  out["batch_size"] = deepbin::DqnConfig{}.batch_size;
  out["hidden"] = {deepbin::DqnConfig{}.hidden1, deepbin::DqnConfig{}.hidden2};
  out["items_per_state"] = opt.items;
  out["candidates_per_next_state"] = opt.items - 1;
  out["transitions_added_per_update"] = deepbin::DqnConfig{}.learn_every;  // timed with each update
  out["catalog_size"] = opt.catalog_size;
  std::mt19937_64 rng(opt.seed);
  const std::vector<deepbin::Transition> pool = syntheticTransitions(rng, opt);
  const deepbin::PileState select_state = syntheticPile(rng, opt.catalog_size, opt.items);
  const auto select_candidates = syntheticCandidates(rng, select_state);
  const deepbin::DqnConfig table1;
  for (const auto features : {deepbin::FeatureKind::Simple, deepbin::FeatureKind::Complete, deepbin::FeatureKind::Stack,
                               deepbin::FeatureKind::Pile, deepbin::FeatureKind::Local}) {
    if (!learnerFeaturesWanted(opt.features, features)) continue;
    for (const auto& [optimizer, prioritized] : {std::pair{deepbin::OptimizerKind::Sgd, false},
                                                  std::pair{deepbin::OptimizerKind::Adam, false},
                                                  std::pair{deepbin::OptimizerKind::Adam, true}}) {
      if (optimizer == deepbin::OptimizerKind::Adam && !opt.adam) continue;
      deepbin::DqnConfig config;  // Table 1
      config.optimizer.kind = optimizer;
      config.prioritized_replay = prioritized;  // what the sum-tree draws and priority updates cost
      config.learning_starts = 1 << 30;  // fill without learning; updates are called directly
      config.target_update_every = 1 << 30;
      deepbin::DqnAgent agent(config, features, deepbin::ModelKind::Mlp, opt.catalog_size, opt.seed);
      for (int i = 0; i < opt.fill; ++i) agent.observe(pool[static_cast<std::size_t>(i) % pool.size()]);
      std::vector<double> rates, wall_rates;
      timeUpdates(agent, config.learn_every, pool, opt, rates, wall_rates);
      const double rate = percentile(rates, 0.5);
      const std::string key = std::string(deepbin::toString(features)) + (optimizer == deepbin::OptimizerKind::Sgd ? "" : "_adam") +
                              (prioritized ? "_prioritized" : "");
      // Per CPU second of this thread (one core), and per wall second (lower when others share the core).
      out["updates_per_s_" + key] = rate;
      out["updates_per_s_range_" + key] = {*std::min_element(rates.begin(), rates.end()),
                                           *std::max_element(rates.begin(), rates.end())};
      out["updates_per_wall_s_" + key] = percentile(wall_rates, 0.5);
      // Every synthetic next state has items - 1 items and as many candidates, none is terminal.
      const double flops = flopsPerUpdate(table1.batch_size, table1.hidden1, table1.hidden2,
                                          agent.featureSpec().actionDim(), agent.featureSpec().nonZerosPerItem() * opt.items,
                                          agent.featureSpec().nonZerosPerItem() * (opt.items - 1), opt.items - 1);
      out["flops_per_update_" + key] = flops;
      out["gflops_per_s_" + key] = 1e-9 * flops * rate;
      // Same options and build inputs => same figure iff the training is bit-identical.
      out["parameters_fnv1a_" + key] = fnv1aHex(agent.online().parameters());
      if (optimizer == deepbin::OptimizerKind::Sgd) addSgdFigures(agent, features, opt, select_state, select_candidates, out);
    }
  }
  out["select_candidates"] = static_cast<int>(select_candidates.size());
  out["threads"] = 1;
  double load[1] = {0.0};
  if (getloadavg(load, 1) == 1) out["load_average_1min"] = load[0];
  return out;
}

}  // namespace

// `deepbin_bench render`: snapshot_ms = render + PNG write of one 640x480 snapshot of a
// 10-item pile (median over --repeats); dropped_fraction = removals the SnapshotRecorder
// dropped while an in-process simulation fed it at full speed (oracle removals, no waiting).
struct RenderBenchOptions {
  std::string catalog_dir;
  int repeats = 50;
  int episodes = 5;
  int items = 10;
  std::uint64_t seed = 1;
  std::size_t queue = 16;
  std::string view = "oblique";
};

nlohmann::json benchRender(const RenderBenchOptions& opt) {
  const deepbin::RunConfig run;  // the defaults
  deepbin::Catalog catalog = deepbin::loadRunCatalog(opt.catalog_dir, run);  // as deepbin_sim and deepbin_render do
  deepbin::SimConfig config = run.sim;
  config.items_per_episode = opt.items;
  deepbin::PileSim sim(catalog, config, run.gripper);
  const deepbin::PileState pile = sim.reset(opt.seed, 0);
  const auto view = deepbin::render::cameraViewFromString(opt.view);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("deepbin_bench_render_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);

  deepbin::render::PileRenderer renderer(catalog, config.crate, run.gripper);
  deepbin::render::SnapshotMarks marks;
  marks.target_item_id = pile.items.empty() ? -1 : pile.items.front().item_id;
  std::vector<double> render_ms, png_ms, snapshot_ms;
  for (int i = 0; i < opt.repeats + 3; ++i) {  // 3 warm-up frames
    const auto t0 = Clock::now();
    const deepbin::render::Image image = renderer.render(pile, marks, view);
    const auto t1 = Clock::now();
    deepbin::render::writePng(dir / "bench.png", image);
    const auto t2 = Clock::now();
    if (i < 3) continue;
    render_ms.push_back(1e3 * seconds(t0, t1));
    png_ms.push_back(1e3 * seconds(t1, t2));
    snapshot_ms.push_back(1e3 * seconds(t0, t2));
  }

  // Full-speed run: the simulation never waits for the renderer.
  deepbin::render::RecorderOptions rec_options;
  rec_options.out_dir = dir / "snapshots";
  rec_options.queue_capacity = opt.queue;
  rec_options.view = view;
  std::int64_t steps = 0;
  double sim_s = 0.0;
  deepbin::render::RecorderStats stats;
  {
    deepbin::render::SnapshotRecorder recorder(catalog, config.crate, run.gripper, rec_options);
    std::mt19937_64 choice_rng(opt.seed);
    const auto t_run = Clock::now();
    for (int e = 0; e < opt.episodes; ++e) {
      recorder.onPileState(0, sim.reset(opt.seed, e + 1));
      while (!sim.done()) {
        const deepbin::PileState before = sim.state();
        deepbin::GraspAction action;
        action.kind = deepbin::GraspAction::Kind::OracleRemove;
        action.item_id = before.items[std::uniform_int_distribution<std::size_t>(0, before.items.size() - 1)(choice_rng)].item_id;
        recorder.onAction(0, before.episode_id, before.step_index, action);
        const deepbin::StepResult result = sim.step(action);
        recorder.onStepResult(0, before.episode_id, before.step_index, result);
        if (!result.done) recorder.onPileState(0, sim.state());
        ++steps;
      }
    }
    sim_s = seconds(t_run, Clock::now());
    recorder.finish();
    stats = recorder.stats();
  }
  std::filesystem::remove_all(dir);
  nlohmann::json out;
  out["benchmark"] = "render";
  out["gl_renderer"] = renderer.renderer().rendererName();
  out["image_size"] = {renderer.renderer().width(), renderer.renderer().height()};
  out["view"] = opt.view;
  out["pile_items"] = pile.items.size();
  out["repeats"] = opt.repeats;
  out["snapshot_ms"] = percentile(snapshot_ms, 0.5);
  out["snapshot_ms_p90"] = percentile(snapshot_ms, 0.9);
  out["render_ms"] = percentile(render_ms, 0.5);
  out["png_ms"] = percentile(png_ms, 0.5);
  out["full_speed_run"] = {{"episodes", opt.episodes}, {"steps", steps}, {"sim_steps_per_s", steps / std::max(sim_s, 1e-9)},
                           {"queue_capacity", opt.queue}, {"removals_seen", stats.removals_seen},
                           {"removals_rendered", stats.removals_rendered}, {"removals_dropped", stats.removals_dropped}};
  out["dropped_fraction"] = stats.removals_seen > 0 ? static_cast<double>(stats.removals_dropped) / stats.removals_seen : 0.0;
  return out;
}

struct EpisodesBenchOptions {
  std::string catalog_dir;
  std::vector<std::string> policies = deepbin::paperOrderedPolicies();
  int episodes = 100;
  std::uint64_t seed = 1;
  int threads = 0;
  std::string graspdb_cache;   // empty: build the database in memory
  std::string config_path;
  std::string checkpoint;      // the dqn policy's
  std::string episodes_out;    // non-empty: write each policy's episodes as <dir>/<policy>.csv
  deepbin::RunConfig run;
};

// In-process episodes (no LCM) of each policy on the same seeds: returns, why episodes end,
// candidates per step, and Welch's and the paired t-test between neighbours in the seed
// paper's order and between dqn and every other policy. Episode i of every policy starts
// from the same pile, so the paired test is exact here.
/// One policy's figures over its episodes (the summary `s` of their records, `wall` seconds).
nlohmann::json policyFigures(const std::vector<deepbin::RolloutEpisode>& eps, const deepbin::EvaluationSummary& s,
                             double wall) {
  std::map<std::string, int> ends;
  double candidates = 0, plans = 0, items_left = 0, items_left_ungraspable = 0, items_left_blocked = 0;
  std::vector<double> first_candidates;
  for (const auto& e : eps) {
    items_left += e.items_left;
    items_left_ungraspable += e.items_left_without_grasp_pose;
    items_left_blocked += e.items_left_blocked_by_crate;
    ends[deepbin::toString(e.record.termination)]++;
    for (int c : e.candidates_per_step) candidates += c, plans += 1;
    if (!e.candidates_per_step.empty()) first_candidates.push_back(e.candidates_per_step.front());
  }
  double first_mean = 0;
  for (double c : first_candidates) first_mean += c / std::max<std::size_t>(1, first_candidates.size());
  const double n = static_cast<double>(std::max<std::size_t>(1, eps.size()));
  return {{"mean_return", s.mean_return},
          {"ci95", s.ci95},
          {"sd_return", s.sd_return},
          {"removed_per_episode", s.removed_per_episode},
          {"extraneous_per_episode", s.extraneous_per_episode},
          {"fell_out_per_episode", s.fell_out_per_episode},
          {"attempts_per_episode", s.grasp_attempts_per_episode},
          {"mean_clearance", s.mean_clearance},
          {"ci95_clearance", s.ci95_clearance},
          {"sd_clearance", s.sd_clearance},
          {"cleared_fraction", s.cleared_fraction},
          {"grasp_success_rate", s.grasp_success_rate},
          {"action_efficiency", s.action_efficiency},
          {"actions_per_episode", s.actions_per_episode},
          {"pushes_per_episode", s.pushes_per_episode},
          {"robot_time_s", s.robot_time_s},
          {"picks_per_hour", s.picks_per_hour},
          {"candidates_per_step", plans > 0 ? candidates / plans : 0.0},
          {"candidates_first_step", first_mean},
          {"terminations", ends},
          // What the episodes left in the crate, and of it what no gripper pose in the approach
          // cone can grasp at all (items lying on their graspable sides).
          {"items_left_per_episode", items_left / n},
          {"items_left_without_grasp_pose_per_episode", items_left_ungraspable / n},
          {"items_left_blocked_by_crate_per_episode", items_left_blocked / n},
          {"attempts_per_s", s.grasp_attempts / std::max(wall, 1e-9)},
          {"wall_s", wall}};
}

/// The paper's ordering (and dqn against every other policy run) as one-sided p-values into
/// out["p_better"] / ["p_better_paired"], H1: the first policy of "a>b" has the larger mean
/// return; null where the test is undefined (both samples constant, or every paired
/// difference the same).
void addOrderingTests(const std::map<std::string, std::vector<double>>& returns, nlohmann::json& out) {
  auto compare = [&](const std::string& better, const std::string& worse) {
    const auto a = returns.find(better), b = returns.find(worse);
    if (a == returns.end() || b == returns.end() || a->second.size() < 2) return;
    const std::string key = better + ">" + worse;
    try {
      out["p_better"][key] = deepbin::welchTTest(a->second, b->second).p_greater;
    } catch (const std::exception&) {
      out["p_better"][key] = nullptr;
    }
    try {
      out["p_better_paired"][key] = deepbin::pairedTTest(a->second, b->second).p_greater;
    } catch (const std::exception&) {
      out["p_better_paired"][key] = nullptr;
    }
  };
  const std::vector<std::string> order = deepbin::paperOrderedPolicies();
  for (std::size_t i = 0; i + 1 < order.size(); ++i) compare(order[i + 1], order[i]);
  if (returns.count("dqn")) {
    for (const std::string& other : order) compare("dqn", other);
  }
}

nlohmann::json benchEpisodes(const EpisodesBenchOptions& opt) {
  deepbin::Catalog catalog = deepbin::loadRunCatalog(opt.catalog_dir, opt.run);
  if (!opt.checkpoint.empty()) {
    // Fail before any episode runs: missing, damaged, or trained for another catalog.
    deepbin::DqnAgent::loadCheckpoint(opt.checkpoint, static_cast<int>(catalog.items.size()));
  }
  deepbin::GraspDatabaseOrigin origin{true, "no cache file given"};
  const deepbin::GraspDatabase database =
      opt.graspdb_cache.empty()
          ? deepbin::buildGraspDatabase(catalog, opt.run.gripper, opt.run.grasps, opt.threads)
          : deepbin::loadOrBuildGraspDatabase(opt.graspdb_cache, catalog, opt.run.gripper, opt.run.grasps, opt.threads,
                                              &origin);
  deepbin::RolloutSetup setup;
  setup.catalog = &catalog;
  setup.database = &database;
  setup.sim = opt.run.sim;
  setup.gripper = opt.run.gripper;
  setup.planner = opt.run.planner;
  setup.time_model = opt.run.metrics;
  nlohmann::json out;
  out["benchmark"] = "episodes";
  out["catalog"] = opt.catalog_dir.empty() ? "builtin" : opt.catalog_dir;
  out["episodes"] = opt.episodes;
  out["items_per_episode"] = opt.run.sim.items_per_episode;
  // The cycles behind robot_time_s and picks_per_hour ([metrics] of the config).
  out["robot_time_model"] = {{"successful_grasp_s", setup.time_model.successfulGrasp_s()},
                             {"failed_grasp_s", setup.time_model.failedGrasp_s()},
                             {"push_s", setup.time_model.pushCycle_s()},
                             {"no_candidate_s", setup.time_model.sense_plan_s}};
  std::map<std::string, std::vector<double>> returns;
  for (const std::string& name : opt.policies) {
    const deepbin::RolloutPolicy policy = deepbin::parseRolloutPolicy(name, name == "dqn" ? opt.checkpoint : "");
    const auto t0 = Clock::now();
    const std::vector<deepbin::RolloutEpisode> eps =
        deepbin::runEpisodes(setup, policy, opt.seed, 1, opt.episodes, opt.threads);
    const double wall = seconds(t0, Clock::now());
    std::vector<deepbin::EpisodeRecord> records;
    for (const auto& e : eps) {
      records.push_back(e.record);
      returns[name].push_back(e.record.discounted_return);
    }
    const deepbin::EvaluationSummary s = deepbin::summarize(records, wall);
    if (!opt.episodes_out.empty()) {
      std::filesystem::create_directories(opt.episodes_out);
      deepbin::writeEpisodesCsv(std::filesystem::path(opt.episodes_out) / (name + ".csv"), records);
    }
    out["policies"][name] = policyFigures(eps, s, wall);
  }
  addOrderingTests(returns, out);
  if (returns.count("dqn")) out["checkpoint"] = opt.checkpoint;
  return out;
}

/// The command line: each subcommand's options, which one was given and which options were.
struct BenchCommandLine {
  bool verbose = false;
  PhysicsOptions physics;
  PlannerBenchOptions planner;
  LearnerBenchOptions learner;
  RenderBenchOptions render;
  EpisodesBenchOptions episodes;
  // The subcommand given.
  bool physics_parsed = false, planner_parsed = false, learner_parsed = false, render_parsed = false,
       episodes_parsed = false;
  // Given on the command line (they override the config file).
  bool physics_items_given = false, physics_scale_given = false, physics_step_given = false,
       physics_drop_height_given = false, planner_items_given = false, planner_min_candidates_given = false;
};

/// The options of `physics` into `app`: its subcommand.
CLI::App* addPhysicsCommand(CLI::App& app, PhysicsOptions& physics) {
  CLI::App* physics_cmd = app.add_subcommand("physics", "pile resets and removals on a catalog");
  physics_cmd->add_option("--catalog", physics.catalog_dir, "folder of meshes (default: built-in catalog)");
  physics_cmd->add_option("--episodes", physics.episodes, "episodes to run")->check(CLI::Range(1, 100000));
  physics_cmd->add_option("--seed", physics.seed, "seed");
  physics_cmd->add_option("--items", physics.items, "items per pile")->check(CLI::Range(1, 64));
  physics_cmd->add_option("--scale", physics.scale, "mesh units to metres when no URDF gives it");
  physics_cmd->add_option("--step-s", physics.step_s, "physics step [s] (default: SimConfig's)");
  physics_cmd->add_option("--drop-height", physics.drop_height_m, "drop height above the floor [m]");
  physics_cmd->add_option("--config", physics.config_path, "run config file (TOML; default: every default); the "
                          "options above override it when given");
  return physics_cmd;
}

/// The options of `planner` into `app`: its subcommand.
CLI::App* addPlannerCommand(CLI::App& app, PlannerBenchOptions& planner) {
  CLI::App* planner_cmd = app.add_subcommand("planner", "grasp database build and candidate search on reset piles");
  planner_cmd->add_option("--catalog", planner.catalog_dir, "folder of meshes (default: built-in catalog)");
  planner_cmd->add_option("--piles", planner.piles, "piles (PileSim::reset) to plan for")->check(CLI::Range(1, 100000));
  planner_cmd->add_option("--repeats", planner.repeats, "timed heuristic plans per pile")->check(CLI::Range(1, 10000));
  planner_cmd->add_option("--seed", planner.seed, "seed of the piles");
  planner_cmd->add_option("--items", planner.items, "items per pile")->check(CLI::Range(1, 64));
  planner_cmd->add_option("--threads", planner.threads, "grasp database build threads (0: all cores)")
      ->check(CLI::NonNegativeNumber);
  planner_cmd->add_option("--graspdb-cache", planner.graspdb_cache, "reuse/write this cache (default: build in memory)");
  planner_cmd->add_option("--min-candidates", planner.min_candidates, "heuristic's minimum number of candidates")
      ->check(CLI::Range(0, 64));
  planner_cmd->add_option("--approach-distance", planner.approach_distance_m,
                          "approach sweep length above the grasp [m], Dex-Net-like (default: full sweep from above the rim)")
      ->check(CLI::NonNegativeNumber);
  planner_cmd->add_option("--config", planner.config_path, "run config file (TOML; default: every default); "
                          "--items and --min-candidates override it when given");
  return planner_cmd;
}

/// The options of `learner` into `app`: its subcommand.
CLI::App* addLearnerCommand(CLI::App& app, LearnerBenchOptions& learner) {
  CLI::App* learner_cmd = app.add_subcommand("learner", "DQN update rate, action choice time, replay size (one core)");
  learner_cmd->add_option("--updates", learner.updates, "timed updates per block")->check(CLI::Range(1, 10000000));
  learner_cmd->add_option("--repeats", learner.repeats, "timed blocks per configuration (median and range reported)")
      ->check(CLI::Range(1, 10000));
  learner_cmd->add_option("--selects", learner.selects, "timed action choices")->check(CLI::Range(1, 10000000));
  learner_cmd->add_option("--fill", learner.fill, "synthetic transitions added to replay first")->check(CLI::Range(1, 100000000));
  learner_cmd->add_option("--items", learner.items, "items per synthetic state")->check(CLI::Range(2, 10));
  learner_cmd->add_option("--seed", learner.seed, "seed");
  learner_cmd->add_option("--features", learner.features, "simple, complete, stack, pile, local, both (stack and pile) or all")
      ->check(CLI::IsMember({"simple", "complete", "stack", "pile", "local", "both", "all"}));
  learner_cmd->add_flag("!--no-adam", learner.adam, "skip the Adam timings");
  return learner_cmd;
}

/// The options of `render` into `app`: its subcommand.
CLI::App* addRenderCommand(CLI::App& app, RenderBenchOptions& render) {
  CLI::App* render_cmd = app.add_subcommand("render", "snapshot render + PNG time, frames dropped at full simulation speed");
  render_cmd->add_option("--catalog", render.catalog_dir, "folder of meshes (default: built-in catalog)");
  render_cmd->add_option("--repeats", render.repeats, "timed snapshots")->check(CLI::Range(1, 100000));
  render_cmd->add_option("--episodes", render.episodes, "episodes of the full-speed run")->check(CLI::Range(1, 100000));
  render_cmd->add_option("--items", render.items, "items per pile")->check(CLI::Range(1, 64));
  render_cmd->add_option("--seed", render.seed, "seed of the piles");
  render_cmd->add_option("--queue", render.queue, "the recorder's queue capacity (removals)")->check(CLI::Range(1, 100000));
  render_cmd->add_option("--view", render.view, "camera")->check(CLI::IsMember({"oblique", "top"}));
  return render_cmd;
}

/// The options of `episodes` into `app`: its subcommand.
CLI::App* addEpisodesCommand(CLI::App& app, EpisodesBenchOptions& episodes) {
  CLI::App* episodes_cmd = app.add_subcommand("episodes", "baseline/oracle policies' returns from in-process episodes (no LCM)");
  episodes_cmd->add_option("--catalog", episodes.catalog_dir, "folder of meshes (default: built-in catalog)");
  episodes_cmd->add_option("--policies", episodes.policies, "policies to run (default: all five of seed §3.5)");
  episodes_cmd->add_option("--episodes", episodes.episodes, "episodes per policy")->check(CLI::Range(2, 1000000));
  episodes_cmd->add_option("--seed", episodes.seed, "seed of the episodes");
  episodes_cmd->add_option("--threads", episodes.threads, "threads (0: all cores)")->check(CLI::NonNegativeNumber);
  episodes_cmd->add_option("--graspdb-cache", episodes.graspdb_cache, "reuse/write this grasp database cache");
  episodes_cmd->add_option("--config", episodes.config_path, "run config file (TOML; default: every default)");
  episodes_cmd->add_option("--checkpoint", episodes.checkpoint,
                           "DQN checkpoint: adds the dqn policy (greedy over its q, as eval --policy dqn)");
  episodes_cmd->add_option("--episodes-out", episodes.episodes_out,
                           "folder for each policy's episodes as <policy>.csv (episodes.csv's columns)");
  return episodes_cmd;
}

/// The command line into `cmd`; an exit code when the process must stop (--help, bad input).
std::optional<int> parseCommandLine(int argc, char** argv, BenchCommandLine& cmd) {
  CLI::App app{"deepbin benchmarks: each prints one JSON object"};
  app.require_subcommand(1);
  CLI::App* physics_cmd = addPhysicsCommand(app, cmd.physics);
  app.add_flag("-v,--verbose", cmd.verbose, "log at debug level (drops, items lost, ...)");
  CLI::App* planner_cmd = addPlannerCommand(app, cmd.planner);
  CLI::App* learner_cmd = addLearnerCommand(app, cmd.learner);
  CLI::App* render_cmd = addRenderCommand(app, cmd.render);
  CLI::App* episodes_cmd = addEpisodesCommand(app, cmd.episodes);
  CLI11_PARSE(app, argc, argv);
  cmd.physics_parsed = physics_cmd->parsed();
  cmd.planner_parsed = planner_cmd->parsed();
  cmd.learner_parsed = learner_cmd->parsed();
  cmd.render_parsed = render_cmd->parsed();
  cmd.episodes_parsed = episodes_cmd->parsed();
  cmd.physics_items_given = physics_cmd->count("--items") > 0;
  cmd.physics_scale_given = physics_cmd->count("--scale") > 0;
  cmd.physics_step_given = physics_cmd->count("--step-s") > 0;
  cmd.physics_drop_height_given = physics_cmd->count("--drop-height") > 0;
  cmd.planner_items_given = planner_cmd->count("--items") > 0;
  cmd.planner_min_candidates_given = planner_cmd->count("--min-candidates") > 0;
  return std::nullopt;
}

/// The config file, then the options given on the command line, into the given subcommand's
/// options; throws (file:line:column) when bad.
void applyConfig(BenchCommandLine& cmd) {
  PhysicsOptions& physics = cmd.physics;
  PlannerBenchOptions& planner = cmd.planner;
  EpisodesBenchOptions& episodes = cmd.episodes;
  if (cmd.physics_parsed) {
    physics.run = deepbin::loadRunConfigOrDefaults(physics.config_path);
    if (cmd.physics_items_given) physics.run.sim.items_per_episode = physics.items;
    if (cmd.physics_scale_given) physics.run.catalog.scale = physics.scale;
    if (cmd.physics_step_given && physics.step_s > 0) physics.run.sim.step_s = physics.step_s;
    if (cmd.physics_drop_height_given && physics.drop_height_m > 0) {
      physics.run.sim.drop_height_m = physics.drop_height_m;
    }
    physics.run.sim.validate();
  }
  if (cmd.episodes_parsed) {
    episodes.run = deepbin::loadRunConfigOrDefaults(episodes.config_path);
    const bool has_dqn =
        std::find(episodes.policies.begin(), episodes.policies.end(), "dqn") != episodes.policies.end();
    if (!episodes.checkpoint.empty() && !has_dqn) episodes.policies.push_back("dqn");
    for (const auto& name : episodes.policies) {
      deepbin::parseRolloutPolicy(name, name == "dqn" ? episodes.checkpoint : "");
    }
  }
  if (cmd.planner_parsed) {
    planner.run = deepbin::loadRunConfigOrDefaults(planner.config_path);
    if (cmd.planner_items_given) planner.run.sim.items_per_episode = planner.items;
    if (cmd.planner_min_candidates_given) planner.run.planner.min_candidates = planner.min_candidates;
    planner.run.sim.validate();
    planner.run.planner.validate();
  }
}

/// Runs the given benchmark and prints its JSON object.
void runBenchmark(const BenchCommandLine& cmd) {
  if (cmd.physics_parsed) std::cout << benchPhysics(cmd.physics).dump(2) << std::endl;
  if (cmd.planner_parsed) std::cout << benchPlanner(cmd.planner).dump(2) << std::endl;
  if (cmd.learner_parsed) std::cout << benchLearner(cmd.learner).dump(2) << std::endl;
  if (cmd.render_parsed) std::cout << benchRender(cmd.render).dump(2) << std::endl;
  if (cmd.episodes_parsed) std::cout << benchEpisodes(cmd.episodes).dump(2) << std::endl;
}

int main(int argc, char** argv) {
  BenchCommandLine cmd;
  if (const std::optional<int> exit_code = parseCommandLine(argc, argv, cmd)) return *exit_code;
  spdlog::set_level(cmd.verbose ? spdlog::level::debug : spdlog::level::warn);
  // Config file, then the options given on the command line; a bad file: its error and exit code 2.
  try {
    applyConfig(cmd);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_bench: " << e.what() << std::endl;
    return 2;
  }
  try {
    runBenchmark(cmd);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_bench: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
