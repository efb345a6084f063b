// Tests of the run config file: the example file loads to the defaults, dump -> load gives
// back every field exactly, and every kind of bad file gives an error naming file:line:column,
// key and value.
#include "config/run_config.hpp"

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <set>
#include <sstream>

namespace deepbin {
namespace {

namespace fs = std::filesystem;

fs::path defaultTomlPath() { return fs::path(DEEPBIN_SOURCE_DIR) / "configs" / "default.toml"; }

std::string errorOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const ConfigError& error) {
    return error.what();
  }
  return "(no ConfigError thrown)";
}
std::string parseError(const std::string& text) {
  return errorOf([&] { parseRunConfig(text, "run.toml"); });
}

/// Every field of every struct compared (so that a key read into or written from the wrong
/// field cannot hide behind a symmetric mistake).
void expectSame(const RunConfig& a, const RunConfig& b) {
#define SAME(field) EXPECT_EQ(a.field, b.field) << #field
  SAME(sim.crate.inner_size_m); SAME(sim.crate.wall_m);
  SAME(sim.items_per_episode); SAME(sim.drop_height_m); SAME(sim.drop_jitter_m); SAME(sim.friction_min);
  SAME(sim.friction_max); SAME(sim.drop_euler_angles); SAME(sim.settle_quaternion_component_tolerance); SAME(sim.step_s); SAME(sim.solver_iterations); SAME(sim.erp); SAME(sim.cfm);
  SAME(sim.max_correcting_velocity_m_s); SAME(sim.surface_layer_m); SAME(sim.max_contacts_per_pair);
  SAME(sim.gravity_m_s2); SAME(sim.linear_damping); SAME(sim.angular_damping); SAME(sim.settle_interval_s);
  SAME(sim.settle_position_tolerance_m); SAME(sim.settle_angle_tolerance_rad); SAME(sim.settle_min_s);
  SAME(sim.settle_cap_s); SAME(sim.lift_speed_m_s); SAME(sim.lift_height_m); SAME(sim.stuck_penetration_m);
  SAME(sim.push_speed_m_s); SAME(sim.push_stop_penetration_m); SAME(sim.gone_z_min_m); SAME(sim.gone_z_max_m); SAME(sim.reward_removed); SAME(sim.reward_fell_out);
  SAME(sim.max_actions_without_removal); SAME(sim.max_steps); SAME(sim.gamma); SAME(sim.explosion_speed_m_s);
  SAME(gripper.max_opening_m); SAME(gripper.finger_width_m); SAME(gripper.finger_length_m);
  SAME(gripper.finger_thickness_m); SAME(gripper.palm_width_m); SAME(gripper.palm_depth_m);
  SAME(gripper.palm_height_m); SAME(gripper.wrist_diameter_m); SAME(gripper.wrist_length_m);
  SAME(grasps.quality.friction_coefficient); SAME(grasps.quality.cone_facets); SAME(grasps.quality.soft_contact_radius_m);
  SAME(grasps.max_grasps_per_item); SAME(grasps.max_contact_draws_per_item); SAME(grasps.min_width_m);
  SAME(grasps.duplicate_distance_m); SAME(grasps.duplicate_axis_weight_m_per_rad); SAME(grasps.min_ferrari_canny);
  SAME(grasps.seed);
  SAME(planner.max_axis_tilt_rad); SAME(planner.min_candidates); SAME(planner.fully_searched_items);
  SAME(planner.sampled_ranks); SAME(planner.unlikely_rounds); SAME(planner.seed_salt);
  SAME(planner.max_approach_tilt_deg); SAME(planner.approach_tilt_levels); SAME(planner.pushes);
  SAME(planner.push_items); SAME(planner.pushes_per_item); SAME(planner.push_compass_directions);
  SAME(planner.push_length_m); SAME(planner.push_gap_m); SAME(planner.push_height_fraction);
  SAME(planner.push_max_height_fraction); SAME(planner.push_descent_clearance_m);
  SAME(planner.check.mode); SAME(planner.check.fingertip_below_center_m); SAME(planner.check.approach_clearance_m);
  SAME(planner.check.approach_distance_m); SAME(planner.check.pregrasp_clearance_m);
  SAME(planner.check.retry_fully_open); SAME(planner.check.check_crate);
  SAME(catalog.scale); SAME(catalog.density_kg_m3); SAME(catalog.max_triangles); SAME(catalog.allow_non_manifold);
  SAME(catalog.mass_from); SAME(catalog.min_plausible_density_kg_m3); SAME(catalog.max_plausible_density_kg_m3);
  SAME(learner.dqn.batch_size); SAME(learner.dqn.replay_capacity); SAME(learner.dqn.target_update_every);
  SAME(learner.dqn.learn_every); SAME(learner.dqn.learning_starts); SAME(learner.dqn.learning_rate_start);
  SAME(learner.dqn.learning_rate_end); SAME(learner.dqn.lr_decay_steps); SAME(learner.dqn.epsilon_start);
  SAME(learner.dqn.epsilon_end); SAME(learner.dqn.epsilon_decay_steps); SAME(learner.dqn.loss);
  SAME(learner.dqn.optimizer.kind); SAME(learner.dqn.huber_delta); SAME(learner.dqn.double_dqn);
  SAME(learner.dqn.hidden1); SAME(learner.dqn.hidden2); SAME(learner.dqn.feature_length_unit_m);
  SAME(learner.dqn.prioritized_replay); SAME(learner.dqn.priority_alpha); SAME(learner.dqn.priority_beta_start);
  SAME(learner.dqn.priority_beta_end); SAME(learner.dqn.priority_beta_steps); SAME(learner.dqn.priority_epsilon);
  SAME(learner.dqn.tied_slot_init); SAME(learner.dqn.ensemble_size); SAME(learner.dqn.behaviour);
  SAME(learner.dqn.bootstrap); SAME(learner.dqn.uncertainty_penalty);
  SAME(learner.running_average_episodes);
  SAME(metrics.sense_plan_s); SAME(metrics.approach_s); SAME(metrics.close_s); SAME(metrics.lift_s);
  SAME(metrics.place_s); SAME(metrics.return_s); SAME(metrics.push_s); SAME(metrics.retreat_s);
#undef SAME
}
constexpr int kFieldCount = 2 + 35 + 9 + 3 + 7 + 17 + 7 + 7 + 30 + 8;  // sim 35, planner 17, check 7, catalog 7, learner 30

