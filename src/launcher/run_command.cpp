// `deepbin run`, the main job: a DQN training (φ_local, an ensemble of 5 MLPs) in the
// background while the five baselines are evaluated, the trained network's evaluation, the
// comparison, the grasp database's figures and snapshots of the first greedy_highest episode,
// then runs/<UTC time>/report.md (run_report.hpp). `--trainings K` trains K networks one after
// another (the next beside the last one's evaluation): the criterion's "k of 3 training seeds"
// in one command.
#include "launcher/commands.hpp"

#include "evaluation/paper_ordering.hpp"
#include "launcher/effective_config.hpp"
#include "launcher/graspdb_cache.hpp"
#include "launcher/lcm_choice.hpp"
#include "launcher/progress_meter.hpp"
#include "launcher/results.hpp"
#include "launcher/run_report.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <iostream>
#include <regex>

namespace deepbin::launcher {
namespace {

namespace fs = std::filesystem;
namespace sv = deepbin::supervisor;
using Clock = std::chrono::steady_clock;

/// The main job trains an ensemble: 5 networks acting on their mean q beat greedy by Welch on
/// 500 episodes where single networks did not; it costs no wall time (the simulators are the
/// bottleneck).
constexpr int kRunEnsemble = 5;
/// The non-learning policies, in the paper's ordering (evaluation/paper_ordering.hpp).
const std::vector<std::string> kBaselines = paperOrderedPolicies();
/// lowest and random, far below every other policy (returns −9 and 0.8 against 3-6), are run on
/// at most this many episodes: their tests against the others are decided (t ≈ 9-10 for the dqn
/// at 100), and random's long episodes (15 pushes each) were a third of the job's CPU time.
constexpr long kWeakBaselineEpisodes = 100;
bool isWeakBaseline(const std::string& policy) { return policy == "lowest" || policy == "random"; }
/// The snapshots' replay plays the greedy_highest log this much faster than it was recorded:
/// the one episode rendered is at its start, so most of a real-time playback would be waiting.
constexpr const char* kReplaySpeed = "10";

long secondsSince(Clock::time_point t) {
  return static_cast<long>(std::chrono::duration<double>(Clock::now() - t).count());
}

std::string utcStamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y%m%dT%H%M%SZ", &utc);
  return text;
}

/// The grasp database's summary and histograms, and snapshots of the first greedy_highest
/// episode (replayed from its log), for the report; warnings only when they fail.
void runExtras(const LaunchContext& context, const fs::path& run_dir, const std::string& config) {
  const std::string cache = graspdbCachePath(context, "", config);
  fs::create_directories(run_dir / "graspdb");
  std::vector<std::string> argv{context.app("deepbin_graspdb"), "--cache", cache, "--json"};
  argv.insert(argv.end(), {"--config", config});
  if (runToEnd(context, "deepbin_graspdb", argv, (run_dir / "graspdb" / "graspdb.log").string(),
               (run_dir / "graspdb" / "summary.json").string()).success()) {
    const std::string stem = cache.substr(0, cache.size() - 4);  // without ".bin"
    for (const char* suffix : {"_histogram.png", "_histogram.csv"}) {
      std::error_code error;
      const fs::path from = stem + suffix;
      fs::copy_file(from, run_dir / "graspdb" / from.filename(), fs::copy_options::overwrite_existing, error);
    }
  } else {
    log("warning: grasp database summary failed (see " + (run_dir / "graspdb" / "graspdb.log").string() + ")");
  }
  if (fs::exists(run_dir / "greedy_highest" / "run.lcmlog")) {
    if (!runToEnd(context, "deepbin replay", {context.app("deepbin"), "replay", (run_dir / "greedy_highest").string(),
                                              "--episode", "0", "--speed", kReplaySpeed},
                  (run_dir / "replay.out").string()).success()) {
      log("warning: snapshots failed (see " + (run_dir / "replay.out").string() + ")");
    }
  }
}

/// What the report names as the config's source: the file (empty: every default) and the --set overrides.
std::string configSource(const RunOptions& o) {
  if (o.sets.empty()) return o.config;
  return fmt::format("{} with --set {}", o.config.empty() ? "the defaults" : o.config, fmt::join(o.sets, " --set "));
}

}  // namespace

