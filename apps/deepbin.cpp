// deepbin (build/apps/deepbin): the launcher's command line. `./deepbin` (the script) installs
// what is missing, configures, builds and execs this for run, eval, train, compare, replay, spy,
// bench scale|flood|soak, fuzz and graspdb-path; the work is src/launcher's, the children's
// supervision src/supervisor's.
#include "launcher/commands.hpp"
#include "launcher/graspdb_cache.hpp"
#include "supervisor/stop_signals.hpp"
#include "supervisor/supervisor.hpp"

#include <CLI/CLI.hpp>

#include <array>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace {

namespace dl = deepbin::launcher;
namespace sv = deepbin::supervisor;

/// --set section.key=value, repeatable, one assignment per --set.
void addSet(CLI::App& app, std::vector<std::string>& sets) {
  app.add_option("--set", sets, "override a config key, validated as the file's (repeatable; the value in TOML: "
                 "--set sim.crate.inner_size_m=0.2 --set planner.check.mode='\"seed_code\"')")
      ->expected(1)
      ->allow_extra_args(false)  // one assignment per --set: a positional after it stays positional
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->type_name("SECTION.KEY=VALUE");
}

void addEval(CLI::App& app, dl::EvalOptions& o) {
  app.add_option("--policy", o.policy, dl::kPolicies);
  app.add_option("--episodes", o.episodes, "complete episodes to record (500)");
  app.add_option("--seed", o.seed, "evaluation seed (piles depend on seed, worker, episode)");
  app.add_option("--catalog", o.catalog, "folder of meshes (default: the built-in catalog)");
  app.add_option("--checkpoint", o.checkpoint, "dqn: the trained network");
  app.add_option("--items", o.items, "items per episode (default: the config's, 10)");
  app.add_option("--config", o.config, "run config file (TOML)");
  app.add_option("--lcm-url", o.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else a private one)");
  app.add_option("--workers", o.workers, "simulators (and planners) in parallel (default: the cores)");
  app.add_option("--out", o.out, "output folder: summary.json, episodes.csv, run.lcmlog, logs");
  app.add_flag("--snapshots", o.snapshots, "render every removal live (deepbin_render beside the simulators) into DIR/snapshots");
  app.add_option("--snapshot-episode", o.snapshot_episode, "with --snapshots: only this episode id");
  addSet(app, o.sets);
}

void addTrain(CLI::App& app, dl::TrainOptions& o) {
  app.add_option("--features", o.features, "simple|complete|stack|pile|local");
  app.add_option("--model", o.model, "mlp|linear");
  app.add_option("--steps", o.steps, "environment steps in total");
  app.add_option("--out", o.out, "output folder: checkpoint.bin, curve.csv, curve.png, eval/");
  app.add_flag("--resume", o.resume, "continue from DIR/checkpoint.bin");
  app.add_option("--seed", o.seed, "training seed (2)");
  app.add_option("--catalog", o.catalog, "folder of meshes (default: the built-in catalog)");
  app.add_option("--config", o.config, "run config file (TOML)");
  app.add_option("--lcm-url", o.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else a private one)");
  app.add_option("--eval-episodes", o.eval_episodes, "episodes of the final evaluation (500; 0: none)");
  app.add_option("--eval-seed", o.eval_seed, "seed of the final evaluation (1)");
  app.add_option("--workers", o.workers, "simulators (and planners) in parallel (default: the cores)");
  app.add_option("--epsilon-decay-steps", o.epsilon_decay_steps, "steps over which epsilon goes 1 -> 0.1 (20000)");
  app.add_option("--lr-decay-steps", o.lr_decay_steps, "steps over which the learning rate decays (40000)");
  app.add_option("--ensemble", o.ensemble, "networks acting on their mean q (1)");
  app.add_flag("--snapshots", o.snapshots, "the final evaluation renders every removal live into DIR/eval/snapshots");
  addSet(app, o.sets);
}

/// The subcommand given.
enum class Command { None, Run, Eval, Train, Compare, Replay, Spy, BenchScale, BenchSoak, BenchFlood, Fuzz, GraspdbPath };

/// The command line: every subcommand's options and the one given.
struct LauncherCommandLine {
  Command command = Command::None;
  dl::EvalOptions eval;
  dl::TrainOptions train;
  dl::CompareOptions compare;
  dl::ReplayOptions replay;
  dl::SpyOptions spy;
  dl::RunOptions run;
  dl::BenchScaleOptions scale;
  dl::BenchSoakOptions soak;
  dl::BenchFloodOptions flood;
  dl::FuzzOptions fuzz;
  std::string graspdb_catalog, graspdb_config;
  std::vector<std::string> graspdb_sets;
};

