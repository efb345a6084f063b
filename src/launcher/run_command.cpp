// `deepbin run`, the main job: a DQN training (φ_local, an ensemble of 5 MLPs) in the
// background while the five baselines are evaluated, the trained network's evaluation, the
// comparison, the grasp database's figures, snapshots of the first greedy_highest episode
// and runs/<UTC time>/report.md, filled from the results read as typed structs.
#include "launcher/commands.hpp"
#include "files/atomic_file.hpp"

#include "launcher/graspdb_cache.hpp"
#include "launcher/lcm_choice.hpp"
#include "launcher/progress_meter.hpp"
#include "launcher/results.hpp"

#include <fmt/format.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>

namespace deepbin::launcher {
namespace {

namespace fs = std::filesystem;
namespace sv = deepbin::supervisor;
using Clock = std::chrono::steady_clock;

/// The main job trains an ensemble: 5 networks acting on their mean q beat greedy by Welch on
/// 500 episodes where single networks did not; it costs no wall time (the simulators are the
/// bottleneck).
constexpr int kRunEnsemble = 5;
const std::vector<std::string> kBaselines = {"lowest", "random", "greedy", "greedy_highest", "highest"};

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

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::optional<nlohmann::json> readJsonIfAny(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return std::nullopt;
  return j;
}

/// A number with `decimals`, or "n/a" (null, missing, not a number).
std::string number(const nlohmann::json& j, const char* key, int decimals) {
  if (!j.contains(key) || !j.at(key).is_number()) return "n/a";
  return fmt::format("{:.{}f}", j.at(key).get<double>(), decimals);
}

std::string integer(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j.at(key).is_number()) return "n/a";
  return fmt::format("{}", j.at(key).get<std::int64_t>());
}

/// Files in `dir` whose names end with `suffix`, sorted (what `ls dir/*suffix` lists).
std::vector<fs::path> filesEnding(const fs::path& dir, const std::string& suffix) {
  std::vector<fs::path> found;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(dir, error)) {
    const std::string name = entry.path().filename().string();
    if (name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      found.push_back(entry.path());
    }
  }
  std::sort(found.begin(), found.end());
  return found;
}

/// The cycle times behind picks/h from a summary's robot_time_model; empty when absent.
std::string robotTimeCycles(const nlohmann::json& summary) {
  if (!summary.contains("robot_time_model") || !summary.at("robot_time_model").is_object()) return "";
  const nlohmann::json& m = summary.at("robot_time_model");
  double v[8];
  const char* keys[8] = {"sense_plan_s", "approach_s", "close_s", "lift_s", "place_s", "return_s", "push_s", "retreat_s"};
  for (int i = 0; i < 8; ++i) {
    if (!m.contains(keys[i]) || !m.at(keys[i]).is_number()) return "";
    v[i] = m.at(keys[i]).get<double>();
  }
  return fmt::format("successful grasp {:g} s (sense/plan {:g} + approach {:g} + close {:g} + lift {:g} + place {:g} + "
                     "return {:g}), failed grasp {:g} s (no place, no return), push {:g} s (sense/plan + approach + "
                     "push {:g} + retreat {:g})",
                     v[0] + v[1] + v[2] + v[3] + v[4] + v[5], v[0], v[1], v[2], v[3], v[4], v[5], v[0] + v[1] + v[2] + v[3],
                     v[0] + v[1] + v[6] + v[7], v[6], v[7]);
}

/// "grasp database: ..." as the first evaluation's planner logged it (for the report).
std::string graspdbLogLine(const fs::path& run_dir) {
  std::vector<fs::path> logs;
  for (const auto& entry : fs::directory_iterator(run_dir)) {
    if (fs::exists(entry.path() / "planner.log")) logs.push_back(entry.path() / "planner.log");
  }
  std::sort(logs.begin(), logs.end());
  for (const fs::path& log_file : logs) {
    std::ifstream in(log_file);
    std::string line;
    while (std::getline(in, line)) {
      const std::size_t at = line.find("grasp database: ");
      if (at != std::string::npos) return line.substr(at);
    }
  }
  return "";
}