/// Every field moved off its default to another valid value (awkward decimals on purpose).
RunConfig everyFieldChanged() {
  RunConfig c;
  SimConfig& s = c.sim;
  s.crate.inner_size_m = 0.17; s.crate.wall_m = 0.0031;
  s.items_per_episode = 7; s.drop_height_m = 0.23; s.drop_jitter_m = 0.0199; s.friction_min = 0.35;
  s.friction_max = 0.65; s.step_s = 0.0015; s.solver_iterations = 77; s.erp = 0.3; s.cfm = 3.3e-6;
  s.max_correcting_velocity_m_s = 0.41; s.surface_layer_m = 0.00071; s.max_contacts_per_pair = 5;
  s.gravity_m_s2 = 9.80665; s.linear_damping = 0.0007; s.angular_damping = 0.0021; s.settle_interval_s = 0.03;
  s.settle_position_tolerance_m = 0.0033; s.settle_angle_tolerance_rad = 0.1 / 3.0; s.settle_min_s = 0.07;
  s.settle_cap_s = 2.5; s.lift_speed_m_s = 0.45; s.lift_height_m = 0.29; s.stuck_penetration_m = 0.0045;
  s.push_speed_m_s = 0.07; s.push_stop_penetration_m = 0.0041; s.drop_euler_angles = true; s.settle_quaternion_component_tolerance = 0.09;
  s.gone_z_min_m = -0.12; s.gone_z_max_m = 0.27; s.reward_removed = 2.0; s.reward_fell_out = -7.5;
  s.max_actions_without_removal = 12; s.max_steps = 80; s.gamma = 0.95; s.explosion_speed_m_s = 25.0;
  ParallelJawGripper& g = c.gripper;
  g.max_opening_m = 0.06; g.finger_width_m = 0.013; g.finger_length_m = 0.025; g.finger_thickness_m = 0.007;
  g.palm_width_m = 0.08; g.palm_depth_m = 0.021; g.palm_height_m = 0.016;
  g.wrist_diameter_m = 0.035; g.wrist_length_m = 0.12;
  GraspSamplingParams& p = c.grasps;
  p.quality.friction_coefficient = 0.55; p.quality.cone_facets = 12; p.quality.soft_contact_radius_m = 0.004;
  p.max_grasps_per_item = 50; p.max_contact_draws_per_item = 3000; p.min_width_m = 0.0025;
  p.duplicate_distance_m = 0.0045; p.duplicate_axis_weight_m_per_rad = 0.02; p.min_ferrari_canny = 0.0005;
  p.seed = (1ULL << 62) + 12345;
  PlannerConfig& q = c.planner;
  q.max_axis_tilt_rad = 0.2; q.min_candidates = 4; q.fully_searched_items = 3; q.sampled_ranks = {1, 5, 30, 2};
  q.unlikely_rounds = 6; q.seed_salt = 99; q.check.fingertip_below_center_m = 0.004;
  q.max_approach_tilt_deg = 22.5; q.approach_tilt_levels = 3; q.pushes = !PlannerConfig{}.pushes; q.push_items = 4;
  q.pushes_per_item = 3; q.push_compass_directions = 12; q.push_length_m = 0.045; q.push_gap_m = 0.0035;
  q.push_height_fraction = 0.45; q.push_max_height_fraction = 0.8; q.push_descent_clearance_m = 0.003;
  q.check.approach_clearance_m = 0.015; q.check.approach_distance_m = 0.1; q.check.pregrasp_clearance_m = 0.02;
  q.check.retry_fully_open = false; q.check.check_crate = false; q.check.mode = CheckMode::SeedCode;
  c.catalog.scale = 0.015; c.catalog.density_kg_m3 = 650.0; c.catalog.max_triangles = 12345;
  c.catalog.allow_non_manifold = true; c.catalog.mass_from = MassFrom::Density;
  c.catalog.min_plausible_density_kg_m3 = 1.5; c.catalog.max_plausible_density_kg_m3 = 30000.0;
  DqnConfig& d = c.learner.dqn;
  d.batch_size = 32; d.replay_capacity = 5000; d.target_update_every = 500; d.learn_every = 2; d.learning_starts = 300;
  d.learning_rate_start = 0.003; d.learning_rate_end = 0.0001; d.lr_decay_steps = 30000; d.epsilon_start = 0.9;
  d.epsilon_end = 0.05; d.epsilon_decay_steps = 15000; d.loss = LossKind::Huber; d.optimizer.kind = OptimizerKind::Sgd;
  d.huber_delta = 2.0; d.double_dqn = true; d.hidden1 = 64; d.hidden2 = 8; d.feature_length_unit_m = 0.0123;
  d.prioritized_replay = true; d.priority_alpha = 0.7; d.priority_beta_start = 0.5; d.priority_beta_end = 0.9;
  d.priority_beta_steps = 12345; d.priority_epsilon = 0.02; d.tied_slot_init = true; d.ensemble_size = 3;
  d.behaviour = BehaviourKind::Greedy; d.bootstrap = BootstrapKind::Behaviour;
  d.uncertainty_penalty = 1.25;
  c.learner.running_average_episodes = 100;
  RobotTimeModel& m = c.metrics;
  m.sense_plan_s = 0.7; m.approach_s = 1.9; m.close_s = 0.35; m.lift_s = 1.1; m.place_s = 2.3; m.return_s = 1.7;
  m.push_s = 0.8; m.retreat_s = 0.0;
  return c;
}

