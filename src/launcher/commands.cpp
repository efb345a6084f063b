// eval, train, compare, replay and spy (see commands.hpp): the children each command starts,
// in order, and what is written where.
#include "launcher/commands.hpp"

#include "launcher/effective_config.hpp"
#include "launcher/graspdb_cache.hpp"
#include "launcher/lcm_choice.hpp"
#include "launcher/progress_meter.hpp"
#include "launcher/run_processes.hpp"
#include "launcher/results.hpp"
#include "supervisor/stop_signals.hpp"
#include "supervisor/supervisor.hpp"
#include "files/tool_paths.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <optional>
#include <regex>
#include <sstream>
#include <string_view>
#include <thread>

namespace deepbin::launcher {
namespace {

namespace fs = std::filesystem;
namespace sv = deepbin::supervisor;


bool matches(const std::string& text, const char* pattern) { return std::regex_match(text, std::regex(pattern)); }
bool isPositiveInteger(const std::string& text) { return matches(text, "[1-9][0-9]*"); }
bool isNonNegativeInteger(const std::string& text) { return matches(text, "[0-9]+"); }
bool isFile(const std::string& path) { return fs::is_regular_file(path); }
bool isDirectory(const std::string& path) { return fs::is_directory(path); }

std::string evalUsage() {
  return fmt::format("usage: deepbin eval --policy {} [--episodes N (500)] --seed S [--catalog DIR] [--checkpoint F (dqn)] "
                     "[--items N] [--config FILE] [--lcm-url URL] [--workers N (cores)] --out DIR", kPolicies);
}

/// The whole file, for printing summary.json as it is.
std::string readWhole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LaunchError("cannot read '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

sv::ExitStatus runToEnd(const LaunchContext& context, const std::string& name, const std::vector<std::string>& argv,
                        const std::string& log_path, const std::string& stdout_path) {
  sv::Supervisor supervisor(context.supervisorOptions());
  sv::ChildSpec spec;
  spec.name = name;
  spec.argv = argv;
  spec.log_path = log_path;
  spec.stdout_path = stdout_path;
  spec.service = false;
  return supervisor.waitExit(supervisor.start(spec));
}

namespace {


/// Writes the effective run config (the config file, or the defaults, with the --set
/// overrides, then the sim options such as --items by deepbin_sim --dump-config) as
/// out/config.toml; returns its path, the --config of every child of the command.
std::string writeRunConfig(const LaunchContext& context, const fs::path& out, const std::string& config,
                           const std::vector<std::string>& sets, std::vector<std::string> sim_args) {
  const std::string path = writeEffectiveConfig(out / "config.toml", config, sets);
  std::vector<std::string> argv{context.app("deepbin_sim")};
  argv.insert(argv.end(), sim_args.begin(), sim_args.end());
  argv.insert(argv.end(), {"--config", path, "--dump-config", path});
  if (!runToEnd(context, "deepbin_sim --dump-config", argv, "").success()) {
    throw LaunchError("bad config file '" + config + "' (see above)");
  }
  return path;
}

int workerCount(const std::string& workers) { return workers.empty() ? availableCores() : std::stoi(workers); }

/// The learning curve DIR/curve.csv as DIR/curve.png (gnuplot); a warning when it fails.
void plotCurve(const LaunchContext& context, const fs::path& dir, const std::string& title) {
  if (!fs::exists(dir / "curve.csv")) {
    log("warning: no " + (dir / "curve.csv").string() + " to plot");
    return;
  }
  const std::string script = fmt::format(
      "set terminal pngcairo size 900,520 font ',11'\n"
      "set output '{0}/curve.png'\n"
      "set datafile separator ','\n"
      "set key autotitle columnhead bottom right\n"
      "set xlabel 'training steps'\n"
      "set ylabel 'discounted return per episode (γ = 0.9)'\n"
      "set title '{1}'\n"
      "set grid\n"
      "plot '{0}/curve.csv' using 2:3 with points pt 7 ps 0.3 lc rgb '#bbbbbb' title 'episode return', \\\n"
      "     '' using 2:4 with lines lw 2 lc rgb '#cc3311' title 'running average (250 episodes)'\n",
      dir.string(), title);
  char script_path[] = "/tmp/deepbin_curve_XXXXXX.gp";
  const int fd = ::mkstemps(script_path, 3);
  if (fd < 0) {
    log("warning: cannot write a gnuplot script in /tmp; no curve.png");
    return;
  }
  const bool written = ::write(fd, script.data(), script.size()) == static_cast<ssize_t>(script.size());
  ::close(fd);
  bool ok = false;
  try {
    ok = written && runToEnd(context, "gnuplot", {resolveDebianTool("gnuplot", "gnuplot-nox"), script_path},
                             (dir / "gnuplot.log").string()).success();
  } catch (const LaunchError&) {
    ::unlink(script_path);
    throw;
  } catch (const std::runtime_error& e) {
    log(std::string("warning: ") + e.what());
  }
  ::unlink(script_path);
  if (!ok) log("warning: gnuplot failed (see " + (dir / "gnuplot.log").string() + ")");
}

/// deepbin_render live on the run's bus, before any simulator publishes: the before/after
/// PNG of every removal, contact sheets and animations into out/snapshots (a queue that holds
/// every removal of a run, so none is dropped at full speed). Waited for until subscribed.
sv::Supervisor::Id startLiveRenderer(const LaunchContext& context, RunProcesses& run, const fs::path& out,
                                     const std::string& catalog, const std::string& episode) {
  const fs::path dir = out / "snapshots";
  fs::remove_all(dir);
  fs::create_directories(dir);
  sv::ChildSpec render;
  render.name = "deepbin_render";
  render.argv = {context.app("deepbin_render"), "--lcm-url", run.url(), "--out", dir.string(), "--view", "oblique",
                 "--queue", "100000", "--config", (out / "config.toml").string()};
  if (!catalog.empty()) render.argv.insert(render.argv.end(), {"--catalog", catalog});
  if (!episode.empty()) render.argv.insert(render.argv.end(), {"--episode", episode});
  render.log_path = (dir / "render.log").string();
  render.ready_pipe = true;
  const sv::Supervisor::Id id = run.supervisor().start(render);
  run.supervisor().waitReady(id, 60.0);
  return id;
}

/// Stops the live renderer (SIGTERM: it renders what is queued, writes its pages and exits)
/// and reports what render_summary.json says was rendered and dropped.
void finishLiveRenderer(RunProcesses& run, sv::Supervisor::Id renderer, const fs::path& out) {
  run.supervisor().sendSignal(renderer, SIGTERM);
  const sv::ExitStatus status = run.supervisor().waitExit(renderer);
  const fs::path dir = out / "snapshots";
  if (!status.success()) {
    std::cerr << run.logTail(renderer);
    throw LaunchError("snapshots: deepbin_render exited with " + status.describe() + " (log: " +
                      (dir / "render.log").string() + ")");
  }
  const nlohmann::json summary = nlohmann::json::parse(readWhole((dir / "render_summary.json").string()));
  const int rendered = summary.value("removals_rendered", 0), dropped = summary.value("removals_dropped", 0);
  log(fmt::format("snapshots: {} removals rendered, {} dropped: {}", rendered, dropped, (dir / "index.md").string()));
  if (dropped > 0) log(fmt::format("warning: the live renderer dropped {} removals (see {})", dropped, dir.string()));
}

}  // namespace

void checkEvalOptions(const EvalOptions& o, bool check_files) {
  if (o.policy.empty() || o.seed.empty() || o.out.empty()) {
    throw LaunchError(evalUsage() + "\neval: --policy, --seed and --out are required");
  }
  const std::string policies = std::string("|") + kPolicies + "|";
  if (policies.find("|" + o.policy + "|") == std::string::npos) {
    throw LaunchError("eval: --policy '" + o.policy + "' is not one of: lowest, highest, random, greedy, greedy_highest, dqn");
  }
  if (!isPositiveInteger(o.episodes)) throw LaunchError("eval: --episodes '" + o.episodes + "' is not a positive integer");
  if (!o.workers.empty() && !isPositiveInteger(o.workers)) {
    throw LaunchError("eval: --workers '" + o.workers + "' is not a positive integer");
  }
  if (!isNonNegativeInteger(o.seed)) throw LaunchError("eval: --seed '" + o.seed + "' is not a non-negative integer");
  if (!o.items.empty() && !isPositiveInteger(o.items)) throw LaunchError("eval: --items '" + o.items + "' is not a positive integer");
  if (!o.snapshot_episode.empty() && !(o.snapshots && isNonNegativeInteger(o.snapshot_episode))) {
    throw LaunchError("eval: --snapshot-episode '" + o.snapshot_episode + "' needs --snapshots and a non-negative integer");
  }
  if (!o.catalog.empty() && !isDirectory(o.catalog)) throw LaunchError("eval: --catalog '" + o.catalog + "' is not a directory");
  if (!o.config.empty() && !isFile(o.config)) throw LaunchError("eval: --config '" + o.config + "' is not a file");
  if (o.policy == "dqn") {
    if (o.checkpoint.empty()) throw LaunchError("eval: --policy dqn needs --checkpoint FILE");
    if (check_files && !isFile(o.checkpoint)) throw LaunchError("eval: --checkpoint '" + o.checkpoint + "' is not a file");
  } else if (!o.checkpoint.empty()) {
    throw LaunchError("eval: --checkpoint is only for --policy dqn");
  }
}

int runEval(const LaunchContext& context, const EvalOptions& o, bool print_summary) {
  checkEvalOptions(o);
  const int workers = workerCount(o.workers);
  const std::string url = chooseLcmUrl(o.lcm_url, UrlFallback::Private);
  const fs::path out(o.out);
  fs::create_directories(out);
  std::vector<std::string> sim_args{"--lcm-url", url, "--seed", o.seed};
  if (!o.catalog.empty()) sim_args.insert(sim_args.end(), {"--catalog", o.catalog});
  if (!o.items.empty()) sim_args.insert(sim_args.end(), {"--items", o.items});
  const std::string config = writeRunConfig(context, out, o.config, o.sets, sim_args);
  sim_args.insert(sim_args.end(), {"--config", config});
  std::vector<std::string> agent_args{"--lcm-url", url, "--policy", o.policy, "--episodes", o.episodes,
                                      "--seed", o.seed, "--out", o.out, "--config", config};
  if (workers > 1) agent_args.insert(agent_args.end(), {"--workers", std::to_string(workers)});
  if (!o.checkpoint.empty()) agent_args.insert(agent_args.end(), {"--checkpoint", o.checkpoint});
  if (!o.catalog.empty()) agent_args.insert(agent_args.end(), {"--catalog", o.catalog});  // (dqn: size and hash)
  log(fmt::format("eval {}: {} episodes, seed {}, {} worker(s), LCM '{}', output in {}", o.policy, o.episodes, o.seed,
                  workers, url, o.out));

  RunProcesses run(context, url);
  run.startLogger((out / "run.lcmlog").string(), out);
  std::optional<sv::Supervisor::Id> renderer;
  if (o.snapshots) renderer = startLiveRenderer(context, run, out, o.catalog, o.snapshot_episode);
  // The oracles need no candidates; every other policy chooses among the planner's.
  const bool with_planner = o.policy != "lowest" && o.policy != "highest";
  run.startWorkers(workers, with_planner, o.catalog, config, out, sim_args);
  const sv::ExitStatus status = run.runAgent(agent_args, (out / "agent.log").string(), false, "eval " + o.policy);
  if (!run.loggerRunning()) log("warning: lcm-logger stopped early (see " + (out / "lcm-logger.log").string() + ")");
  if (!status.success()) {
    std::string tails = run.logTail(*run.agent());
    if (!run.sims().empty()) tails += run.logTail(run.sims().front());
    if (!run.planners().empty()) tails += run.logTail(run.planners().front());
    run.supervisor().stopAll();
    std::cerr << tails;
    throw LaunchError(fmt::format("eval {}: deepbin_agent exited with {} (logs in {})", o.policy, status.describe(), o.out));
  }
  if (renderer) finishLiveRenderer(run, *renderer, out);
  run.supervisor().stopAll();
  const std::string summary_path = (out / "summary.json").string();
  const RunSummary summary = readRunSummary(summary_path);
  log(fmt::format("eval {}: {} episodes, mean return {:.3f} ± {}, {:.1f} s", summary.policy, summary.episodes,
                  summary.mean_return, summary.ci95 ? fmt::format("{:.3f}", *summary.ci95) : "n/a", summary.wall_s));
  if (print_summary) std::cout << readWhole(summary_path) << std::flush;
  return 0;
}

void checkTrainOptions(const TrainOptions& o, bool check_files) {
  const std::string usage =
      "usage: deepbin train --features simple|complete|stack|pile|local --model mlp|linear --steps K --out DIR [--resume] "
      "[--seed S (2)] [--catalog DIR] [--eval-episodes N (500)] [--eval-seed S (1)] [--epsilon-decay-steps K (20000)] "
      "[--lr-decay-steps K (40000)] [--ensemble K (1)] [--config FILE] [--lcm-url URL] [--workers N (cores)]\n";
  if (o.features != "simple" && o.features != "complete" && o.features != "stack" && o.features != "pile" &&
      o.features != "local") {
    throw LaunchError(usage + "train: --features '" + o.features + "' is not one of: simple, complete, stack, pile, local");
  }
  if (o.model != "mlp" && o.model != "linear") {
    throw LaunchError(usage + "train: --model '" + o.model + "' is not one of: mlp, linear");
  }
  if (!isPositiveInteger(o.steps)) throw LaunchError("train: --steps '" + o.steps + "' is not a positive integer");
  if (!o.workers.empty() && !isPositiveInteger(o.workers)) {
    throw LaunchError("train: --workers '" + o.workers + "' is not a positive integer");
  }
  if (o.out.empty()) throw LaunchError("train: --out DIR is required");
  if (!isNonNegativeInteger(o.seed)) throw LaunchError("train: --seed '" + o.seed + "' is not a non-negative integer");
  if (!isNonNegativeInteger(o.eval_episodes)) {
    throw LaunchError("train: --eval-episodes '" + o.eval_episodes + "' is not a non-negative integer");
  }
  if (!isNonNegativeInteger(o.eval_seed)) throw LaunchError("train: --eval-seed '" + o.eval_seed + "' is not a non-negative integer");
  for (const auto& [name, value] : {std::pair{"--epsilon-decay-steps", o.epsilon_decay_steps}, {"--lr-decay-steps", o.lr_decay_steps}}) {
    if (!value.empty() && !isNonNegativeInteger(value)) {
      throw LaunchError(std::string("train: ") + name + " '" + value + "' is not a non-negative integer");
    }
  }
  if (!o.ensemble.empty() && !(isPositiveInteger(o.ensemble) && o.ensemble.size() <= 2 && std::stoi(o.ensemble) <= 64)) {
    throw LaunchError("train: --ensemble '" + o.ensemble + "' is not an integer in [1, 64]");
  }
  if (!o.catalog.empty() && !isDirectory(o.catalog)) throw LaunchError("train: --catalog '" + o.catalog + "' is not a directory");
  if (!o.config.empty() && !isFile(o.config)) throw LaunchError("train: --config '" + o.config + "' is not a file");
  if (o.resume && check_files && !isFile((fs::path(o.out) / "checkpoint.bin").string())) {
    throw LaunchError("train: --resume but no " + (fs::path(o.out) / "checkpoint.bin").string());
  }
}

int runTrain(const LaunchContext& context, const TrainOptions& o) {
  checkTrainOptions(o);
  const int workers = workerCount(o.workers);
  const std::string url = chooseLcmUrl(o.lcm_url, UrlFallback::Private);
  const fs::path out(o.out);
  fs::create_directories(out);
  std::vector<std::string> sim_args{"--lcm-url", url, "--seed", o.seed};
  std::vector<std::string> agent_args{"--lcm-url", url,       "--policy", "dqn",  "--train", "--features", o.features,
                                      "--model",   o.model,   "--steps",  o.steps, "--seed", o.seed,       "--out", o.out};
  if (!o.catalog.empty()) {
    sim_args.insert(sim_args.end(), {"--catalog", o.catalog});
    agent_args.insert(agent_args.end(), {"--catalog", o.catalog});
  }
  const std::string config = writeRunConfig(context, out, o.config, o.sets, sim_args);
  sim_args.insert(sim_args.end(), {"--config", config});
  agent_args.insert(agent_args.end(), {"--config", config});
  if (o.resume) agent_args.push_back("--resume");
  if (workers > 1) agent_args.insert(agent_args.end(), {"--workers", std::to_string(workers)});
  if (!o.epsilon_decay_steps.empty()) agent_args.insert(agent_args.end(), {"--epsilon-decay-steps", o.epsilon_decay_steps});
  if (!o.lr_decay_steps.empty()) agent_args.insert(agent_args.end(), {"--lr-decay-steps", o.lr_decay_steps});
  if (!o.ensemble.empty()) agent_args.insert(agent_args.end(), {"--ensemble", o.ensemble});
  log(fmt::format("train {}/{}: {} steps, seed {}, {} worker(s), LCM '{}', output in {}", o.features, o.model, o.steps,
                  o.seed, workers, url, o.out));
  const auto started = std::chrono::steady_clock::now();
  {
    RunProcesses run(context, url);
    run.startLogger((out / "run.lcmlog").string(), out);
    run.startWorkers(workers, true, o.catalog, config, out, sim_args);
    const sv::ExitStatus status =
        run.runAgent(agent_args, (out / "agent.log").string(), true, "train " + o.features + "/" + o.model);
    if (!status.success()) {
      const std::string tail = run.logTail(*run.agent());
      run.supervisor().stopAll();
      std::cerr << tail;
      throw LaunchError(fmt::format("train: deepbin_agent exited with {} (logs in {})", status.describe(), o.out));
    }
    run.supervisor().stopAll();
  }
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  log(fmt::format("train: {} steps in {:.0f} s; checkpoint {}", o.steps, took_s, (out / "checkpoint.bin").string()));
  const RunSummary summary = readRunSummary((out / "train_summary.json").string());
  log(fmt::format("train: {} episodes, mean return while training {:.3f} (ε-greedy)", summary.episodes, summary.mean_return));
  plotCurve(context, out, "DQN, φ_" + o.features + ", " + o.model + ": return per episode while training (ε-greedy)");
  if (std::stoll(o.eval_episodes) == 0) return 0;
  EvalOptions eval;
  eval.policy = "dqn";
  eval.checkpoint = (out / "checkpoint.bin").string();
  eval.episodes = o.eval_episodes;
  eval.seed = o.eval_seed;
  eval.workers = std::to_string(workers);
  eval.out = (out / "eval").string();
  eval.catalog = o.catalog;
  eval.config = o.config;
  eval.sets = o.sets;
  eval.snapshots = o.snapshots;
  return runEval(context, eval);
}

int runCompare(const LaunchContext& context, const CompareOptions& o, bool quiet) {
  if (o.dirs.empty()) throw LaunchError("compare: give at least one evaluation folder (usage: deepbin compare DIR... [--out DIR])");
  if (!o.sets.empty()) {
    throw LaunchError("compare: --set " + o.sets.front() + ": compare starts no process that reads a config; it "
                      "compares the folders as their own config.toml ran them (give --set to eval, train or run)");
  }
  for (const std::string& dir : o.dirs) {
    if (!isFile((fs::path(dir) / "summary.json").string()) || !isFile((fs::path(dir) / "episodes.csv").string())) {
      throw LaunchError("compare: '" + dir + "' has no summary.json and episodes.csv");
    }
    readRunSummary((fs::path(dir) / "summary.json").string());  // a clear error for a broken one
  }
  // (deepbin_compare's own default for --out)
  const fs::path out = o.out.empty() ? fs::absolute(o.dirs.front()).lexically_normal().parent_path() : fs::path(o.out);
  std::vector<std::string> argv{context.app("deepbin_compare")};
  argv.insert(argv.end(), o.dirs.begin(), o.dirs.end());
  if (!o.out.empty()) argv.insert(argv.end(), {"--out", o.out});
  const sv::ExitStatus status = runToEnd(context, "deepbin_compare", argv, "", quiet ? "/dev/null" : "");
  if (!status.success()) throw LaunchError("compare: deepbin_compare exited with " + status.describe());
  bool plotted = false;
  try {
    plotted = runToEnd(context, "gnuplot", {resolveDebianTool("gnuplot", "gnuplot-nox"), (out / "compare.gp").string()},
                       (out / "gnuplot.log").string()).success();
  } catch (const sv::StopRequested&) {
    throw;
  } catch (const std::runtime_error& e) {
    log(std::string("warning: ") + e.what());
  }
  if (!plotted) log("warning: gnuplot failed (see " + (out / "gnuplot.log").string() + "); no compare.png");
  if (fs::exists(out / "compare.png")) log("bar chart: " + (out / "compare.png").string());
  return 0;
}

int runReplay(const LaunchContext& context, const ReplayOptions& o) {
  if (o.dir.empty()) throw LaunchError("usage: deepbin replay DIR [--episode E] [--catalog DIR] [--view oblique|top] [--speed X]\nreplay: DIR is required");
  const fs::path dir(o.dir);
  if (!isFile((dir / "run.lcmlog").string())) throw LaunchError("replay: no " + (dir / "run.lcmlog").string());
  if (!o.episode.empty() && !isNonNegativeInteger(o.episode)) {
    throw LaunchError("replay: --episode '" + o.episode + "' is not a non-negative integer");
  }
  if (!o.catalog.empty() && !isDirectory(o.catalog)) throw LaunchError("replay: --catalog '" + o.catalog + "' is not a directory");
  if (o.view != "oblique" && o.view != "top") throw LaunchError("replay: --view '" + o.view + "' is not one of: oblique, top");
  if (!matches(o.speed, "[0-9]+([.][0-9]+)?") || std::stod(o.speed) <= 0) {
    throw LaunchError("replay: --speed '" + o.speed + "' is not a positive number");
  }
  const std::string url = privateLcmUrl();
  const fs::path out = dir / "replay_snapshots";
  fs::remove_all(out);
  fs::create_directories(out);
  // The run's effective config (written by eval/train), so catalog filter and crate are the run's.
  // With --set: that config with the overrides, in the snapshots folder (the run's own stays).
  std::vector<std::string> config_args;
  const std::string run_config = fs::exists(dir / "config.toml") ? (dir / "config.toml").string() : "";
  if (!o.sets.empty()) {
    config_args = {"--config", writeEffectiveConfig(out / "config.toml", run_config, o.sets)};
  } else if (!run_config.empty()) {
    config_args = {"--config", run_config};
  }
  std::vector<std::string> render_args{context.app("deepbin_render"), "--lcm-url", url, "--out", out.string(), "--view",
                                       o.view, "--queue", "100000", "--idle-exit-s", "60"};
  if (!o.catalog.empty()) render_args.insert(render_args.end(), {"--catalog", o.catalog});
  render_args.insert(render_args.end(), config_args.begin(), config_args.end());
  if (!o.episode.empty()) render_args.insert(render_args.end(), {"--episode", o.episode});
  log("replay of " + (dir / "run.lcmlog").string() + " on '" + url + "' into " + out.string());
  {
    sv::Supervisor supervisor(context.supervisorOptions());
    sv::ChildSpec render;
    render.name = "deepbin_render";
    render.argv = render_args;
    render.log_path = (out / "render.log").string();
    render.ready_pipe = true;
    const sv::Supervisor::Id renderer = supervisor.start(render);
    supervisor.waitReady(renderer, 60.0);
    sv::ChildSpec player;
    player.name = "lcm-logplayer";
    player.argv = {resolveDebianTool("lcm-logplayer", "liblcm-bin"), "-s", o.speed, "--lcm-url=" + url,
                   (dir / "run.lcmlog").string()};
    player.log_path = (out / "lcm-logplayer.log").string();
    player.service = false;
    if (!supervisor.waitExit(supervisor.start(player)).success()) {
      log("warning: lcm-logplayer failed (see " + player.log_path + ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    // SIGTERM: the renderer drains its queue, writes the pages and exits (may take a while).
    supervisor.sendSignal(renderer, SIGTERM);
    const sv::ExitStatus status = supervisor.waitExit(renderer);
    std::cerr << supervisor.logTail(renderer, 1);
    if (!status.success()) {
      throw LaunchError("replay: deepbin_render exited with " + status.describe() + " (log: " + render.log_path + ")");
    }
  }
  log("snapshots: " + (out / "index.md").string());
  std::vector<std::string> sim_args{context.app("deepbin_sim"), "--replay", (dir / "run.lcmlog").string()};
  sim_args.insert(sim_args.end(), config_args.begin(), config_args.end());
  if (!o.catalog.empty()) sim_args.insert(sim_args.end(), {"--catalog", o.catalog});
  if (!o.episode.empty()) sim_args.insert(sim_args.end(), {"--replay-episode", o.episode});  // the episode rendered
  const std::string sim_log = (out / "sim_replay.log").string();
  const sv::ExitStatus status = runToEnd(context, "deepbin_sim --replay", sim_args, sim_log);
  std::cerr << readWhole(sim_log);
  if (!status.success()) {
    throw LaunchError("replay: deepbin_sim --replay found a difference or a bad log (see " + sim_log + ")");
  }
  return 0;
}

std::string spyDisplayProblem(const char* display, const char* java_tool_options, const fs::path& java) {
  if (display == nullptr || *display == '\0') return "DISPLAY is not set";
  if (java_tool_options != nullptr && std::string_view(java_tool_options).find("java.awt.headless=true") !=
                                          std::string_view::npos) {
    return "Java is headless (JAVA_TOOL_OPTIONS holds -Djava.awt.headless=true)";
  }
  std::error_code error;
  const fs::path java_home = fs::canonical(java, error).parent_path().parent_path();  // <home>/bin/java
  if (!error && !fs::exists(java_home / "lib" / "libawt_xawt.so", error)) {
    return "Java is headless (" + java_home.string() + " has no lib/libawt_xawt.so; Debian package default-jre)";
  }
  return "";
}

int runSpy(const LaunchContext& context, const SpyOptions& o) {
  const std::string url = chooseLcmUrl(o.lcm_url, UrlFallback::LcmDefault);
  const std::string java = "/usr/bin/java";
  if (::access(java.c_str(), X_OK) != 0) throw LaunchError(java + " is missing (Debian package default-jdk-headless)");
  const std::string problem = spyDisplayProblem(std::getenv("DISPLAY"), std::getenv("JAVA_TOOL_OPTIONS"), java);
  if (!problem.empty()) {
    throw LaunchError("spy: lcm-spy opens a window, but " + problem + ": run spy with a display (a desktop " +
                      "session, or ssh -X), or record the bus with 'lcm-logger --lcm-url=" + url +
                      "' and look at a run with './deepbin replay'");
  }
  const std::string classpath = "/usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar:" +
                                (context.build / "java" / "deepbin_lcmtypes.jar").string();
  log("lcm-spy on '" + url + "'");
  std::vector<std::string> args{"java", "-cp", classpath, "lcm.spy.Spy", "--lcm-url", url};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::execv(java.c_str(), argv.data());
  throw LaunchError("cannot execute " + java + ": " + std::strerror(errno));
}

}  // namespace deepbin::launcher
