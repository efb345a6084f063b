// deepbin (build/apps/deepbin): the launcher's command line. `./deepbin` (the script) installs
// what is missing, configures, builds and execs this for run, eval, train, compare, replay, spy,
// bench scale|flood|soak, fuzz and graspdb-path; the work is src/launcher's, the children's
// supervision src/supervisor's.
#include "launcher/commands.hpp"
#include "launcher/graspdb_cache.hpp"
#include "supervisor/stop_signals.hpp"
#include "supervisor/supervisor.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

namespace {

namespace dl = deepbin::launcher;
namespace sv = deepbin::supervisor;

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
}

void addTrain(CLI::App& app, dl::TrainOptions& o) {
  app.add_option("--features", o.features, "simple|complete|stack|pile");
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
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"deepbin: evaluate, train, compare and replay bin-picking policies (the processes over LCM)"};
  app.require_subcommand(1);
  dl::EvalOptions eval;
  dl::TrainOptions train;
  dl::CompareOptions compare;
  dl::ReplayOptions replay;
  dl::SpyOptions spy;
  dl::RunOptions run;
  CLI::App* run_cmd = app.add_subcommand("run", "the main job: baselines, a DQN trained beside them, compare, "
                                         "runs/<UTC time>/report.md");
  run_cmd->add_flag("--quick", run.quick, "20 episodes, 800 training steps");
  run_cmd->add_option("--episodes", run.episodes, "episodes per policy (500)");
  run_cmd->add_option("--seed", run.seed, "evaluation seed (1; training: seed + 1)");
  run_cmd->add_option("--train-steps", run.train_steps, "training steps (30000)");
  run_cmd->add_option("--config", run.config, "run config file (TOML)");
  CLI::App* eval_cmd = app.add_subcommand("eval", "one policy for N episodes: DIR/summary.json, episodes.csv, run.lcmlog");
  addEval(*eval_cmd, eval);
  CLI::App* train_cmd = app.add_subcommand("train", "DQN training, then eval --policy dqn into DIR/eval");
  addTrain(*train_cmd, train);
  CLI::App* compare_cmd = app.add_subcommand("compare", "Table-2-style table, Welch t-tests, compare.md/.json/.png");
  compare_cmd->add_option("dirs", compare.dirs, "evaluation folders");
  compare_cmd->add_option("--out", compare.out, "output folder (default: the first folder's parent)");
  CLI::App* replay_cmd = app.add_subcommand("replay", "snapshots of a recorded run, then its bit-for-bit check");
  replay_cmd->add_option("dir", replay.dir, "the run's folder (with run.lcmlog)");
  replay_cmd->add_option("--episode", replay.episode, "only this episode");
  replay_cmd->add_option("--catalog", replay.catalog, "folder of meshes (default: the run's)");
  replay_cmd->add_option("--view", replay.view, "oblique|top");
  replay_cmd->add_option("--speed", replay.speed, "playback speed (1)");
  CLI::App* spy_cmd = app.add_subcommand("spy", "lcm-spy with the deepbin message types");
  spy_cmd->add_option("--lcm-url", spy.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)");
  dl::BenchScaleOptions scale;
  CLI::App* bench_cmd = app.add_subcommand("bench", "benchmarks run as processes (the others: ./deepbin bench)");
  bench_cmd->require_subcommand(1);
  CLI::App* scale_cmd = bench_cmd->add_subcommand("scale", "grasp attempts/s end to end with 1, 2, 4 workers (JSON)");
  scale_cmd->add_option("--seconds", scale.seconds, "recording per worker count (30)");
  scale_cmd->add_option("--workers", scale.workers, "worker counts (\"1 2 4\")");
  scale_cmd->add_option("--keep", scale.keep, "keep the logs in this folder");
  dl::BenchSoakOptions soak;
  CLI::App* soak_cmd = bench_cmd->add_subcommand("soak", "minutes of training: RSS per process, growth per hour (JSON)");
  soak_cmd->add_option("--minutes", soak.minutes, "of training (3)");
  soak_cmd->add_option("--replay-capacity", soak.replay_capacity, "transitions (2000: full early)");
  soak_cmd->add_option("--checkpoint-every", soak.checkpoint_every, "steps (2000)");
  soak_cmd->add_option("--sample-s", soak.sample_s, "RSS sampling period (5)");
  soak_cmd->add_option("--keep", soak.keep, "keep the logs in this folder");
  dl::BenchFloodOptions flood;
  CLI::App* flood_cmd = bench_cmd->add_subcommand("flood", "steps/s clean and under a junk flood (JSON)");
  flood_cmd->add_option("--factor", flood.factor, "junk at this many times the clean message rate (10)");
  flood_cmd->add_option("--episodes", flood.episodes, "of the oracle evaluation (60)");
  flood_cmd->add_option("--seconds", flood.seconds, "of the training (20)");
  flood_cmd->add_option("--keep", flood.keep, "keep the logs in this folder");
  dl::FuzzOptions fuzz;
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
  std::string graspdb_catalog, graspdb_config;
  CLI::App* graspdb_cmd = app.add_subcommand("graspdb-path", "prints the grasp database cache file of a catalog and config");
  graspdb_cmd->add_option("--catalog", graspdb_catalog, "folder of meshes (default: the built-in catalog)");
  graspdb_cmd->add_option("--config", graspdb_config, "run config file (TOML; default: every default)");
  CLI11_PARSE(app, argc, argv);

  sv::installStopSignalHandlers();
  try {
    const dl::LaunchContext context = dl::LaunchContext::fromExecutable();
    if (run_cmd->parsed()) return dl::runMain(context, run);
    if (eval_cmd->parsed()) return dl::runEval(context, eval);
    if (train_cmd->parsed()) return dl::runTrain(context, train);
    if (compare_cmd->parsed()) return dl::runCompare(context, compare);
    if (replay_cmd->parsed()) return dl::runReplay(context, replay);
    if (spy_cmd->parsed()) return dl::runSpy(context, spy);
    if (scale_cmd->parsed()) return dl::runBenchScale(context, scale);
    if (soak_cmd->parsed()) return dl::runBenchSoak(context, soak);
    if (flood_cmd->parsed()) return dl::runBenchFlood(context, flood);
    if (fuzz_cmd->parsed()) return dl::runFuzz(context, fuzz);
    if (graspdb_cmd->parsed()) {
      std::cout << dl::graspdbCachePath(context, graspdb_catalog, graspdb_config) << std::endl;
      return 0;
    }
    return 2;
  } catch (const sv::StopRequested& e) {
    std::fprintf(stderr, "[deepbin] %s: every child stopped\n", e.what());
    return 128 + e.signal();
  } catch (const std::exception& e) {  // LaunchError, ChildFailed, filesystem errors
    std::fprintf(stderr, "[deepbin] error: %s\n", e.what());
    return 1;
  }
}