/// Dotted paths of every key (not table) of a TOML document.
std::set<std::string> keyPaths(const toml::table& table, const std::string& prefix = "") {
  std::set<std::string> paths;
  for (const auto& [key, node] : table) {
    const std::string path = prefix.empty() ? std::string(key.str()) : prefix + "." + std::string(key.str());
    if (const toml::table* sub = node.as_table()) {
      for (const std::string& p : keyPaths(*sub, path)) paths.insert(p);
    } else {
      paths.insert(path);
    }
  }
  return paths;
}

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "'" << (text) << "' lacks '" << (part) << "'"

}  // namespace

TEST(RunConfigFile, ExampleFileHasEveryKeyAndLoadsToTheDefaults) {
  const RunConfig loaded = loadRunConfig(defaultTomlPath());
  expectSame(loaded, RunConfig{});
  const std::set<std::string> example_keys = keyPaths(toml::parse_file(defaultTomlPath().string()));
  const std::set<std::string> dumped_keys = keyPaths(toml::parse(dumpRunConfig(RunConfig{})));
  EXPECT_EQ(example_keys, dumped_keys);
  EXPECT_EQ(dumped_keys.size(), static_cast<std::size_t>(kFieldCount));
}

TEST(RunConfigFile, EveryShippedConfigLoads) {
  std::set<std::string> names;
  for (const fs::directory_entry& entry : fs::directory_iterator(fs::path(DEEPBIN_SOURCE_DIR) / "configs")) {
    if (entry.path().extension() != ".toml") continue;
    names.insert(entry.path().filename().string());
    try {
      loadRunConfig(entry.path());
    } catch (const ConfigError& error) {
      ADD_FAILURE() << error.what();
    }
  }
  for (const char* name : {"default.toml", "seed_reference.toml", "seed_code.toml"}) EXPECT_TRUE(names.count(name)) << name;
}