int runMain(const LaunchContext& context, const RunOptions& o) {
  const std::string episodes = !o.episodes.empty() ? o.episodes : (o.quick ? "20" : "500");
  // (--quick: learning starts at 500 transitions)
  const std::string train_steps = !o.train_steps.empty() ? o.train_steps : (o.quick ? "800" : "30000");
  if (!std::regex_match(train_steps, std::regex("[1-9][0-9]*"))) {
    throw LaunchError("run: --train-steps '" + train_steps + "' is not a positive integer");
  }
  if (!std::regex_match(episodes, std::regex("[1-9][0-9]*"))) throw LaunchError("run: --episodes '" + episodes + "' is not a positive integer");
  if (!std::regex_match(o.seed, std::regex("[0-9]+"))) throw LaunchError("run: --seed '" + o.seed + "' is not a non-negative integer");
  const std::string trainings_text = o.trainings.empty() ? "1" : o.trainings;
  if (!std::regex_match(trainings_text, std::regex("[1-5]"))) {
    throw LaunchError("run: --trainings '" + trainings_text + "' is not one of 1-5");
  }
  if (!o.config.empty() && !fs::is_regular_file(o.config)) throw LaunchError("run: --config '" + o.config + "' is not a file");
  checkEffectiveConfig(o.config, o.sets);  // (before runs/<time>/ is made)
  // A short run cannot afford Table 1's 20 000-step ε schedule: ε reaches 0.1 at 3/4 of it.
  const std::int64_t steps = std::stoll(train_steps);
  const std::string eps_decay = std::to_string(steps * 3 / 4), lr_decay = train_steps;
  const auto started = Clock::now();
  const fs::path run_dir = context.root / "runs" / utcStamp();
  fs::create_directories(run_dir);
  // The effective config (file + --set), the --config of every training and evaluation.
  const std::string config = writeEffectiveConfig(run_dir / "config.toml", o.config, o.sets);
  const std::string graspdb_state =
      fs::exists(graspdbCachePath(context, "", config)) ? "cached (reused)" : "built on this run";

  // Trainings in the background (one at a time), evaluations in the foreground; each on a
  // private LCM URL of its own (also with LCM_DEFAULT_URL set: they must not share one bus, both
  // as worker 0).
  const int training_count = std::stoi(trainings_text);
  std::vector<Training> trainings;
  for (int i = 0; i < training_count; ++i) {
    Training t;
    t.seed = std::stoll(o.seed) + 1 + i;
    t.name = training_count == 1 ? "dqn" : fmt::format("dqn_s{}", t.seed);
    t.dir = run_dir / (t.name + "_train");
    trainings.push_back(t);
  }
  sv::Supervisor background(context.supervisorOptions());
  const auto startTraining = [&](const Training& t) {
    log(fmt::format("run: training {} (φ_local/MLP, ensemble of {}, seed {}) for {} steps in the background ({})",
                    t.name, kRunEnsemble, t.seed, train_steps, t.dir.string()));
    sv::ChildSpec train;
    train.name = "deepbin train " + t.name + " (background)";
    train.argv = {context.app("deepbin"), "train", "--features", "local", "--model", "mlp", "--steps", train_steps,
                  "--seed", std::to_string(t.seed), "--out", t.dir.string(), "--eval-episodes", "0",
                  "--epsilon-decay-steps", eps_decay, "--lr-decay-steps", lr_decay, "--ensemble",
                  std::to_string(kRunEnsemble), "--lcm-url", privateLcmUrl()};
    train.argv.insert(train.argv.end(), {"--config", config});
    train.log_path = (run_dir / (t.name + "_train.out")).string();
    train.service = false;
    train.progress_pipe = true;  // its agent's progress, passed on by the training's launcher
    return background.start(train);
  };

  std::vector<std::string> times, eval_dirs;
  const auto evaluate = [&](const std::string& policy, const std::string& name, const std::string& checkpoint) {
    const auto t0 = Clock::now();
    EvalOptions eval;
    eval.policy = policy;
    eval.checkpoint = checkpoint;
    eval.episodes = isWeakBaseline(policy) ? std::to_string(std::min(std::stol(episodes), kWeakBaselineEpisodes)) : episodes;
    eval.seed = o.seed;
    eval.config = config;
    eval.out = (run_dir / name).string();
    eval.lcm_url = privateLcmUrl();
    // One policy's evaluation is rendered live (its first episode), as the report shows it.
    eval.snapshots = policy == "greedy_highest";
    if (eval.snapshots) eval.snapshot_episode = "0";
    runEval(context, eval, false);
    eval_dirs.push_back(eval.out);
    times.push_back(fmt::format("{} {}", name, secondsSince(t0)));
  };
  sv::Supervisor::Id trainer = startTraining(trainings.front());
  for (const std::string& policy : kBaselines) evaluate(policy, policy, "");
  for (std::size_t i = 0; i < trainings.size(); ++i) {
    Training& t = trainings[i];
    const auto wait_started = Clock::now();
    ProgressMeter meter(training_count == 1 ? "run: training" : fmt::format("run: training {} ({}/{})", t.name, i + 1,
                                                                            training_count),
                        ::isatty(STDERR_FILENO) == 1);
    const auto show = [&] {
      for (const std::string& line : background.takeProgress(trainer)) {
        if (const std::optional<AgentProgress> p = parseAgentProgress(line)) meter.update(*p);
      }
    };
    show();
    const sv::ExitStatus status = background.waitExit(trainer, show);
    meter.finish();
    t.wait_s = secondsSince(wait_started);
    t.status = status.describe();
    t.ok = status.success() && fs::exists(t.dir / "checkpoint.bin");
    if (i + 1 < trainings.size()) trainer = startTraining(trainings[i + 1]);  // beside this one's evaluation
    if (t.ok) {
      try {
        evaluate("dqn", t.name, (t.dir / "checkpoint.bin").string());
      } catch (const sv::StopRequested&) {
        throw;  // SIGINT/SIGTERM: stop everything (the supervisors stop their children)
      } catch (const std::exception& e) {
        // One network's failed evaluation must not lose the others (or the baselines' report).
        t.status = std::string("its evaluation failed: ") + e.what();
        log(fmt::format("warning: evaluation of {} failed ({}); the report has no row of it", t.name, e.what()));
      }
    } else {
      log(fmt::format("warning: training {} failed ({}, see {}_train.out); the report has no evaluation of it", t.name,
                      t.status, (run_dir / t.name).string()));
    }
  }
  CompareOptions compare;
  compare.dirs = eval_dirs;
  compare.out = run_dir.string();
  runCompare(context, compare, true);
  runExtras(context, run_dir, config);
  ReportInput report{run_dir, episodes, o.seed, train_steps, configSource(o), graspdb_state, trainings, kRunEnsemble,
                     kWeakBaselineEpisodes, secondsSince(started), times};
  writeReport(context, report);
  log(fmt::format("run finished in {} s; report: {}", secondsSince(started), (run_dir / "report.md").string()));
  std::cout << readText(run_dir / "report.md") << std::flush;
  return 0;
}

}  // namespace deepbin::launcher
