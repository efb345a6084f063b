// The launcher's pieces without processes: grasp database cache paths (build/graspdb/ and
// the config identity's name), the effective config (file + --set) written as a full dump, the
// benchmarks' figures from a child's exit stats file, summary.json read as a typed struct with
// errors naming file and field, the progress text, private URLs, the main job's criterion read
// from compare.json (either order of a pair).
#include "config/config_identity.hpp"
#include "launcher/bench_stats.hpp"
#include "launcher/effective_config.hpp"
#include "launcher/graspdb_cache.hpp"
#include "launcher/lcm_choice.hpp"
#include "launcher/progress_meter.hpp"
#include "launcher/results.hpp"
#include "launcher/run_report.hpp"

#include "scratch_dir.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

namespace dl = deepbin::launcher;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = deepbin::test::processScratchDir("deepbin_launcher_units");
  return dir / name;
}

void writeText(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::string readAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

dl::LaunchContext context() {
  dl::LaunchContext c;
  c.root = DEEPBIN_SOURCE_DIR;
  c.build = "/build";
  c.apps = "/build/apps";
  return c;
}

}  // namespace

TEST(GraspdbCache, InTheBuildsGraspdbFolderNamedByTheConfigIdentity) {
  writeText(scratch("g1.toml"), "[gripper]\nmax_opening_m = 0.04\n");
  EXPECT_EQ(dl::graspdbCachePath(context(), "", ""), "/build/graspdb/builtin.bin");
  EXPECT_EQ(dl::graspdbCachePath(context(), "", scratch("g1.toml").string()),
            "/build/graspdb/" + deepbin::graspdbCacheFileName("", scratch("g1.toml").string()));
  EXPECT_EQ(dl::graspdbCachePath(context(), "", "", {"gripper.max_opening_m=0.04"}),
            dl::graspdbCachePath(context(), "", scratch("g1.toml").string()))
      << "--set gives the name the same file gives";
  EXPECT_EQ(dl::graspdbCachePath(context(), "", scratch("g1.toml").string(), {"sim.erp=0.3"}),
            dl::graspdbCachePath(context(), "", scratch("g1.toml").string()))
      << "an override outside the grasp tables keeps the name";
  EXPECT_THROW(dl::graspdbCachePath(context(), "", scratch("missing.toml").string()), dl::LaunchError);
  EXPECT_THROW(dl::graspdbCachePath(context(), "", "", {"gripper.nope=1"}), dl::LaunchError);
}

TEST(EffectiveConfig, FilePlusOverridesWrittenAsTheFullDump) {
  writeText(scratch("base.toml"), "[sim]\nerp = 0.3\n");
  const fs::path out = scratch("run") / "config.toml";
  EXPECT_EQ(dl::writeEffectiveConfig(out, scratch("base.toml").string(), {"sim.crate.inner_size_m=0.2"}), out.string());
  const deepbin::RunConfig written = deepbin::loadRunConfig(out);
  EXPECT_EQ(written.sim.erp, 0.3);
  EXPECT_EQ(written.sim.crate.inner_size_m, 0.2);
  EXPECT_EQ(deepbin::dumpRunConfig(written), readAll(out)) << "the canonical dump";
  try {
    dl::writeEffectiveConfig(scratch("bad") / "config.toml", "", {"sim.crate.inner=0.2"});
    ADD_FAILURE() << "no error";
  } catch (const dl::LaunchError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key (known keys: inner_size_m, wall_m)"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(scratch("bad") / "config.toml"));
  EXPECT_THROW(dl::checkEffectiveConfig("", {"sim.erp=true"}), dl::LaunchError);
  EXPECT_NO_THROW(dl::checkEffectiveConfig("", {"sim.erp=0.5"}));
}

TEST(BenchStats, FiguresFromTheStatsFileBesideTheLog) {
  const fs::path log = scratch("sim_1.log");
  writeText(log, "[info] worker 1: busy: busy_s=99 wall_s=1 busy_fraction=99 cpu_s=99 (a log line: not read)\n");
  EXPECT_FALSE(dl::exitStatsOfLog(log.string()).has_value()) << "no stats file: nothing (the JSON's null)";
  EXPECT_FALSE(dl::busyFractionOfLog(log.string()).has_value());
  EXPECT_FALSE(dl::countOfLog(log.string(), "state_republishes").has_value());
  writeText(scratch("sim_1.stats.json"),
            R"({"process": "deepbin_sim", "wall_s": 30.0, "busy_s": 12.34567, "cpu_s": 10.0,
                "seconds": {"step": 11.0, "reset": 1.34567}, "counts": {"state_republishes": 7}})");
  EXPECT_DOUBLE_EQ(*dl::busyFractionOfLog(log.string()), 0.412) << "12.34567 / 30, 3 decimals";
  EXPECT_DOUBLE_EQ(*dl::cpuFractionOfLog(log.string()), 0.333);
  EXPECT_EQ(*dl::countOfLog(log.string(), "state_republishes"), 7);
  EXPECT_EQ(*dl::countOfLog(log.string(), "malformed action rejected"), 0) << "a count never made is 0";
  EXPECT_DOUBLE_EQ(*dl::secondsOfLog(log.string(), "reset"), 1.34567);
  writeText(scratch("sim_1.stats.json"), R"({"wall_s": "thirty", "cpu_s": 1})");
  try {
    dl::busyFractionOfLog(log.string());
    ADD_FAILURE() << "no error for a malformed stats file";
  } catch (const dl::LaunchError& e) {
    EXPECT_NE(std::string(e.what()).find("sim_1.stats.json: field 'wall_s'"), std::string::npos) << e.what();
  }
}