TEST(RunConfigFile, SeedConfigsHoldTheSeedCodesValues) {
  const fs::path configs = fs::path(DEEPBIN_SOURCE_DIR) / "configs";
  const RunConfig code = loadRunConfig(configs / "seed_code.toml");
  EXPECT_EQ(code.planner.check.mode, CheckMode::SeedCode);
  EXPECT_EQ(code.planner.sampled_ranks, std::vector<int>({0, 11, 22}));
  EXPECT_EQ(code.planner.fully_searched_items, 2);
  EXPECT_EQ(code.planner.unlikely_rounds, 0);
  EXPECT_EQ(code.planner.min_candidates, 3);
  EXPECT_FALSE(code.planner.pushes);
  EXPECT_EQ(code.planner.max_approach_tilt_deg, 0.0);
  EXPECT_EQ(code.gripper.wrist_length_m, 0.0);
  EXPECT_EQ(code.grasps.min_ferrari_canny, 0.001);
  EXPECT_EQ(code.sim.gravity_m_s2, 40.0);
  EXPECT_EQ(code.sim.lift_speed_m_s, 5.0);
  EXPECT_EQ(code.sim.settle_cap_s, 0.42);
  EXPECT_EQ(code.sim.max_actions_without_removal, 11);
  EXPECT_EQ(code.sim.gone_z_max_m, 0.249);
  EXPECT_TRUE(code.sim.drop_euler_angles);
  EXPECT_NEAR(code.sim.settle_quaternion_component_tolerance, M_PI / 32, 1e-15);
  // The rest of [planner.check] is the default (seed_code mode does not read it).
  EXPECT_EQ(code.planner.check.check_crate, GripperCheckConfig{}.check_crate);
  const RunConfig reference = loadRunConfig(configs / "seed_reference.toml");
  EXPECT_EQ(reference.planner.check.mode, CheckMode::Sweep);
  EXPECT_EQ(reference.planner.check.approach_distance_m, 1.0);  // Dex-Net's cc_approach_dist, not its 0.1 step
  EXPECT_FALSE(reference.planner.check.check_crate);
}

TEST(RunConfigFile, EmptyFileAndEmptyTablesGiveTheDefaults) {
  expectSame(parseRunConfig("", "empty.toml"), RunConfig{});
  expectSame(parseRunConfig("[sim]\n[sim.crate]\n[gripper]\n[planner.check]\n", "tables.toml"), RunConfig{});
}

