// The run config file's tables: one read and one write function per config struct, the
// top-level load (syntax errors located, unknown tables refused) and the full dump.
#include "config/run_config.hpp"

#include "config/config_override.hpp"
#include "config/learner_table.hpp"
#include "config/toml_table.hpp"
#include "config/toml_text.hpp"

#include <fmt/format.h>

#include <fstream>
#include <functional>
#include <sstream>

namespace deepbin {
namespace {

using config::TableReader;
using config::TableWriter;

// Each table: read<Table>(reader, value) and write<Table>(writer, value) list the same keys
// in the same order. The struct's own validate() is the only range check (TableReader::
// validate locates its complaint at the key it names).

void readCrate(TableReader& t, CrateConfig& c) {
  t.read("inner_size_m", c.inner_size_m);
  t.read("wall_m", c.wall_m);
  t.finish();
}
void writeCrate(TableWriter& t, const CrateConfig& c) {
  t.write("inner_size_m", c.inner_size_m);
  t.write("wall_m", c.wall_m);
}

void readSim(TableReader& t, SimConfig& s) {
  t.read("items_per_episode", s.items_per_episode);
  t.read("drop_height_m", s.drop_height_m);
  t.read("drop_jitter_m", s.drop_jitter_m);
  t.read("friction_min", s.friction_min);
  t.read("friction_max", s.friction_max);
  t.read("drop_euler_angles", s.drop_euler_angles);
  t.read("step_s", s.step_s);
  t.read("solver_iterations", s.solver_iterations);
  t.read("erp", s.erp);
  t.read("cfm", s.cfm);
  t.read("max_correcting_velocity_m_s", s.max_correcting_velocity_m_s);
  t.read("surface_layer_m", s.surface_layer_m);
  t.read("max_contacts_per_pair", s.max_contacts_per_pair);
  t.read("gravity_m_s2", s.gravity_m_s2);
  t.read("linear_damping", s.linear_damping);
  t.read("angular_damping", s.angular_damping);
  t.read("settle_interval_s", s.settle_interval_s);
  t.read("settle_position_tolerance_m", s.settle_position_tolerance_m);
  t.read("settle_angle_tolerance_rad", s.settle_angle_tolerance_rad);
  t.read("settle_quaternion_component_tolerance", s.settle_quaternion_component_tolerance);
  t.read("settle_min_s", s.settle_min_s);
  t.read("settle_cap_s", s.settle_cap_s);
  t.read("lift_speed_m_s", s.lift_speed_m_s);
  t.read("lift_height_m", s.lift_height_m);
  t.read("stuck_penetration_m", s.stuck_penetration_m);
  t.read("push_speed_m_s", s.push_speed_m_s);
  t.read("push_stop_penetration_m", s.push_stop_penetration_m);
  t.read("gone_z_min_m", s.gone_z_min_m);
  t.read("gone_z_max_m", s.gone_z_max_m);
  t.read("reward_removed", s.reward_removed);
  t.read("reward_fell_out", s.reward_fell_out);
  t.read("max_consecutive_failures", s.max_actions_without_removal);  // the key of before pushes (alias)
  t.read("max_actions_without_removal", s.max_actions_without_removal);
  t.read("max_steps", s.max_steps);
  t.read("gamma", s.gamma);
  t.read("explosion_speed_m_s", s.explosion_speed_m_s);
  TableReader crate = t.subtable("crate");
  readCrate(crate, s.crate);
  t.finish();
  t.validate([&] { s.validate(); });
}
void writeSim(TableWriter& t, const SimConfig& s) {
  t.write("items_per_episode", s.items_per_episode);
  t.write("drop_height_m", s.drop_height_m);
  t.write("drop_jitter_m", s.drop_jitter_m);
  t.write("friction_min", s.friction_min);
  t.write("friction_max", s.friction_max);
  t.write("drop_euler_angles", s.drop_euler_angles);
  t.write("step_s", s.step_s);
  t.write("solver_iterations", s.solver_iterations);
  t.write("erp", s.erp);
  t.write("cfm", s.cfm);
  t.write("max_correcting_velocity_m_s", s.max_correcting_velocity_m_s);
  t.write("surface_layer_m", s.surface_layer_m);
  t.write("max_contacts_per_pair", s.max_contacts_per_pair);
  t.write("gravity_m_s2", s.gravity_m_s2);
  t.write("linear_damping", s.linear_damping);
  t.write("angular_damping", s.angular_damping);
  t.write("settle_interval_s", s.settle_interval_s);
  t.write("settle_position_tolerance_m", s.settle_position_tolerance_m);
  t.write("settle_angle_tolerance_rad", s.settle_angle_tolerance_rad);
  t.write("settle_quaternion_component_tolerance", s.settle_quaternion_component_tolerance);
  t.write("settle_min_s", s.settle_min_s);
  t.write("settle_cap_s", s.settle_cap_s);
  t.write("lift_speed_m_s", s.lift_speed_m_s);
  t.write("lift_height_m", s.lift_height_m);
  t.write("stuck_penetration_m", s.stuck_penetration_m);
  t.write("push_speed_m_s", s.push_speed_m_s);
  t.write("push_stop_penetration_m", s.push_stop_penetration_m);
  t.write("gone_z_min_m", s.gone_z_min_m);
  t.write("gone_z_max_m", s.gone_z_max_m);
  t.write("reward_removed", s.reward_removed);
  t.write("reward_fell_out", s.reward_fell_out);
  t.write("max_actions_without_removal", s.max_actions_without_removal);
  t.write("max_steps", s.max_steps);
  t.write("gamma", s.gamma);
  t.write("explosion_speed_m_s", s.explosion_speed_m_s);
  writeCrate(t.subtable("crate"), s.crate);
}

void readGripper(TableReader& t, ParallelJawGripper& g) {
  t.read("max_opening_m", g.max_opening_m);
  t.read("finger_width_m", g.finger_width_m);
  t.read("finger_length_m", g.finger_length_m);
  t.read("finger_thickness_m", g.finger_thickness_m);
  t.read("palm_width_m", g.palm_width_m);
  t.read("palm_depth_m", g.palm_depth_m);
  t.read("palm_height_m", g.palm_height_m);
  t.read("wrist_diameter_m", g.wrist_diameter_m);
  t.read("wrist_length_m", g.wrist_length_m);
  t.finish();
  t.validate([&] { g.validate(); });
}
void writeGripper(TableWriter& t, const ParallelJawGripper& g) {
  t.write("max_opening_m", g.max_opening_m);
  t.write("finger_width_m", g.finger_width_m);
  t.write("finger_length_m", g.finger_length_m);
  t.write("finger_thickness_m", g.finger_thickness_m);
  t.write("palm_width_m", g.palm_width_m);
  t.write("palm_depth_m", g.palm_depth_m);
  t.write("palm_height_m", g.palm_height_m);
  t.write("wrist_diameter_m", g.wrist_diameter_m);
  t.write("wrist_length_m", g.wrist_length_m);
}

void readQuality(TableReader& t, FerrariCannyParams& q) {
  t.read("friction_coefficient", q.friction_coefficient);
  t.read("cone_facets", q.cone_facets);
  t.read("soft_contact_radius_m", q.soft_contact_radius_m);
  t.finish();
}
void writeQuality(TableWriter& t, const FerrariCannyParams& q) {
  t.write("friction_coefficient", q.friction_coefficient);
  t.write("cone_facets", q.cone_facets);
  t.write("soft_contact_radius_m", q.soft_contact_radius_m);
}

void readGrasps(TableReader& t, GraspSamplingParams& p) {
  t.read("max_grasps_per_item", p.max_grasps_per_item);
  t.read("max_contact_draws_per_item", p.max_contact_draws_per_item);
  t.read("min_width_m", p.min_width_m);
  t.read("duplicate_distance_m", p.duplicate_distance_m);
  t.read("duplicate_axis_weight_m_per_rad", p.duplicate_axis_weight_m_per_rad);
  t.read("min_ferrari_canny", p.min_ferrari_canny);
  t.read("seed", p.seed);
  TableReader quality = t.subtable("quality");
  readQuality(quality, p.quality);
  t.finish();
  t.validate([&] { p.validate(); });
}
void writeGrasps(TableWriter& t, const GraspSamplingParams& p) {
  t.write("max_grasps_per_item", p.max_grasps_per_item);
  t.write("max_contact_draws_per_item", p.max_contact_draws_per_item);
  t.write("min_width_m", p.min_width_m);
  t.write("duplicate_distance_m", p.duplicate_distance_m);
  t.write("duplicate_axis_weight_m_per_rad", p.duplicate_axis_weight_m_per_rad);
  t.write("min_ferrari_canny", p.min_ferrari_canny);
  t.write("seed", p.seed);
  writeQuality(t.subtable("quality"), p.quality);
}

void readCheck(TableReader& t, GripperCheckConfig& c) {
  std::string mode = toString(c.mode);
  t.read("mode", mode);
  t.read("fingertip_below_center_m", c.fingertip_below_center_m);
  t.read("approach_clearance_m", c.approach_clearance_m);
  t.readFiniteOrInfinity("approach_distance_m", c.approach_distance_m);
  t.read("pregrasp_clearance_m", c.pregrasp_clearance_m);
  t.read("retry_fully_open", c.retry_fully_open);
  t.read("check_crate", c.check_crate);
  t.finish();
  t.validate([&] {
    try {
      c.mode = parseCheckMode(mode);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("mode: {}", e.what()));  // names the key for TableReader::validate
    }
  });
}
void writeCheck(TableWriter& t, const GripperCheckConfig& c) {
  t.write("mode", std::string(toString(c.mode)));
  t.write("fingertip_below_center_m", c.fingertip_below_center_m);
  t.write("approach_clearance_m", c.approach_clearance_m);
  t.write("approach_distance_m", c.approach_distance_m);
  t.write("pregrasp_clearance_m", c.pregrasp_clearance_m);
  t.write("retry_fully_open", c.retry_fully_open);
  t.write("check_crate", c.check_crate);
}

void readPlanner(TableReader& t, PlannerConfig& p) {
  t.read("max_axis_tilt_rad", p.max_axis_tilt_rad);
  t.read("max_approach_tilt_deg", p.max_approach_tilt_deg);
  t.read("approach_tilt_levels", p.approach_tilt_levels);
  t.read("pushes", p.pushes);
  t.read("push_items", p.push_items);
  t.read("pushes_per_item", p.pushes_per_item);
  t.read("push_compass_directions", p.push_compass_directions);
  t.read("push_length_m", p.push_length_m);
  t.read("push_gap_m", p.push_gap_m);
  t.read("push_height_fraction", p.push_height_fraction);
  t.read("push_max_height_fraction", p.push_max_height_fraction);
  t.read("push_descent_clearance_m", p.push_descent_clearance_m);
  t.read("min_candidates", p.min_candidates);
  t.read("fully_searched_items", p.fully_searched_items);
  t.read("sampled_ranks", p.sampled_ranks);
  t.read("unlikely_rounds", p.unlikely_rounds);
  t.read("seed_salt", p.seed_salt);
  TableReader check = t.subtable("check");
  readCheck(check, p.check);
  t.finish();
  t.validate([&] { p.validate(); });
}
void writePlanner(TableWriter& t, const PlannerConfig& p) {
  t.write("max_axis_tilt_rad", p.max_axis_tilt_rad);
  t.write("max_approach_tilt_deg", p.max_approach_tilt_deg);
  t.write("approach_tilt_levels", p.approach_tilt_levels);
  t.write("pushes", p.pushes);
  t.write("push_items", p.push_items);
  t.write("pushes_per_item", p.pushes_per_item);
  t.write("push_compass_directions", p.push_compass_directions);
  t.write("push_length_m", p.push_length_m);
  t.write("push_gap_m", p.push_gap_m);
  t.write("push_height_fraction", p.push_height_fraction);
  t.write("push_max_height_fraction", p.push_max_height_fraction);
  t.write("push_descent_clearance_m", p.push_descent_clearance_m);
  t.write("min_candidates", p.min_candidates);
  t.write("fully_searched_items", p.fully_searched_items);
  t.write("sampled_ranks", p.sampled_ranks);
  t.write("unlikely_rounds", p.unlikely_rounds);
  t.write("seed_salt", p.seed_salt);
  writeCheck(t.subtable("check"), p.check);
}

/// ImportOptions has no validate(); its ranges are checked here (importItem checks the
/// same ones again per file).
void validateImportOptions(const ImportOptions& o) {
  if (!(o.scale > 0.0)) throw std::invalid_argument(fmt::format("ImportOptions.scale must be > 0, got {}", o.scale));
  if (!(o.density_kg_m3 > 0.0)) {
    throw std::invalid_argument(fmt::format("ImportOptions.density_kg_m3 must be > 0, got {}", o.density_kg_m3));
  }
  if (!(o.min_plausible_density_kg_m3 >= 0.0) || !(o.max_plausible_density_kg_m3 > o.min_plausible_density_kg_m3)) {
    throw std::invalid_argument(fmt::format(
        "ImportOptions plausible densities must satisfy 0 <= min < max, got min_plausible_density_kg_m3 {} and "
        "max_plausible_density_kg_m3 {}",
        o.min_plausible_density_kg_m3, o.max_plausible_density_kg_m3));
  }
  if (o.max_triangles < 4) {
    throw std::invalid_argument(fmt::format("ImportOptions.max_triangles must be >= 4 (a tetrahedron), got {}",
                                            o.max_triangles));
  }
}
void readCatalog(TableReader& t, ImportOptions& o) {
  t.read("scale", o.scale);
  t.read("density_kg_m3", o.density_kg_m3);
  std::string mass_from = toString(o.mass_from);
  t.read("mass_from", mass_from);
  t.read("min_plausible_density_kg_m3", o.min_plausible_density_kg_m3);
  t.read("max_plausible_density_kg_m3", o.max_plausible_density_kg_m3);
  std::uint64_t max_triangles = o.max_triangles;
  t.read("max_triangles", max_triangles);
  o.max_triangles = static_cast<std::size_t>(max_triangles);
  t.read("allow_non_manifold", o.allow_non_manifold);
  t.finish();
  t.validate([&] {
    o.mass_from = parseMassFrom(mass_from);  // its message names the key
    validateImportOptions(o);
  });
}
void writeCatalog(TableWriter& t, const ImportOptions& o) {
  t.write("scale", o.scale);
  t.write("density_kg_m3", o.density_kg_m3);
  t.write("mass_from", std::string(toString(o.mass_from)));
  t.write("min_plausible_density_kg_m3", o.min_plausible_density_kg_m3);
  t.write("max_plausible_density_kg_m3", o.max_plausible_density_kg_m3);
  t.write("max_triangles", static_cast<std::uint64_t>(o.max_triangles));
  t.write("allow_non_manifold", o.allow_non_manifold);
}

void readMetrics(TableReader& t, RobotTimeModel& m) {
  t.read("sense_plan_s", m.sense_plan_s);
  t.read("approach_s", m.approach_s);
  t.read("close_s", m.close_s);
  t.read("lift_s", m.lift_s);
  t.read("place_s", m.place_s);
  t.read("return_s", m.return_s);
  t.read("push_s", m.push_s);
  t.read("retreat_s", m.retreat_s);
  t.finish();
  t.validate([&] { m.validate(); });
}
void writeMetrics(TableWriter& t, const RobotTimeModel& m) {
  t.write("sense_plan_s", m.sense_plan_s);
  t.write("approach_s", m.approach_s);
  t.write("close_s", m.close_s);
  t.write("lift_s", m.lift_s);
  t.write("place_s", m.place_s);
  t.write("return_s", m.return_s);
  t.write("push_s", m.push_s);
  t.write("retreat_s", m.retreat_s);
}

/// The top-level table `name` of `root` (a reader of an absent table when it is not in the file).
TableReader topTable(TableReader& root_reader, const char* name) {
  return root_reader.subtable(name, /*share_key_records=*/false);
}

// EXTENSION POINT. A new table (e.g. [learner] for the DQN settings): add its struct as a
// member of RunConfig, write readX/writeX above in the same style (or in a new .cpp of this
// folder, declared here), and add one line to each of readAllTables and writeAllTables.
void readAllTables(TableReader& root, RunConfig& config) {
  { TableReader t = topTable(root, "sim"); readSim(t, config.sim); }
  { TableReader t = topTable(root, "gripper"); readGripper(t, config.gripper); }
  { TableReader t = topTable(root, "grasps"); readGrasps(t, config.grasps); }
  { TableReader t = topTable(root, "planner"); readPlanner(t, config.planner); }
  { TableReader t = topTable(root, "catalog"); readCatalog(t, config.catalog); }
  { TableReader t = topTable(root, "learner"); readLearner(t, config.learner); }
  { TableReader t = topTable(root, "metrics"); readMetrics(t, config.metrics); }
}
std::string writeAllTables(const RunConfig& config, const std::function<bool(std::string_view)>& keep) {
  std::string out;
  const auto table = [&](const char* name, const auto& write, const auto& value) {
    if (keep && !keep(name)) return;
    TableWriter t(name);
    write(t, value);
    out += (out.empty() ? "" : "\n") + t.text();
  };
  table("sim", writeSim, config.sim);
  table("gripper", writeGripper, config.gripper);
  table("grasps", writeGrasps, config.grasps);
  table("planner", writePlanner, config.planner);
  table("catalog", writeCatalog, config.catalog);
  table("learner", writeLearner, config.learner);
  table("metrics", writeMetrics, config.metrics);
  return out;
}

}  // namespace