TEST(Results, SummaryReadAsTypedStruct) {
  const fs::path path = scratch("summary.json");
  writeText(path, R"({"policy": "greedy", "episodes": 20, "mean_return": 2.5, "ci95": null, "seed": 3,
                      "lcm_url": "udpm://239.255.76.67:30000?ttl=0", "wall_s": 12.5, "steps_total": 190})");
  const dl::RunSummary s = dl::readRunSummary(path.string());
  EXPECT_EQ(s.policy, "greedy");
  EXPECT_EQ(s.episodes, 20);
  EXPECT_DOUBLE_EQ(s.mean_return, 2.5);
  EXPECT_FALSE(s.ci95.has_value());
  EXPECT_EQ(s.steps_total, 190);
}

TEST(Results, BadSummaryNamesFileAndField) {
  const fs::path path = scratch("bad_summary.json");
  writeText(path, R"({"policy": "greedy", "episodes": "twenty"})");
  try {
    dl::readRunSummary(path.string());
    FAIL();
  } catch (const dl::LaunchError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'episodes'"), std::string::npos) << e.what();
  }
  writeText(path, "{not json");
  EXPECT_THROW(dl::readRunSummary(path.string()), dl::LaunchError);
  EXPECT_THROW(dl::readRunSummary(scratch("missing.json").string()), dl::LaunchError);
}

TEST(Progress, LinesParsedAndDescribedWithTimeLeft) {
  const auto p = dl::parseAgentProgress(
      R"({"episodes_done": 5, "episodes_wanted": 20, "steps_done": 50, "steps_wanted": 0, "running_return": 2.25, "elapsed_s": 10.0})");
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(dl::ProgressMeter::describe(*p), "5/20 episodes (25%), 0.50 episodes/s, return 2.250, 0:30 left");
  const auto t = dl::parseAgentProgress(
      R"({"episodes_done": 40, "episodes_wanted": 0, "steps_done": 6000, "steps_wanted": 60000, "running_return": -1.5, "elapsed_s": 600.0})");
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(dl::ProgressMeter::describe(*t), "6000/60000 steps (10%), 10.00 steps/s, return -1.500, 1:30:00 left");
  EXPECT_FALSE(dl::parseAgentProgress("not json").has_value());
  EXPECT_FALSE(dl::parseAgentProgress(R"({"episodes_done": 1})").has_value());
}

TEST(LcmChoice, PrivateUrlsStayOnHostAndDiffer) {
  ::unsetenv("LCM_DEFAULT_URL");
  std::set<std::string> urls;
  for (int i = 0; i < 20; ++i) {
    const std::string url = dl::chooseLcmUrl("", dl::UrlFallback::Private);
    EXPECT_EQ(url.rfind("udpm://239.255.76.67:", 0), 0u) << url;
    EXPECT_NE(url.find("?ttl=0"), std::string::npos) << url;
    urls.insert(url);
  }
  EXPECT_GE(urls.size(), 15u) << "random ports";
  EXPECT_EQ(dl::chooseLcmUrl("memq://", dl::UrlFallback::Private), "memq://");
  ::setenv("LCM_DEFAULT_URL", "udpm://239.255.76.67:7777?ttl=0", 1);
  EXPECT_EQ(dl::chooseLcmUrl("", dl::UrlFallback::Private), "udpm://239.255.76.67:7777?ttl=0");
  ::unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(dl::chooseLcmUrl("", dl::UrlFallback::LcmDefault), "udpm://239.255.76.67:7667?ttl=0");
}

namespace {

nlohmann::json evaluation(const std::string& label, const std::string& dir, double mean) {
  return {{"label", label}, {"dir", "/runs/x/" + dir}, {"mean_return", mean}};
}

nlohmann::json pair(const std::string& a, const std::string& b, double welch, double paired) {
  return {{"a", a}, {"b", b}, {"p_one_tailed", welch}, {"paired", {{"n", 500}, {"p_one_tailed", paired}}}};
}

}  // namespace