TEST(RunConfigFile, DumpThenLoadGivesBackEveryFieldExactly) {
  const RunConfig changed = everyFieldChanged();
  // Every key's line differs from the default's: every field really was changed and written.
  std::istringstream changed_lines(dumpRunConfig(changed)), default_lines(dumpRunConfig(RunConfig{}));
  std::string a, b;
  int key_lines = 0;
  while (std::getline(changed_lines, a) && std::getline(default_lines, b)) {
    if (a.empty() || a[0] == '[') {
      EXPECT_EQ(a, b);
      continue;
    }
    ++key_lines;
    EXPECT_NE(a, b) << "field not changed by everyFieldChanged(): " << a;
  }
  EXPECT_EQ(key_lines, kFieldCount);
  const RunConfig loaded = parseRunConfig(dumpRunConfig(changed), "dump.toml");
  expectSame(loaded, changed);
  EXPECT_EQ(dumpRunConfig(loaded), dumpRunConfig(changed));
}

TEST(RunConfigFile, PartialFileChangesOnlyItsKeysAndAcceptsIntegersForFloats) {
  const RunConfig c = parseRunConfig("[sim]\nerp = 0.3\nsettle_cap_s = 4\n[sim.crate]\nwall_m = 0.003\n"
                                     "[planner]\nsampled_ranks = []\n",
                                     "partial.toml");
  RunConfig expected;
  expected.sim.erp = 0.3;
  expected.sim.settle_cap_s = 4.0;
  expected.sim.crate.wall_m = 0.003;
  expected.planner.sampled_ranks.clear();
  expectSame(c, expected);
  // Dotted keys at the top level are the same tables.
  EXPECT_EQ(parseRunConfig("sim.crate.inner_size_m = 0.2\n", "dotted.toml").sim.crate.inner_size_m, 0.2);
}

TEST(RunConfigFile, OldKeyMaxConsecutiveFailuresIsAnAliasAndIsNotWrittenBack) {
  const RunConfig c = parseRunConfig("[sim]\nmax_consecutive_failures = 7\n", "old.toml");
  RunConfig expected;
  expected.sim.max_actions_without_removal = 7;
  expectSame(c, expected);
  const std::string dumped = dumpRunConfig(c);
  EXPECT_NE(dumped.find("max_actions_without_removal = 7"), std::string::npos) << dumped;
  EXPECT_EQ(dumped.find("max_consecutive_failures"), std::string::npos) << dumped;
  // Its value is checked like the new key's, at its own place.
  EXPECT_CONTAINS(parseError("[sim]\nmax_consecutive_failures = \"ten\"\n"),
                  "run.toml:2:1: [sim] max_consecutive_failures = 'ten': wrong type");
}

