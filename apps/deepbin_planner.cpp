// deepbin_planner: serves collision-free grasp candidates over LCM. The protocol (PILE_STATE ->
// decode + validate, rejects logged and rate-limited -> CandidatePlanner::plan -> CANDIDATES with
// the state's worker, episode and step ids; a re-sent state gets the same reply) is
// PlannerServer's (planner_service/); this file loads the config, catalog and grasp database
// and wires it to LCM.
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "graspdb/grasp_database.hpp"
#include "gripper/gripper.hpp"
#include "planner/candidate_planner.hpp"
#include "planner_service/planner_server.hpp"
#include "supervisor/child_channel.hpp"
#include "transport/lcm_url.hpp"
#include "transport/messages.hpp"
#include "transport/process_control.hpp"

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <optional>
#include <string>

namespace {

using Clock = std::chrono::steady_clock;
namespace tx = deepbin::transport;
using deepbin::planner_service::PlannerServer;

struct PlannerOptions {
  std::string lcm_url;
  bool allow_off_host = false;
  std::string catalog_dir;
  int worker_id = -1;  // < 0: answer every worker
  std::string mode = "heuristic";
  std::string graspdb_cache;  // empty: build in memory, no cache file
  int threads = 0;
  int min_candidates = deepbin::PlannerConfig{}.min_candidates;
  double max_tilt_deg = deepbin::PlannerConfig{}.max_axis_tilt_rad * 180.0 / M_PI;
  double approach_distance_m = 0.0;  // used only when --approach-distance is given
  std::string config_path;  // run config file (TOML); empty: every default
  // Given on the command line (they override the config file).
  bool min_candidates_given = false, max_tilt_given = false, approach_distance_given = false;
};

/// The command line into `options`; an exit code when the process must stop (--help, bad input).
std::optional<int> parseCommandLine(int argc, char** argv, PlannerOptions& options) {
  CLI::App app{"deepbin_planner: collision-free top-down grasp candidates for pile states over LCM"};
  app.add_option("--lcm-url", options.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)");
  app.add_flag("--allow-off-host", options.allow_off_host, "accept a udpm URL with ttl != 0 (traffic may leave this host)");
  app.add_option("--catalog", options.catalog_dir, "folder of meshes to import (empty: built-in catalog)");
  app.add_option("--worker-id", options.worker_id, "answer only this worker's states (default: every worker)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--mode", options.mode, "candidate search")->check(CLI::IsMember({"heuristic", "exhaustive"}));
  app.add_option("--graspdb-cache", options.graspdb_cache,
                 "grasp database cache file, reused when valid, (re)built otherwise (default: build in memory)");
  app.add_option("--threads", options.threads, "threads for building the grasp database (0: all cores)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--min-candidates", options.min_candidates, "heuristic: stop after the first pass with this many")
      ->check(CLI::Range(0, tx::kMaxCandidates));
  app.add_option("--max-tilt-deg", options.max_tilt_deg, "largest jaw-axis angle from horizontal [deg]")
      ->check(CLI::Range(0.0, 90.0));
  app.add_option("--approach-distance", options.approach_distance_m,
                 "approach sweep length above the grasp [m], Dex-Net-like (default: full sweep from above the rim)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--config", options.config_path, "run config file (TOML, see configs/default.toml; default: every "
                 "default); --min-candidates and --max-tilt-deg override it when given");
  CLI11_PARSE(app, argc, argv);
  options.min_candidates_given = app.count("--min-candidates") > 0;
  options.max_tilt_given = app.count("--max-tilt-deg") > 0;
  options.approach_distance_given = app.count("--approach-distance") > 0;
  return std::nullopt;
}

/// The config file with the command line's overrides; throws (file:line:column) when bad.
deepbin::RunConfig effectiveConfig(const PlannerOptions& options) {
  deepbin::RunConfig run_config = deepbin::loadRunConfigOrDefaults(options.config_path);
  if (options.min_candidates_given) run_config.planner.min_candidates = options.min_candidates;
  if (options.max_tilt_given) run_config.planner.max_axis_tilt_rad = options.max_tilt_deg * M_PI / 180.0;
  if (options.approach_distance_given) run_config.planner.check.approach_distance_m = options.approach_distance_m;
  run_config.planner.validate();
  return run_config;
}

/// The grasp database: from the cache file when valid, else built (and cached when a file is given).
deepbin::GraspDatabase loadDatabase(const PlannerOptions& options, const deepbin::Catalog& catalog,
                                    const deepbin::RunConfig& run_config) {
  const auto build_started = Clock::now();
  deepbin::GraspDatabaseOrigin origin{true, "no cache file given"};
  const deepbin::ParallelJawGripper& gripper = run_config.gripper;
  const deepbin::GraspSamplingParams& sampling = run_config.grasps;
  deepbin::GraspDatabase database =
      options.graspdb_cache.empty()
          ? deepbin::buildGraspDatabase(catalog, gripper, sampling, options.threads)
          : deepbin::loadOrBuildGraspDatabase(options.graspdb_cache, catalog, gripper, sampling, options.threads,
                                              &origin);
  spdlog::info("grasp database: {} items, {} in {:.2f} s ({})", database.items.size(),
               origin.rebuilt ? "built" : "loaded", std::chrono::duration<double>(Clock::now() - build_started).count(),
               origin.rebuilt ? origin.reason : options.graspdb_cache);
  return database;
}

/// A PILE_STATE message's bytes to the server (an LCM subscription handler).
void forwardPileState(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/, PlannerServer* server) {
  server->onPileState(rbuf->data, static_cast<std::size_t>(rbuf->data_size));
}

/// Loads the database, subscribes, announces readiness and serves until a stop signal: the exit code.
int serve(const PlannerOptions& options, const deepbin::RunConfig& run_config) {
  const tx::ResolvedLcmUrl url = tx::resolveLcmUrl(options.lcm_url, options.allow_off_host);
  // Same catalog and fit filter as the simulator, so item ids (catalog indices) agree.
  const deepbin::Catalog catalog = deepbin::loadRunCatalog(options.catalog_dir, run_config);
  const deepbin::GraspDatabase database = loadDatabase(options, catalog, run_config);
  // The crate the simulator uses.
  deepbin::CandidatePlanner planner(catalog, database, run_config.gripper, run_config.sim.crate, run_config.planner);
  const deepbin::SearchMode mode =
      options.mode == "exhaustive" ? deepbin::SearchMode::Exhaustive : deepbin::SearchMode::Heuristic;
  lcm::LCM lcm(url.url);
  if (!lcm.good()) {
    spdlog::error("cannot open LCM at '{}' (from {})", url.url, url.source);
    return 1;
  }
  const std::uint64_t catalog_hash = catalog.hash();
  spdlog::info("{} catalog items (hash {:016x}), mode {}, worker {}, LCM '{}' (from {})", catalog.items.size(),
               catalog_hash, options.mode, options.worker_id < 0 ? std::string("any") : std::to_string(options.worker_id),
               url.url, url.source);
  PlannerServer server(planner, mode, options.worker_id, static_cast<int>(catalog.items.size()), catalog_hash,
                       [&lcm](const deepbin::grasp_candidates_t& reply) { lcm.publish(tx::kCandidatesChannel, &reply); });
  lcm.subscribeFunction(tx::kPileStateChannel, &forwardPileState, &server)
      ->setQueueCapacity(tx::kSubscriptionQueueCapacity);
  deepbin::supervisor::announceReady();  // database loaded and subscribed: it serves
  while (!tx::stopRequested()) lcm.handleTimeout(50);  // short, so a stop signal is seen quickly
  server.logSummary();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  PlannerOptions options;
  if (const std::optional<int> exit_code = parseCommandLine(argc, argv, options)) return *exit_code;
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = effectiveConfig(options);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_planner: " << e.what() << std::endl;
    return 2;
  }
  tx::installStopSignalHandlers();
  try {
    return serve(options, run_config);
  } catch (const std::exception& e) {
    spdlog::error("deepbin_planner: {}", e.what());
    return 1;
  }
}
