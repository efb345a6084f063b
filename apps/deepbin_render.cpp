// deepbin_render: listens to a run's channels (pile states, actions, step results) and
// writes snapshot PNGs of every removal; the same live and on a replayed log. LCM handler
// -> SnapshotRecorder's bounded queue (dropping, never blocking) -> render thread.
#include "supervisor/child_channel.hpp"
#include "transport/process_control.hpp"
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "gripper/gripper.hpp"
#include "render/snapshot_recorder.hpp"
#include "sim/sim_config.hpp"
#include "transport/lcm_url.hpp"
#include "transport/messages.hpp"

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <csignal>
#include <iostream>

namespace {

using Clock = std::chrono::steady_clock;
namespace tx = deepbin::transport;


struct RenderOptions {
  std::string lcm_url;
  bool allow_off_host = false;
  std::string catalog_dir;
  std::string config_path;  // the run's config file (TOML); empty: every default
  std::string out_dir;
  std::string view = "oblique";
  int width_px = 640, height_px = 480;
  std::size_t queue_capacity = 16;
  double idle_exit_s = 0.0;  // 0: never
  std::int64_t episode = -1;
};

/// Decodes each message, checks it against the catalog and hands it to the recorder.
class RenderListener {
 public:
  RenderListener(deepbin::render::SnapshotRecorder& recorder, const deepbin::Catalog& catalog,
                 const deepbin::CrateConfig& crate)
      : recorder_(recorder), catalog_hash_(catalog.hash()),
        limits_(tx::limitsFor(static_cast<int>(catalog.items.size()), crate)) {}
  void onPileState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    last_message_ = Clock::now();
    auto decoded = tx::decodeMessage<deepbin::pile_state_t>(*rbuf, limits_);
    if (!decoded) return reject("pile state", decoded.error);
    if (static_cast<std::uint64_t>(decoded.message->catalog_hash) != catalog_hash_) {
      if (++catalog_mismatches_ == 1) {
        spdlog::error("pile state with catalog hash {:016x}, but --catalog gives {:016x}: not rendered "
                      "(start deepbin_render with the run's --catalog)",
                      static_cast<std::uint64_t>(decoded.message->catalog_hash), catalog_hash_);
      }
      return;
    }
    recorder_.onPileState(decoded.message->worker_id, tx::fromMessage(*decoded.message, limits_));
  }
  void onAction(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    last_message_ = Clock::now();
    auto decoded = tx::decodeMessage<deepbin::grasp_action_t>(*rbuf, limits_);
    if (!decoded) return reject("action", decoded.error);
    const auto& m = *decoded.message;
    recorder_.onAction(m.worker_id, m.episode_id, m.step_index, tx::fromMessage(m, limits_));
  }
  void onStepResult(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    last_message_ = Clock::now();
    auto decoded = tx::decodeMessage<deepbin::step_result_t>(*rbuf, limits_);
    if (!decoded) return reject("step result", decoded.error);
    const auto& m = *decoded.message;
    recorder_.onStepResult(m.worker_id, m.episode_id, m.step_index, tx::fromMessage(m, limits_));
  }
  /// Any message on any channel (e.g. LCM_SELF_TEST of a replayed log) counts as activity.
  void onAnyMessage(const lcm::ReceiveBuffer*, const std::string&) { last_message_ = Clock::now(); }
  Clock::time_point lastMessage() const { return last_message_; }
  std::int64_t rejected() const { return rejected_; }
  std::int64_t catalogMismatches() const { return catalog_mismatches_; }