std::string gitShortHead(const LaunchContext& context) {
  const std::string out = (fs::temp_directory_path() / fmt::format("deepbin_git_{}.txt", ::getpid())).string();
  std::string head = "unknown";
  try {
    if (runToEnd(context, "git", {"/usr/bin/git", "-C", context.root.string(), "rev-parse", "--short", "HEAD"}, "/dev/null",
                 out).success()) {
      std::string text = readText(out);
      while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
      if (!text.empty()) head = text;
    }
  } catch (const std::runtime_error&) {
  }
  fs::remove(out);
  return head;
}

struct ReportInput {
  fs::path run_dir;
  std::string episodes, seed, train_steps, config, graspdb_state;
  bool training_ok = false;
  std::string train_status;  // how the training ended ("exit status 0", ...)
  long total_s = 0, train_wait_s = 0;
  std::vector<std::string> times;  // "policy seconds"
};

void writeReport(const LaunchContext& context, const ReportInput& in) {
  const fs::path& dir = in.run_dir;
  std::ostringstream r;
  r << "# deepbin run " << dir.filename().string() << "\n\n";
  r << "Built-in catalog, git " << gitShortHead(context) << ", " << availableCores() << " cores,\n";
  r << "finished in " << in.total_s << " s. Grasp database: " << in.graspdb_state << "\n";
  r << "(" << graspdbLogLine(dir) << ").\n";
  r << "Run config: [config.toml](config.toml) (" << (in.config.empty() ? "every default" : "from " + in.config) << ").\n";
  r << "The default action space: grasps approached straight down or tilted up to 30 deg, and pushes;\n"
       "the gripper (fingers, palm, wrist stub) is checked against every other item and the crate along\n"
       "its whole approach. The seed's top-down MDP is configs/seed_honest.toml, the seed's own code\n"
       "configs/seed_code.toml (docs/bin_clearing.md, docs/seed_code.md).\n\n";
  r << "## Policies\n\n";
  r << in.episodes << " episodes per policy, evaluation seed " << in.seed << " (the same piles for every policy). Return =\n"
    << "discounted (γ = 0.9) total reward per episode; ci95 = Student-t 95% interval of the mean. The\n"
       "paper's values are its average total reward over 500 episodes (Table 2). Welch's test is the\n"
       "criterion; the paired test (same piles, matched by worker and episode) is shown beside it.\n\n";
  r << "Clearing the bin (VPG's and Dex-Net 4.0's metrics, beside the return): clearance = items removed /\n"
       "items in the crate at reset (mean ± ci95 over episodes); grasp success = removals / grasp attempts;\n"
       "action efficiency = removals / actions (grasps and pushes); fell out and pushes per episode; picks/h =\n"
       "3600 × removals / simulated robot time (all ratios over all episodes of a policy), from the\n";
  std::string cycles;
  std::vector<fs::path> summaries;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (fs::exists(entry.path() / "summary.json")) summaries.push_back(entry.path() / "summary.json");
  }
  std::sort(summaries.begin(), summaries.end());
  if (!summaries.empty()) {
    if (const auto first = readJsonIfAny(summaries.front())) cycles = robotTimeCycles(*first);
  }
  r << (cycles.empty() ? "[metrics] time model of config.toml.\n" : "[metrics] time model of config.toml: " + cycles + ".\n");
  r << "\n" << readText(dir / "compare.md") << "\n";
  if (fs::exists(dir / "compare.png")) r << "![mean return per policy](compare.png)\n\n";
  std::string times;
  for (const std::string& t : in.times) times += (times.empty() ? "" : " ") + t;
  r << "Wall time per evaluation [s]: " << times << ".\n\n";
  r << "## Training (DQN, φ_local, an ensemble of " << kRunEnsemble << " MLPs 200-10)\n\n";
  const fs::path train_dir = dir / "dqn_train";
  const std::optional<nlohmann::json> train_summary = readJsonIfAny(train_dir / "train_summary.json");
  if (in.training_ok && train_summary) {
    std::string last;
    {
      std::ifstream curve(train_dir / "curve.csv");
      for (std::string line; std::getline(curve, line);) {
        if (!line.empty()) last = line;
      }
    }
    r << in.train_steps << " environment steps (ε 1 → 0.1 over the first 3/4, learning rate 0.0025 → 0.00005;\n"
      << "Table 1 otherwise; squared TD error; " << kRunEnsemble << " networks, each with its own initialisation, target network\n"
      << "and batches from the one replay, acting on their mean q), training seed " << std::stoll(in.seed) + 1
      << " (piles different from the evaluation's),\n"
      << integer(*train_summary, "episodes") << " episodes in " << number(*train_summary, "wall_s", 0) << " s\n"
      << "(the run waited " << in.train_wait_s << " s for it after the baselines). Last curve row (episode, step, return,\n"
      << "running average, ε, loss): `" << last << "`. The `dqn` row above is the final network, greedy.\n"
      << "One training's result: across trainings the return varies by about ±0.05. Three trainings\n"
      << "(seeds 2-4, `./deepbin train --features local --model mlp --steps 30000 --seed S --ensemble 5\n"
      << "--epsilon-decay-steps 22500 --lr-decay-steps 30000`, Double DQN) against the baselines on\n"
      << "the same 500 piles: docs/results/2026-12-17-bin-clearing.md.\n\n";
    if (fs::exists(train_dir / "curve.png")) r << "![learning curve](dqn_train/curve.png)\n";
  } else {
    r << "Training failed (" << in.train_status << "); see `train.out` and `dqn_train/agent.log`.\n";
  }
  r << "\n## Grasp database and snapshots\n\n";
  if (const auto graspdb = readJsonIfAny(dir / "graspdb" / "summary.json")) {
    r << integer(*graspdb, "grasps") << " grasps on " << integer(*graspdb, "items") << " items,\n"
      << "FC90 = " << number(*graspdb, "fc90", 4) << ", fraction of antipodal candidates with FC > 0.001:\n"
      << number(*graspdb, "fraction_fc_above_0_001", 3) << ".\n\n";
  }
  const std::vector<fs::path> histograms = filesEnding(dir / "graspdb", "_histogram.png");
  if (!histograms.empty()) r << "![grasp quality and p_g](graspdb/" << histograms.front().filename().string() << ")\n\n";
  const fs::path snapshots = dir / "greedy_highest" / "snapshots";
  if (fs::exists(snapshots / "index.md")) {
    r << "Snapshots of the first greedy_highest episode, rendered live while it ran (before/after each\n"
         "removal, contact sheet, animation): [greedy_highest/snapshots/index.md](greedy_highest/snapshots/index.md);\n"
         "the same episode replayed from its log: [greedy_highest/replay_snapshots/index.md](greedy_highest/replay_snapshots/index.md).\n";
    if (const auto render = readJsonIfAny(snapshots / "render_summary.json")) {
      r << integer(*render, "removals_rendered") << " removals rendered live, " << integer(*render, "removals_dropped")
        << " dropped.\n";
    }
    const std::vector<fs::path> sheets = filesEnding(snapshots, "_sheet.png");
    if (!sheets.empty()) {
      r << "\n![episode contact sheet](greedy_highest/snapshots/" << sheets.front().filename().string() << ")\n";
    }
    r << "\n";
  }
  r << "Per-episode rows: `<policy>/episodes.csv`; LCM traffic: `<policy>/run.lcmlog`; statistics:\n"
       "`compare.json`.\n";
  try {
    writeFileAtomically(dir / "report.md", r.str());
  } catch (const FileError& e) {
    throw LaunchError(e.what());
  }
}