TEST(RunReport, CriterionNeedsBothTestsAgainstBothRulesInEitherOrderOfAPair) {
  // dqn_s2 above both rules by both tests; dqn_s3 above greedy_highest by the paired test only;
  // dqn_s4 below greedy_highest (compare lists greedy_highest first: the complement).
  nlohmann::json compare;
  compare["evaluations"] = {evaluation("greedy_highest", "greedy_highest", 3.1), evaluation("greedy", "greedy", 2.9),
                            evaluation("random", "random", 0.8), evaluation("dqn (dqn_s2)", "dqn_s2", 3.4),
                            evaluation("dqn (dqn_s3)", "dqn_s3", 3.3), evaluation("dqn (dqn_s4)", "dqn_s4", 3.0)};
  compare["pairs"] = {pair("dqn (dqn_s2)", "greedy_highest", 0.01, 0.001), pair("dqn (dqn_s2)", "greedy", 0.002, 0.0001),
                      pair("dqn (dqn_s3)", "greedy_highest", 0.10, 0.03), pair("dqn (dqn_s3)", "greedy", 0.01, 0.002),
                      pair("greedy_highest", "dqn (dqn_s4)", 0.2, 0.1), pair("dqn (dqn_s4)", "greedy", 0.3, 0.2)};
  const dl::Superiority below = dl::superiority(compare, "dqn (dqn_s4)", "greedy_highest");
  ASSERT_TRUE(below.found);
  EXPECT_NEAR(below.welch, 0.8, 1e-12);
  EXPECT_NEAR(below.paired, 0.9, 1e-12);
  EXPECT_FALSE(dl::superiority(compare, "dqn (dqn_s2)", "highest").found);

  const fs::path dir = scratch("criterion");
  fs::create_directories(dir);
  writeText(dir / "compare.json", compare.dump());
  std::vector<dl::Training> trainings(4);
  for (int i = 0; i < 4; ++i) {
    trainings[i].seed = 2 + i;
    trainings[i].name = "dqn_s" + std::to_string(2 + i);
  }
  trainings[3].status = "exit status 1";  // dqn_s5: failed, never evaluated
  const std::string section = dl::criterionSection(dir, trainings);
  EXPECT_NE(section.find("| dqn (dqn_s2) | 2 | 3.400 | 0.010 / 0.001 | 0.002 / 1.0e-04 | **yes** |"), std::string::npos)
      << section;
  EXPECT_NE(section.find("| dqn (dqn_s3) | 3 | 3.300 | 0.100 / 0.030 | 0.010 / 0.002 | no |"), std::string::npos) << section;
  EXPECT_NE(section.find("| dqn (dqn_s4) | 4 | 3.000 | 0.800 / 0.900 | 0.300 / 0.200 | no |"), std::string::npos) << section;
  EXPECT_NE(section.find("(no evaluation: exit status 1)"), std::string::npos) << section;
  EXPECT_NE(section.find("1 of 4 trainings meet it (3 evaluated)"), std::string::npos) << section;
  EXPECT_NE(section.find("(greedy here;"), std::string::npos) << "greedy is the better of greedy and random: " << section;

  EXPECT_NE(dl::criterionSection(dir, {trainings[0]}).find("The training meets it."), std::string::npos);
  EXPECT_NE(dl::criterionSection(dir, {trainings[1]}).find("The training does not meet it."), std::string::npos);

  // Other piles (no paired test: null): never a pass; random above greedy is the other rule.
  compare["pairs"][0]["paired"] = nullptr;
  compare["evaluations"][2]["mean_return"] = 3.0;
  compare["pairs"].push_back(pair("dqn (dqn_s2)", "random", 0.01, 0.001));
  writeText(dir / "compare.json", compare.dump());
  const std::string other_piles = dl::criterionSection(dir, {trainings[0], trainings[1]});
  EXPECT_NE(other_piles.find("(random here;"), std::string::npos) << other_piles;
  EXPECT_NE(other_piles.find("| dqn (dqn_s2) | 2 | 3.400 | 0.010 / n/a | 0.010 / 0.001 | no |"), std::string::npos)
      << other_piles;
  EXPECT_NE(other_piles.find("| dqn (dqn_s3) | 3 | 3.300 | 0.100 / 0.030 | n/a (no such pair) | no |"), std::string::npos)
      << other_piles;

  compare["evaluations"].erase(1);  // no greedy: no verdict rather than a wrong one
  writeText(dir / "compare.json", compare.dump());
  EXPECT_EQ(dl::criterionSection(dir, trainings), "");
  writeText(dir / "compare.json", "{ not json");
  EXPECT_EQ(dl::criterionSection(dir, trainings), "");
}