 private:
  void reject(const char* what, const std::string& error) {
    const std::int64_t n = ++rejected_;
    if (n <= 10 || (n & (n - 1)) == 0) spdlog::warn("malformed {} ignored (#{}): {}", what, n, error);
  }
  deepbin::render::SnapshotRecorder& recorder_;
  std::uint64_t catalog_hash_;
  tx::ValidationLimits limits_;
  Clock::time_point last_message_ = Clock::now();
  std::int64_t rejected_ = 0, catalog_mismatches_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  RenderOptions options;
  CLI::App app{"deepbin_render: snapshots of every removal of a run (live or from lcm-logplayer)"};
  app.add_option("--lcm-url", options.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)");
  app.add_flag("--allow-off-host", options.allow_off_host, "accept a udpm URL with ttl != 0 (traffic may leave this host)");
  app.add_option("--catalog", options.catalog_dir, "the run's catalog folder (empty: built-in catalog)");
  app.add_option("--out", options.out_dir, "folder for the snapshots, index.md and render_summary.json")->required();
  app.add_option("--view", options.view, "camera")->check(CLI::IsMember({"oblique", "top"}));
  app.add_option("--width", options.width_px, "image width [px]")->check(CLI::Range(16, 4096));
  app.add_option("--height", options.height_px, "image height [px]")->check(CLI::Range(16, 4096));
  app.add_option("--queue", options.queue_capacity, "removals waiting to be rendered before new ones are dropped")
      ->check(CLI::Range(1, 100000));
  app.add_option("--idle-exit-s", options.idle_exit_s, "exit after this long without a message (0: never)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--episode", options.episode, "render only this episode (default: all)");
  app.add_option("--config", options.config_path, "the run's config file (TOML; default: every default): catalog "
                 "options, crate and gripper as the simulator uses them");
  CLI11_PARSE(app, argc, argv);
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = deepbin::loadRunConfigOrDefaults(options.config_path);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_render: " << e.what() << std::endl;
    return 2;
  }

  tx::installStopSignalHandlers();
  try {
    const tx::ResolvedLcmUrl url = tx::resolveLcmUrl(options.lcm_url, options.allow_off_host);
    // The same catalog, with the same items left out, as deepbin_sim: ids index it.
    deepbin::Catalog catalog = deepbin::loadRunCatalog(options.catalog_dir, run_config);
    const deepbin::SimConfig& sim_config = run_config.sim;

    deepbin::render::RecorderOptions recorder_options;
    recorder_options.out_dir = options.out_dir;
    recorder_options.view = deepbin::render::cameraViewFromString(options.view);
    recorder_options.width_px = options.width_px;
    recorder_options.height_px = options.height_px;
    recorder_options.queue_capacity = options.queue_capacity;
    recorder_options.only_episode = options.episode;
    deepbin::render::SnapshotRecorder recorder(catalog, sim_config.crate, run_config.gripper,
                                               recorder_options);
    lcm::LCM lcm(url.url);
    if (!lcm.good()) {
      spdlog::error("cannot open LCM at '{}' (from {})", url.url, url.source);
      return 1;
    }
    RenderListener listener(recorder, catalog, sim_config.crate);
    lcm.subscribe(tx::kPileStateChannel, &RenderListener::onPileState, &listener);
    lcm.subscribe(tx::kActionChannel, &RenderListener::onAction, &listener);
    lcm.subscribe(tx::kStepResultChannel, &RenderListener::onStepResult, &listener);
    lcm.subscribe(".*", &RenderListener::onAnyMessage, &listener);
    spdlog::info("listening on '{}' (from {}), {} catalog items (hash {:016x}), snapshots to {}", url.url, url.source,
                 catalog.items.size(), catalog.hash(), options.out_dir);
    deepbin::supervisor::announceReady();  // subscribed

    const char* reason = "signal";
    while (!tx::stopRequested()) {
      lcm.handleTimeout(50);
      if (options.idle_exit_s > 0.0 &&
          std::chrono::duration<double>(Clock::now() - listener.lastMessage()).count() > options.idle_exit_s) {
        reason = "idle";
        break;
      }
    }
    recorder.finish();
    const deepbin::render::RecorderStats s = recorder.stats();
    spdlog::info("stopping ({}): {} removals seen, {} rendered, {} dropped (queue full), {} without their state, "
                 "{} images, {} episodes, {} malformed messages, {} with another catalog",
                 reason, s.removals_seen, s.removals_rendered, s.removals_dropped, s.removals_missing_state,
                 s.images_written, s.episodes_finalized, listener.rejected(), listener.catalogMismatches());
    return s.render_failures > 0 ? 1 : 0;
  } catch (const std::exception& e) {
    spdlog::error("deepbin_render: {}", e.what());
    return 1;
  }
}