/// The grasp database's summary and histograms, and snapshots of the first greedy_highest
/// episode (replayed from its log), for the report; warnings only when they fail.
void runExtras(const LaunchContext& context, const fs::path& run_dir, const std::string& config) {
  const std::string cache = graspdbCachePath(context, "", config);
  fs::create_directories(run_dir / "graspdb");
  std::vector<std::string> argv{context.app("deepbin_graspdb"), "--cache", cache, "--json"};
  if (!config.empty()) argv.insert(argv.end(), {"--config", config});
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
                                              "--episode", "0"}, (run_dir / "replay.out").string()).success()) {
      log("warning: snapshots failed (see " + (run_dir / "replay.out").string() + ")");
    }
  }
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
  if (!o.config.empty() && !fs::is_regular_file(o.config)) throw LaunchError("run: --config '" + o.config + "' is not a file");
  // A short run cannot afford Table 1's 20 000-step ε schedule: ε reaches 0.1 at 3/4 of it.
  const std::int64_t steps = std::stoll(train_steps);
  const std::string eps_decay = std::to_string(steps * 3 / 4), lr_decay = train_steps;
  const auto started = Clock::now();
  const fs::path run_dir = context.root / "runs" / utcStamp();
  fs::create_directories(run_dir);
  {
    std::vector<std::string> argv{context.app("deepbin_sim")};
    if (!o.config.empty()) argv.insert(argv.end(), {"--config", o.config});
    argv.insert(argv.end(), {"--dump-config", (run_dir / "config.toml").string()});
    if (!runToEnd(context, "deepbin_sim --dump-config", argv, "").success()) {
      throw LaunchError("bad config file '" + o.config + "' (see above)");
    }
  }
  const std::string graspdb_state =
      fs::exists(graspdbCachePath(context, "", o.config)) ? "cached (reused)" : "built on this run";

  // Training in the background, baselines in the foreground; each on a private LCM URL of its
  // own (also with LCM_DEFAULT_URL set: they must not share one bus, both as worker 0).
  const fs::path train_dir = run_dir / "dqn_train";
  log(fmt::format("run: training φ_local/MLP (ensemble of {}) for {} steps in the background ({})", kRunEnsemble,
                  train_steps, train_dir.string()));
  sv::Supervisor background(context.supervisorOptions());
  sv::ChildSpec train;
  train.name = "deepbin train (background)";
  train.argv = {context.app("deepbin"), "train", "--features", "local", "--model", "mlp", "--steps", train_steps,
                "--seed", std::to_string(std::stoll(o.seed) + 1), "--out", train_dir.string(), "--eval-episodes", "0",
                "--epsilon-decay-steps", eps_decay, "--lr-decay-steps", lr_decay, "--ensemble", std::to_string(kRunEnsemble),
                "--lcm-url", privateLcmUrl()};
  if (!o.config.empty()) train.argv.insert(train.argv.end(), {"--config", o.config});
  train.log_path = (run_dir / "train.out").string();
  train.service = false;
  train.progress_pipe = true;  // its agent's progress, passed on by the training's launcher
  const sv::Supervisor::Id trainer = background.start(train);

  std::vector<std::string> times, eval_dirs;
  const auto evaluate = [&](const std::string& policy, const std::string& checkpoint) {
    const auto t0 = Clock::now();
    EvalOptions eval;
    eval.policy = policy;
    eval.checkpoint = checkpoint;
    eval.episodes = episodes;
    eval.seed = o.seed;
    eval.config = o.config;
    eval.out = (run_dir / policy).string();
    eval.lcm_url = privateLcmUrl();
    // One policy's evaluation is rendered live (its first episode), as the report shows it.
    eval.snapshots = policy == "greedy_highest";
    if (eval.snapshots) eval.snapshot_episode = "0";
    runEval(context, eval, false);
    eval_dirs.push_back(eval.out);
    times.push_back(fmt::format("{} {}", policy, secondsSince(t0)));
  };
  for (const std::string& policy : kBaselines) evaluate(policy, "");
  const auto wait_started = Clock::now();
  ProgressMeter meter("run: training", ::isatty(STDERR_FILENO) == 1);
  const auto show = [&] {
    for (const std::string& line : background.takeProgress(trainer)) {
      if (const std::optional<AgentProgress> p = parseAgentProgress(line)) meter.update(*p);
    }
  };
  show();
  const sv::ExitStatus train_status = background.waitExit(trainer, show);
  meter.finish();
  const long train_wait_s = secondsSince(wait_started);
  const bool training_ok = train_status.success() && fs::exists(train_dir / "checkpoint.bin");
  if (training_ok) {
    evaluate("dqn", (train_dir / "checkpoint.bin").string());
  } else {
    log(fmt::format("warning: training failed ({}, see {}); the report has the baselines only", train_status.describe(),
                    train.log_path));
  }
  CompareOptions compare;
  compare.dirs = eval_dirs;
  compare.out = run_dir.string();
  runCompare(context, compare, true);
  runExtras(context, run_dir, o.config);
  ReportInput report{run_dir,     episodes,    o.seed, train_steps, o.config, graspdb_state, training_ok,
                     train_status.describe(), secondsSince(started), train_wait_s, times};
  writeReport(context, report);
  log(fmt::format("run finished in {} s; report: {}", secondsSince(started), (run_dir / "report.md").string()));
  std::cout << readText(run_dir / "report.md") << std::flush;
  return 0;
}

}  // namespace deepbin::launcher