CLI::App* addRun(CLI::App& app, dl::RunOptions& run) {
  CLI::App* run_cmd = app.add_subcommand("run", "the main job: baselines, a DQN trained beside them, compare, "
                                         "runs/<UTC time>/report.md");
  run_cmd->add_flag("--quick", run.quick, "20 episodes, 800 training steps");
  run_cmd->add_option("--episodes", run.episodes, "episodes per policy (500)");
  run_cmd->add_option("--seed", run.seed, "evaluation seed (1; training: seed + 1)");
  run_cmd->add_option("--train-steps", run.train_steps, "training steps (30000)");
  run_cmd->add_option("--trainings", run.trainings, "networks trained one after another, seeds seed+1 ... (1; 3: "
                      "the criterion's three training seeds, about 25 min)");
  run_cmd->add_option("--config", run.config, "run config file (TOML)");
  addSet(*run_cmd, run.sets);
  return run_cmd;
}

CLI::App* addCompare(CLI::App& app, dl::CompareOptions& compare) {
  CLI::App* compare_cmd = app.add_subcommand("compare", "Table-2-style table, Welch t-tests, compare.md/.json/.png");
  compare_cmd->add_option("dirs", compare.dirs, "evaluation folders");
  compare_cmd->add_option("--out", compare.out, "output folder (default: the first folder's parent)");
  addSet(*compare_cmd, compare.sets);
  return compare_cmd;
}

CLI::App* addReplay(CLI::App& app, dl::ReplayOptions& replay) {
  CLI::App* replay_cmd = app.add_subcommand("replay", "snapshots of a recorded run, then its bit-for-bit check");
  replay_cmd->add_option("dir", replay.dir, "the run's folder (with run.lcmlog)");
  replay_cmd->add_option("--episode", replay.episode, "only this episode id (rendered and checked; default: every "
                         "episode)");
  replay_cmd->add_option("--catalog", replay.catalog, "folder of meshes (default: the run's)");
  replay_cmd->add_option("--view", replay.view, "oblique|top");
  replay_cmd->add_option("--speed", replay.speed, "playback speed (1)");
  addSet(*replay_cmd, replay.sets);  // on top of the run's config.toml
  return replay_cmd;
}

/// bench and its subcommands scale, soak and flood (in this order).
std::array<CLI::App*, 3> addBench(CLI::App& app, LauncherCommandLine& cmd) {
  dl::BenchScaleOptions& scale = cmd.scale;
  dl::BenchSoakOptions& soak = cmd.soak;
  dl::BenchFloodOptions& flood = cmd.flood;
  CLI::App* bench_cmd = app.add_subcommand("bench", "benchmarks run as processes (the others: ./deepbin bench)");
  bench_cmd->require_subcommand(1);
  CLI::App* scale_cmd = bench_cmd->add_subcommand("scale", "grasp attempts/s end to end with 1, 2, 4 workers (JSON)");
  scale_cmd->add_option("--seconds", scale.seconds, "recording per worker count (30)");
  scale_cmd->add_option("--workers", scale.workers, "worker counts (\"1 2 4\")");
  scale_cmd->add_option("--keep", scale.keep, "keep the logs in this folder");
  addSet(*scale_cmd, scale.sets);
  CLI::App* soak_cmd = bench_cmd->add_subcommand("soak", "minutes of training: RSS per process, growth per hour (JSON)");
  soak_cmd->add_option("--minutes", soak.minutes, "of training (3)");
  soak_cmd->add_option("--replay-capacity", soak.replay_capacity, "transitions (2000: full early)");
  soak_cmd->add_option("--checkpoint-every", soak.checkpoint_every, "steps (2000)");
  soak_cmd->add_option("--sample-s", soak.sample_s, "RSS sampling period (5)");
  soak_cmd->add_option("--keep", soak.keep, "keep the logs in this folder");
  addSet(*soak_cmd, soak.sets);
  CLI::App* flood_cmd = bench_cmd->add_subcommand("flood", "steps/s clean and under a junk flood (JSON)");
  flood_cmd->add_option("--factor", flood.factor, "junk at this many times the clean message rate (10)");
  flood_cmd->add_option("--episodes", flood.episodes, "of the oracle evaluation (60)");
  flood_cmd->add_option("--seconds", flood.seconds, "of the training (20)");
  flood_cmd->add_option("--keep", flood.keep, "keep the logs in this folder");
  addSet(*flood_cmd, flood.sets);
  return {scale_cmd, soak_cmd, flood_cmd};
}