TEST(RunConfigErrors, UnknownKeysAndTablesAreNamedWithTheirPlace) {
  EXPECT_EQ(parseError("[sim]\nerp = 0.2\nstepsize = 0.1\n"),
            "run.toml:3:1: [sim] stepsize = 0.1: unknown key (known keys: angular_damping, cfm, crate, drop_euler_angles, "
            "drop_height_m, drop_jitter_m, erp, explosion_speed_m_s, friction_max, friction_min, gamma, gone_z_max_m, gone_z_min_m, "
            "gravity_m_s2, items_per_episode, lift_height_m, lift_speed_m_s, linear_damping, max_actions_without_removal, "
            "max_consecutive_failures, max_contacts_per_pair, max_correcting_velocity_m_s, max_steps, push_speed_m_s, push_stop_penetration_m, "
            "reward_fell_out, reward_removed, "
            "settle_angle_tolerance_rad, settle_cap_s, settle_interval_s, settle_min_s, settle_position_tolerance_m, "
            "settle_quaternion_component_tolerance, "
            "solver_iterations, step_s, stuck_penetration_m, surface_layer_m)");
  const std::string nested = parseError("[sim.crate]\ninner_size_m = 0.2\n  depth_m = 1\n");
  EXPECT_CONTAINS(nested, "run.toml:3:3: [sim.crate] depth_m = 1: unknown key (known keys: inner_size_m, wall_m)");
  EXPECT_CONTAINS(parseError("[learners]\nbatch = 50\n"),
                  "run.toml:1:2: learners = {...}: unknown table (known tables: catalog, grasps, gripper, learner, metrics, "
                  "planner, sim)");
  EXPECT_CONTAINS(parseError("[learner]\nbatch = 50\n"), "run.toml:2:1: [learner] batch = 50: unknown key");
  EXPECT_CONTAINS(parseError("[learner]\nloss = \"l1\"\n"), "run.toml:2:1: [learner] loss = 'l1'");
  EXPECT_CONTAINS(parseError("[learner]\nloss = \"l1\"\n"), "expected 'huber' or 'mse'");
  EXPECT_CONTAINS(parseError("[learner]\nbehaviour = \"best\"\n"), "expected 'self', 'greedy' or 'greedy_highest'");
  EXPECT_CONTAINS(parseError("[learner]\nbootstrap = \"mean\"\n"), "expected 'max' or 'behaviour'");
  EXPECT_CONTAINS(parseError("[learner]\nbootstrap = \"behaviour\"\n"), "needs a baseline rule as behaviour");
  EXPECT_CONTAINS(parseError("[learner]\nbatch_size = 0\n"), "run.toml:2:1: [learner] batch_size = 0");
  EXPECT_CONTAINS(parseError("seed = 3\n"), "run.toml:1:1: seed = 3: unknown table");
  EXPECT_CONTAINS(parseError("[metrics]\nlift = 1.0\n"), "run.toml:2:1: [metrics] lift = 1.0: unknown key");
  EXPECT_CONTAINS(parseError("[planner.check]\nclearance = 0.1\n"), "[planner.check] clearance = 0.1: unknown key");
}

TEST(RunConfigErrors, WrongTypesNameTheTypeAndTheValue) {
  EXPECT_EQ(parseError("[sim]\nitems_per_episode = \"ten\"\n"),
            "run.toml:2:1: [sim] items_per_episode = 'ten': wrong type: a string, expected an integer");
  EXPECT_EQ(parseError("[sim]\nitems_per_episode = 10.0\n"),
            "run.toml:2:1: [sim] items_per_episode = 10.0: wrong type: a float, expected an integer");
  EXPECT_EQ(parseError("[gripper]\npalm_width_m = true\n"),
            "run.toml:2:1: [gripper] palm_width_m = true: wrong type: a boolean, expected a number");
  EXPECT_EQ(parseError("[catalog]\nallow_non_manifold = 1\n"),
            "run.toml:2:1: [catalog] allow_non_manifold = 1: wrong type: an integer, expected true or false");
  EXPECT_EQ(parseError("[planner]\nsampled_ranks = [0, 1.5]\n"),
            "run.toml:2:1: [planner] sampled_ranks = [ 0, 1.5 ]: wrong type: element 1 is a float, expected an integer");
  EXPECT_EQ(parseError("[planner]\nsampled_ranks = 3\n"),
            "run.toml:2:1: [planner] sampled_ranks = 3: wrong type: an integer, expected an array of integers");
  EXPECT_EQ(parseError("sim = 3\n"), "run.toml:1:1: sim = 3: wrong type: an integer, expected a table");
  EXPECT_EQ(parseError("[sim]\ncrate = 0.15\n"),
            "run.toml:2:1: [sim] crate = 0.15: wrong type: a float, expected a table");
  EXPECT_EQ(parseError("[grasps]\nseed = 1979-05-27\n"),
            "run.toml:2:1: [grasps] seed = 1979-05-27: wrong type: a date, expected an integer");
}