RunConfig parseRunConfig(std::string_view toml_text, const std::string& source_name,
                         const std::vector<std::string>& overrides) {
  // Checked as UTF-8 and rewritten where toml++ 3.3 would reach undefined behaviour on some
  // non-ASCII characters (found by fuzz_config); the same TOML document.
  const std::string parser_text = config::utf8TomlForParser(toml_text, source_name);
  toml::table document;
  try {
    document = toml::parse(parser_text, source_name);
  } catch (const toml::parse_error& error) {
    throw ConfigError(fmt::format("{}TOML syntax error: {}", config::locationPrefix(source_name, error.source().begin),
                                  error.description()));
  }
  for (const std::string& assignment : overrides) config::applyOverride(document, assignment);
  RunConfig config;
  try {
    TableReader root(&document, "", source_name);  // top-level keys: the tables
    readAllTables(root, config);
    root.finish();
  } catch (const ConfigError& error) {
    if (overrides.empty()) throw;
    throw ConfigError(fmt::format("{} (with --set {})", error.what(), fmt::join(overrides, " --set ")));
  }
  return config;
}

RunConfig loadRunConfig(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
  const std::string name = path.string();
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) throw ConfigError(name + ": config file does not exist");
  const std::uintmax_t size = std::filesystem::file_size(path, error);
  if (error) throw ConfigError(name + ": cannot read the config file size: " + error.message());
  if (size > kMaxConfigFileBytes) {
    throw ConfigError(fmt::format("{}: config file of {} bytes is larger than the limit {}", name, size,
                                  kMaxConfigFileBytes));
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in.good() && !in.eof()) throw ConfigError(name + ": cannot read the config file");
  return parseRunConfig(text.str(), name, overrides);
}

std::string dumpRunConfig(const RunConfig& config) { return writeAllTables(config, nullptr); }

std::string dumpRunConfigTables(const RunConfig& config, const std::function<bool(std::string_view)>& keep) {
  return writeAllTables(config, keep);
}

}  // namespace deepbin