CLI::App* addFuzz(CLI::App& app, dl::FuzzOptions& fuzz) {
  CLI::App* fuzz_cmd = app.add_subcommand("fuzz", "the libFuzzer targets (built by ./deepbin fuzz) for S seconds each; "
                                          "crash inputs into fuzz/corpus/<target>/regressions/ (JSON)");
  fuzz_cmd->add_option("--seconds", fuzz.seconds, "per target (60)");
  fuzz_cmd->add_option("target", fuzz.target, "only this target (" + [] {
    std::string names;
    for (const std::string& t : dl::fuzzTargets()) names += (names.empty() ? "" : " ") + t;
    return names;
  }() + ")");
  fuzz_cmd->add_option("--fuzz-build", fuzz.fuzz_build, "the clang build with -DDEEPBIN_FUZZ=ON (build-fuzz)");
  fuzz_cmd->add_option("--corpus", fuzz.corpus, "seeds and regressions/ of each target (fuzz/corpus)");
  fuzz_cmd->add_flag("--check-only", fuzz.check_only, "check the options and stop (before the fuzz build)");
  return fuzz_cmd;
}

/// The command line into `cmd`; an exit code when the process must stop (--help, bad input).
std::optional<int> parseCommandLine(int argc, char** argv, LauncherCommandLine& cmd) {
  CLI::App app{"deepbin: evaluate, train, compare and replay bin-picking policies (the processes over LCM)"};
  app.require_subcommand(1);
  CLI::App* run_cmd = addRun(app, cmd.run);
  CLI::App* eval_cmd = app.add_subcommand("eval", "one policy for N episodes: DIR/summary.json, episodes.csv, run.lcmlog");
  addEval(*eval_cmd, cmd.eval);
  CLI::App* train_cmd = app.add_subcommand("train", "DQN training, then eval --policy dqn into DIR/eval");
  addTrain(*train_cmd, cmd.train);
  CLI::App* compare_cmd = addCompare(app, cmd.compare);
  CLI::App* replay_cmd = addReplay(app, cmd.replay);
  CLI::App* spy_cmd = app.add_subcommand("spy", "lcm-spy with the deepbin message types");
  spy_cmd->add_option("--lcm-url", cmd.spy.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)");
  const auto [scale_cmd, soak_cmd, flood_cmd] = addBench(app, cmd);
  CLI::App* fuzz_cmd = addFuzz(app, cmd.fuzz);
  CLI::App* graspdb_cmd = app.add_subcommand("graspdb-path", "prints the grasp database cache file of a catalog and config");
  graspdb_cmd->add_option("--catalog", cmd.graspdb_catalog, "folder of meshes (default: the built-in catalog)");
  graspdb_cmd->add_option("--config", cmd.graspdb_config, "run config file (TOML; default: every default)");
  addSet(*graspdb_cmd, cmd.graspdb_sets);
  CLI11_PARSE(app, argc, argv);
  const std::pair<CLI::App*, Command> commands[] = {
      {run_cmd, Command::Run},          {eval_cmd, Command::Eval},        {train_cmd, Command::Train},
      {compare_cmd, Command::Compare},  {replay_cmd, Command::Replay},    {spy_cmd, Command::Spy},
      {scale_cmd, Command::BenchScale}, {soak_cmd, Command::BenchSoak},   {flood_cmd, Command::BenchFlood},
      {fuzz_cmd, Command::Fuzz},        {graspdb_cmd, Command::GraspdbPath}};
  for (const auto& [sub, command] : commands) {
    if (sub->parsed()) {
      cmd.command = command;
      break;
    }
  }
  return std::nullopt;
}

/// Runs the subcommand given: its exit code.
int runCommand(const dl::LaunchContext& context, const LauncherCommandLine& cmd) {
  switch (cmd.command) {
    case Command::Run: return dl::runMain(context, cmd.run);
    case Command::Eval: return dl::runEval(context, cmd.eval);
    case Command::Train: return dl::runTrain(context, cmd.train);
    case Command::Compare: return dl::runCompare(context, cmd.compare);
    case Command::Replay: return dl::runReplay(context, cmd.replay);
    case Command::Spy: return dl::runSpy(context, cmd.spy);
    case Command::BenchScale: return dl::runBenchScale(context, cmd.scale);
    case Command::BenchSoak: return dl::runBenchSoak(context, cmd.soak);
    case Command::BenchFlood: return dl::runBenchFlood(context, cmd.flood);
    case Command::Fuzz: return dl::runFuzz(context, cmd.fuzz);
    case Command::GraspdbPath:
      std::cout << dl::graspdbCachePath(context, cmd.graspdb_catalog, cmd.graspdb_config, cmd.graspdb_sets) << std::endl;
      return 0;
    case Command::None: break;
  }
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  LauncherCommandLine cmd;
  if (const std::optional<int> exit_code = parseCommandLine(argc, argv, cmd)) return *exit_code;

  sv::installStopSignalHandlers();
  try {
    const dl::LaunchContext context = dl::LaunchContext::fromExecutable();
    return runCommand(context, cmd);
  } catch (const sv::StopRequested& e) {
    std::fprintf(stderr, "[deepbin] %s: every child stopped\n", e.what());
    return 128 + e.signal();
  } catch (const std::exception& e) {  // LaunchError, ChildFailed, filesystem errors
    std::fprintf(stderr, "[deepbin] error: %s\n", e.what());
    return 1;
  }
}
