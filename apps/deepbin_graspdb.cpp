// deepbin_graspdb: builds (or reuses from its cache file) the grasp database of a catalog,
// prints its summary and writes the FC / p_g histogram as CSV and PNG (gnuplot).
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "graspdb/grasp_database.hpp"
#include "graspdb/grasp_statistics.hpp"
#include "gripper/gripper.hpp"

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>
#include <optional>
#include <string>
#include <thread>

namespace {

struct GraspdbOptions {
  std::string catalog_dir, out_dir, cache_file;
  deepbin::GraspSamplingParams params;
  int threads = 0, bins = 40;
  bool as_json = false;
  std::string config_path;
  // Given on the command line (they override [grasps] of the config file).
  bool seed_given = false, max_grasps_given = false, draws_given = false, mu_given = false, cone_facets_given = false;
};

/// The command line into `options`; an exit code when the process must stop (--help, bad input).
std::optional<int> parseCommandLine(int argc, char** argv, GraspdbOptions& options) {
  CLI::App app{"Build or load the grasp database of a catalog; print its summary and histogram"};
  deepbin::GraspSamplingParams& params = options.params;
  app.add_option("--catalog", options.catalog_dir, "folder of meshes to import (default: the built-in catalog)");
  auto* out_option = app.add_option("--out", options.out_dir, "folder for grasp_database.bin and the histogram CSV/PNG");
  app.add_option("--cache", options.cache_file, "cache file (histogram written beside it)")->excludes(out_option);
  app.add_option("--seed", params.seed, "sampling seed");
  app.add_option("--threads", options.threads, "worker threads (0: all cores)")->check(CLI::NonNegativeNumber);
  app.add_option("--max-grasps", params.max_grasps_per_item, "grasps kept per item")->check(CLI::PositiveNumber);
  app.add_option("--draws", params.max_contact_draws_per_item, "contact draws per item")->check(CLI::PositiveNumber);
  app.add_option("--mu", params.quality.friction_coefficient, "friction coefficient")->check(CLI::PositiveNumber);
  app.add_option("--cone-facets", params.quality.cone_facets, "friction cone facets")->check(CLI::Range(3, 64));
  app.add_option("--bins", options.bins, "histogram bins")->check(CLI::PositiveNumber);
  app.add_flag("--json", options.as_json, "print one JSON object");
  app.add_option("--config", options.config_path, "the run's config file (TOML; default: every default): catalog options, "
                 "crate, gripper and [grasps]; the sampling options above override it when given");
  CLI11_PARSE(app, argc, argv);
  options.seed_given = app.count("--seed") > 0;
  options.max_grasps_given = app.count("--max-grasps") > 0;
  options.draws_given = app.count("--draws") > 0;
  options.mu_given = app.count("--mu") > 0;
  options.cone_facets_given = app.count("--cone-facets") > 0;
  return std::nullopt;
}

/// The config file with the command line's overrides; throws (file:line:column) when bad.
deepbin::RunConfig effectiveConfig(const GraspdbOptions& options) {
  const deepbin::GraspSamplingParams& params = options.params;
  deepbin::RunConfig run_config = deepbin::loadRunConfigOrDefaults(options.config_path);
  if (options.seed_given) run_config.grasps.seed = params.seed;
  if (options.max_grasps_given) run_config.grasps.max_grasps_per_item = params.max_grasps_per_item;
  if (options.draws_given) run_config.grasps.max_contact_draws_per_item = params.max_contact_draws_per_item;
  if (options.mu_given) run_config.grasps.quality.friction_coefficient = params.quality.friction_coefficient;
  if (options.cone_facets_given) run_config.grasps.quality.cone_facets = params.quality.cone_facets;
  run_config.grasps.validate();
  return run_config;
}

/// The histogram as CSV and PNG at `histogram_base` (.csv, .png): the PNG's path, empty when skipped.
std::string writeHistogram(const deepbin::GraspDatabase& database, int bins, const std::filesystem::path& histogram_base) {
  std::string png_note;
  const deepbin::GraspHistogram histogram = deepbin::graspHistogram(database, bins);
  std::filesystem::path csv = histogram_base, png = histogram_base;
  csv += ".csv";
  png += ".png";
  deepbin::writeHistogramCsv(histogram, csv);
  std::string why;
  if (deepbin::plotHistogramPng(csv, png, database.fc90, why)) {
    png_note = png.string();
  } else {
    spdlog::warn("histogram image skipped: {}", why);
  }
  return png_note;
}

/// Builds (or loads) the database, writes the histogram and prints the summary.
void run(const GraspdbOptions& options, const deepbin::RunConfig& run_config) {
  const deepbin::GraspSamplingParams& params = run_config.grasps;
  const int threads = options.threads;
  // The same catalog and fit filter as deepbin_planner (the cache's key covers catalog and gripper).
  deepbin::Catalog catalog = deepbin::loadRunCatalog(options.catalog_dir, run_config);
  const deepbin::ParallelJawGripper& gripper = run_config.gripper;

  std::filesystem::path cache_path, histogram_base;
  if (!options.out_dir.empty()) {
    cache_path = std::filesystem::path(options.out_dir) / "grasp_database.bin";
    histogram_base = std::filesystem::path(options.out_dir) / "grasp_histogram";
  } else if (!options.cache_file.empty()) {
    cache_path = options.cache_file;
    histogram_base = cache_path.parent_path() / (cache_path.stem().string() + "_histogram");
  }

  const auto start = std::chrono::steady_clock::now();
  deepbin::GraspDatabaseOrigin origin{true, "no cache file given"};
  const deepbin::GraspDatabase database =
      cache_path.empty() ? deepbin::buildGraspDatabase(catalog, gripper, params, threads)
                         : deepbin::loadOrBuildGraspDatabase(cache_path, catalog, gripper, params, threads, &origin);
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const deepbin::GraspDatabaseSummary summary = deepbin::summarize(database);

  const std::string png_note = histogram_base.empty() ? std::string() : writeHistogram(database, options.bins, histogram_base);

  nlohmann::json out;
  out["catalog"] = options.catalog_dir.empty() ? "builtin" : options.catalog_dir;
  out["graspdb_build_s"] = elapsed_s;
  out["rebuilt"] = origin.rebuilt;
  out["rebuild_reason"] = origin.reason;
  out["threads"] = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  out["items"] = summary.items;
  out["items_rejected"] = catalog.rejected.size();
  out["grasps"] = summary.grasps;
  out["grasps_per_item"] = summary.grasps_per_item_mean;
  out["items_without_grasps"] = summary.items_without_grasps;
  out["items_without_grasps_names"] = nlohmann::json::array();
  for (std::size_t i = 0; i < database.items.size(); ++i) {
    if (database.items[i].grasps.empty()) out["items_without_grasps_names"].push_back(catalog.items[i].name);
  }
  out["candidates"] = summary.candidates;
  out["fraction_fc_above_0_001"] = summary.fraction_fc_above_0_001;
  out["fraction_fc_above_0_002"] = summary.fraction_fc_above_0_002;
  out["fc90"] = summary.fc90;
  out["key"] = fmt::format("{:016x}", database.key);
  out["cache"] = cache_path.string();
  out["histogram_png"] = png_note;
  if (options.as_json) {
    std::cout << out.dump() << "\n";
  } else {
    std::cout << out.dump(2) << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  GraspdbOptions options;
  if (const std::optional<int> exit_code = parseCommandLine(argc, argv, options)) return *exit_code;
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = effectiveConfig(options);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_graspdb: " << e.what() << "\n";
    return 2;
  }
  if (options.as_json) spdlog::set_level(spdlog::level::warn);  // keep stdout one JSON object

  try {
    run(options, run_config);
    return 0;
  } catch (const std::exception& error) {
    std::cerr << "deepbin_graspdb: " << error.what() << "\n";
    return 1;
  }
}