TEST(RunConfigErrors, OutOfRangeValuesAreLocatedAtTheKeyTheStructNames) {
  EXPECT_EQ(parseError("[sim]\n\n\n\n\n\n\n\n\n\n\nstep_s = -1\n"),
            "run.toml:12:1: [sim] step_s = -1.0: out of range: sim config: step_s = -1 is out of range (0 < dt <= 0.01)");
  EXPECT_EQ(parseError("[sim.crate]\ninner_size_m = 3\n"),
            "run.toml:2:1: [sim.crate] inner_size_m = 3.0: out of range: sim config: crate.inner_size_m = 3 is out of "
            "range (0.05 .. 2)");
  EXPECT_EQ(parseError("[gripper]\nmax_opening_m = 0.1\n"),
            "run.toml:2:1: [gripper] max_opening_m = 0.1: out of range: ParallelJawGripper.palm_width_m 0.07 is narrower "
            "than the fully open fingers (max_opening_m + 2 finger_thickness_m = 0.112)")
      << "palm_width_m is named first, but only max_opening_m is in the file: the key in the file is located";
  EXPECT_EQ(parseError("[grasps.quality]\ncone_facets = 2\n"),
            "run.toml:2:1: [grasps.quality] cone_facets = 2: out of range: FerrariCannyParams.cone_facets must be in "
            "[3, 64], got 2");
  EXPECT_EQ(parseError("[planner]\nsampled_ranks = [0, -3]\n"),
            "run.toml:2:1: [planner] sampled_ranks = [0, -3]: out of range: PlannerConfig.sampled_ranks entries must be "
            ">= 0, got -3");
  EXPECT_EQ(parseError("[planner.check]\napproach_clearance_m = -0.01\n").substr(0, 62),
            "run.toml:2:1: [planner.check] approach_clearance_m = -0.01: ou");
  EXPECT_EQ(parseError("[planner]\nmin_candidates = 2\n[planner.check]\nmode = \"seed\"\n"),
            "run.toml:4:1: [planner.check] mode = 'seed': out of range: mode: unknown check mode 'seed' (expected "
            "'seed_code' or 'sweep')");
  EXPECT_EQ(parseRunConfig("[planner.check]\nmode = \"seed_code\"\n", "run.toml").planner.check.mode,
            CheckMode::SeedCode);
  EXPECT_CONTAINS(parseError("[sim]\nsettle_quaternion_component_tolerance = 3\n"),
                  "run.toml:2:1: [sim] settle_quaternion_component_tolerance = 3.0: out of range");
  EXPECT_EQ(parseError("[catalog]\nmax_triangles = 3\n"),
            "run.toml:2:1: [catalog] max_triangles = 3: out of range: ImportOptions.max_triangles must be >= 4 (a "
            "tetrahedron), got 3");
  EXPECT_CONTAINS(parseError("[catalog]\nmass_from = \"guess\"\n"), "run.toml:2:1: [catalog] mass_from = 'guess'");
  EXPECT_CONTAINS(parseError("[catalog]\nmass_from = \"guess\"\n"), "must be \"urdf\" or \"density\"");
  EXPECT_CONTAINS(parseError("[catalog]\nmax_plausible_density_kg_m3 = 5.0\n"),
                  "[catalog] max_plausible_density_kg_m3 = 5.0: out of range");
  EXPECT_EQ(parseError("[metrics]\nlift_s = 1.0\nplace_s = -2\n"),
            "run.toml:3:1: [metrics] place_s = -2.0: out of range: robot time model: place_s = -2 must be finite and "
            ">= 0");
  // A default made invalid by another key: named as the default, at its table.
  EXPECT_EQ(parseError("[sim]\nerp = 0.2\n[sim.crate]\ninner_size_m = 0.3\n"),
            "run.toml:1:1: [sim] lift_height_m = 0.26 (default): out of range: sim config: lift_height_m = 0.26 is out "
            "of range (above the rim, < 2)");
}

