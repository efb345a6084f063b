// Config overrides (--set, config/config_override.hpp) validated as the file's keys are, and
// the per-consumer identities (config/config_identity.hpp): the grasp database's cache name
// from [gripper], [grasps], [catalog] and the crate size only, compare's MDP identity from
// everything but [learner] and [metrics], both blind to comments, layout and key order.
#include "config/config_identity.hpp"

#include "scratch_dir.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

namespace deepbin {
namespace {

namespace fs = std::filesystem;

const std::string kDefaultToml = std::string(DEEPBIN_SOURCE_DIR) + "/configs/default.toml";

std::string errorOf(const std::string& text, const std::vector<std::string>& overrides) {
  try {
    parseRunConfig(text, "run.toml", overrides);
  } catch (const ConfigError& error) {
    return error.what();
  }
  return "(no ConfigError thrown)";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

RunConfig parsed(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return parseRunConfig(text, "run.toml", overrides);
}

TEST(ConfigOverride, SetsNestedKeysOverTheFileInOrder) {
  const RunConfig c = parsed("[sim]\nerp = 0.1\n", {"sim.erp=0.3", "sim.crate.inner_size_m = 0.2",
                                                    "planner.check.mode=\"seed_code\"", "sim.drop_euler_angles=true",
                                                    "planner.sampled_ranks=[0, 4]", "sim.erp=0.25"});
  EXPECT_EQ(c.sim.erp, 0.25) << "the last override wins, over the file";
  EXPECT_EQ(c.sim.crate.inner_size_m, 0.2);
  EXPECT_EQ(c.planner.check.mode, parseCheckMode("seed_code"));
  EXPECT_TRUE(c.sim.drop_euler_angles);
  EXPECT_EQ(c.planner.sampled_ranks, (std::vector<int>{0, 4}));
  EXPECT_EQ(c.sim.items_per_episode, RunConfig{}.sim.items_per_episode) << "the rest untouched";
  EXPECT_EQ(dumpRunConfig(parsed(dumpRunConfig(c))), dumpRunConfig(c)) << "the effective config dumps and reloads";
}

TEST(ConfigOverride, UnknownKeyRefusedWithTheKnownKeys) {
  const std::string error = errorOf("", {"sim.crate.inner_size=0.2"});
  EXPECT_TRUE(contains(error, "[sim.crate] inner_size = 0.2: unknown key (known keys: inner_size_m, wall_m)")) << error;
  EXPECT_TRUE(contains(error, "--set sim.crate.inner_size=0.2")) << error;
  const std::string table = errorOf("", {"simulation.erp=0.3"});
  EXPECT_TRUE(contains(table, "unknown table (known tables: ")) << table;
  EXPECT_TRUE(contains(table, "sim")) << table;
}

TEST(ConfigOverride, WrongTypeAndRangeNamed) {
  const std::string type = errorOf("", {"sim.erp=\"high\""});
  EXPECT_TRUE(contains(type, "[sim] erp = 'high': wrong type: a string, expected a number")) << type;
  const std::string integer = errorOf("", {"sim.items_per_episode=2.5"});
  EXPECT_TRUE(contains(integer, "items_per_episode = 2.5: wrong type: a float, expected an integer")) << integer;
  const std::string range = errorOf("", {"gripper.max_opening_m=-1"});
  EXPECT_TRUE(contains(range, "max_opening_m = -1.0")) << range;
  EXPECT_TRUE(contains(range, "out of range")) << range;
}

TEST(ConfigOverride, MalformedAssignmentsRefused) {
  EXPECT_TRUE(contains(errorOf("", {"sim.erp"}), "expected section.key=value"));
  EXPECT_TRUE(contains(errorOf("", {"erp=0.3"}), "names no key of a table"));
  EXPECT_TRUE(contains(errorOf("", {"sim..erp=0.3"}), "not a dotted path"));
  EXPECT_TRUE(contains(errorOf("", {"sim.erp=high"}), "is not one TOML value"));
  EXPECT_TRUE(contains(errorOf("", {"sim.erp=1\nsim = 2"}), "is not one TOML value"));
  EXPECT_TRUE(contains(errorOf("[sim]\nerp = 0.3\n", {"sim.erp.x=1"}), "'sim.erp' is a value, not a table"));
  EXPECT_TRUE(contains(errorOf("", {"sim.erp.x=1"}), "[sim] erp = {...}: wrong type: a table, expected a number"));
}

TEST(ConfigOverride, NoFileMeansTheDefaults) {
  EXPECT_EQ(dumpRunConfig(loadRunConfigWithOverrides("", {})), dumpRunConfig(RunConfig{}));
  EXPECT_EQ(loadRunConfigWithOverrides("", {"sim.erp=0.3"}).sim.erp, 0.3);
  EXPECT_EQ(loadRunConfigWithOverrides(kDefaultToml, {"sim.erp=0.3"}).sim.erp, 0.3);
  try {
    loadRunConfigWithOverrides("", {"sim.nope=1"});
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--set: [sim] nope = 1: unknown key", 0), 0u) << e.what();
  }
}

TEST(ConfigIdentity, GraspDatabaseNameFromItsTablesOnly) {
  EXPECT_EQ(graspdbCacheFileName("", RunConfig{}), "builtin.bin");
  EXPECT_EQ(graspdbCacheFileName("", kDefaultToml), "builtin.bin") << "the shipped default: the name caches have";
  EXPECT_EQ(graspdbCacheFileName("", ""), "builtin.bin");
  for (const char* other : {"sim.erp=0.3", "learner.batch_size=64", "planner.check.check_crate=false",
                            "metrics.push_s=2.0", "sim.items_per_episode=4"}) {
    EXPECT_EQ(graspdbCacheFileName("", "", {other}), "builtin.bin") << other;
  }
  const std::string gripper = graspdbCacheFileName("", "", {"gripper.max_opening_m=0.04"});
  EXPECT_EQ(gripper.rfind("builtin-config", 0), 0u) << gripper;
  EXPECT_EQ(graspdbCacheFileName("", "", {"gripper.max_opening_m=0.040", "learner.batch_size=4"}), gripper)
      << "same values, other spelling and another learner";
  const std::set<std::string> names{gripper, graspdbCacheFileName("", "", {"gripper.max_opening_m=0.045"}),
                                    graspdbCacheFileName("", "", {"grasps.quality.cone_facets=6"}),
                                    graspdbCacheFileName("", "", {"grasps.seed=7"}),
                                    graspdbCacheFileName("", "", {"catalog.density_kg_m3=800.0"}),
                                    graspdbCacheFileName("", "", {"sim.crate.inner_size_m=0.2"})};
  EXPECT_EQ(names.size(), 6u) << "each grasp-table change its own file";
  EXPECT_FALSE(names.count("builtin.bin"));
}

TEST(ConfigIdentity, FileAndOverrideAgree) {
  const fs::path dir = test::processScratchDir("deepbin_config_identity");
  std::ofstream(dir / "g.toml") << "  [ gripper ]  # the jaws\nmax_opening_m   =   0.04  # narrower\n\n[sim]\nerp = 0.3\n";
  EXPECT_EQ(graspdbCacheFileName("", (dir / "g.toml").string()),
            graspdbCacheFileName("", "", {"gripper.max_opening_m=0.04"}));
  EXPECT_THROW(graspdbCacheFileName("", (dir / "missing.toml").string()), ConfigError);
}

TEST(ConfigIdentity, MdpIgnoresLearnerAndMetricsOnly) {
  const std::string base = mdpIdentity(RunConfig{});
  EXPECT_EQ(mdpIdentity(parsed("", {"learner.batch_size=64", "metrics.push_s=9.0"})), base);
  EXPECT_EQ(mdpIdentity(parsed("# a comment\n[sim]\nerp = 0.2\n")), mdpIdentity(parsed("", {"sim.erp=0.2"})));
  for (const char* change : {"sim.erp=0.3", "sim.items_per_episode=4", "planner.seed_salt=9", "gripper.max_opening_m=0.04",
                             "grasps.seed=7", "catalog.scale=2.0", "sim.crate.wall_m=0.02"}) {
    EXPECT_NE(mdpIdentity(parsed("", {change})), base) << change;
  }
}

}  // namespace
}  // namespace deepbin