TEST(RunConfigErrors, NumbersTheFieldsCannotHoldAreRefused) {
  EXPECT_EQ(parseError("[sim]\nerp = nan\n"), "run.toml:2:1: [sim] erp = nan: out of range (must be a finite number)");
  EXPECT_EQ(parseError("[sim]\nreward_removed = inf\n"),
            "run.toml:2:1: [sim] reward_removed = inf: out of range (must be a finite number)");
  EXPECT_EQ(parseError("[sim]\nmax_steps = 3000000000\n"),
            "run.toml:2:1: [sim] max_steps = 3000000000: out of range (does not fit a 32-bit integer)");
  EXPECT_EQ(parseError("[grasps]\nseed = -1\n"), "run.toml:2:1: [grasps] seed = -1: out of range (must be >= 0)");
  EXPECT_EQ(parseError("[planner]\nsampled_ranks = [0, 9999999999]\n"),
            "run.toml:2:1: [planner] sampled_ranks = [ 0, 9999999999 ]: out of range (element 1 does not fit a 32-bit "
            "integer)");
  // The approach distance alone takes inf (the full sweep from above the rim), never nan or -inf.
  EXPECT_EQ(parseRunConfig("[planner.check]\napproach_distance_m = inf\n", "run.toml").planner.check.approach_distance_m,
            std::numeric_limits<double>::infinity());
  EXPECT_EQ(parseError("[planner.check]\napproach_distance_m = nan\n"),
            "run.toml:2:1: [planner.check] approach_distance_m = nan: out of range (must be a finite number or inf)");
  EXPECT_EQ(parseError("[planner.check]\napproach_distance_m = -inf\n"),
            "run.toml:2:1: [planner.check] approach_distance_m = -inf: out of range (must be a finite number or inf)");
  RunConfig huge_seed;
  huge_seed.grasps.seed = ~0ULL;
  EXPECT_CONTAINS(errorOf([&] { dumpRunConfig(huge_seed); }), "[grasps] seed = 18446744073709551615");
}

TEST(RunConfigErrors, SyntaxErrorsMissingAndHugeFiles) {
  EXPECT_CONTAINS(parseError("[sim]\nerp = = 2\n"), "run.toml:2:");
  EXPECT_CONTAINS(parseError("[sim]\nerp = = 2\n"), "TOML syntax error");
  EXPECT_CONTAINS(parseError("[sim]\nerp = 0.2\nerp = 0.3\n"), "run.toml:3:");
  EXPECT_CONTAINS(parseError("[sim\n"), "TOML syntax error");
  EXPECT_CONTAINS(parseError(std::string("[sim]\nerp = 0.\x01\n")), "TOML syntax error");
  EXPECT_EQ(parseError(std::string("[sim]\nerp = 0.\xff\n")),
            "run.toml:2:9: invalid UTF-8 (byte 0xff at byte offset 14): config files are UTF-8 TOML");

  // Non-ASCII outside comments and strings is refused before toml++ sees it (fuzz_config
  // regression: toml++ 3.3 has undefined behaviour on some non-ASCII characters). The rest of
  // the UTF-8 handling: toml_text_test.cpp.
  EXPECT_EQ(parseError("[sim]\nerp = 0.6\n[sim.crate]\ni\xc7\x8d" "er_s]\n"),
            "run.toml:4:2: non-ASCII character U+01CD outside a comment or string (TOML keys and values other "
            "than strings are plain ASCII)");
  EXPECT_EQ(parseRunConfig("# \xc2\xb5m\n", "run.toml").sim.erp, RunConfig{}.sim.erp);

  const fs::path dir = fs::path(DEEPBIN_BUILD_DIR) / "test_scratch" / "config";
  fs::create_directories(dir);
  EXPECT_EQ(errorOf([&] { loadRunConfig(dir / "missing.toml"); }), (dir / "missing.toml").string() +
                                                                     ": config file does not exist");
  const fs::path huge = dir / "huge.toml";
  {
    std::ofstream out(huge);
    out << "[sim]\n";
    for (std::size_t i = 0; i < kMaxConfigFileBytes / 20 + 10; ++i) out << "# padding padding..\n";
  }
  EXPECT_CONTAINS(errorOf([&] { loadRunConfig(huge); }), "is larger than the limit 1048576");
  const fs::path bad = dir / "bad.toml";
  std::ofstream(bad) << "[sim]\nstep_s = 0.5\n";
  EXPECT_EQ(errorOf([&] { loadRunConfig(bad); }),
            bad.string() + ":2:1: [sim] step_s = 0.5: out of range: sim config: step_s = 0.5 is out of range (0 < dt "
                           "<= 0.01)");
  fs::remove_all(dir);
}

}  // namespace deepbin
