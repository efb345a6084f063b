// The grasp database cache file names (graspdb/cache_name.hpp): cksum as POSIX cksum (the names
// existing caches have), the same config gives the same name and another grasp table another
// one, a config that changes only the sim/planner/learner shares the default's file, a catalog
// is named after its folder, an unreadable config or folder is an error naming it.
#include "graspdb/cache_name.hpp"

#include "scratch_dir.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = deepbin::test::processScratchDir("deepbin_cache_name");
  return dir / name;
}

void writeText(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

const std::string kDefault = std::string(DEEPBIN_SOURCE_DIR) + "/configs/default.toml";

std::string nameOf(const std::string& catalog, const std::string& config) {
  return deepbin::graspdbCacheFileName(catalog, config, kDefault);
}

/// The first field `cksum` prints for the bytes of `path`.
std::string posixCksumOfFile(const fs::path& path) {
  FILE* pipe = ::popen(("cksum < '" + path.string() + "'").c_str(), "r");
  std::array<char, 256> buffer{};
  std::string out;
  if (pipe != nullptr && std::fgets(buffer.data(), buffer.size(), pipe) != nullptr) out = buffer.data();
  if (pipe != nullptr) ::pclose(pipe);
  return out.substr(0, out.find(' '));
}

TEST(CacheName, CksumAsPosix) {
  for (const std::string& text : std::vector<std::string>{"", "a", "hello world\n", "/work/shared/meshes/random_objects\n",
                                                          std::string(300, 'x'), std::string(70000, '\xff')}) {
    const fs::path file = scratch("cksum.bin");
    writeText(file, text);
    EXPECT_EQ(std::to_string(deepbin::posixCksum(text)), posixCksumOfFile(file)) << "text of " << text.size() << " bytes";
  }
}

TEST(CacheName, SameTablesSameNameOtherTablesOtherName) {
  writeText(scratch("g1.toml"), "[gripper]\nmax_opening_m = 0.04  # narrower\n\n[learner]\nbatch_size = 4\n");
  writeText(scratch("g1_again.toml"), "  [ gripper ]  # the jaws\nmax_opening_m   =   0.04  # same\n# only a comment\n\n[sim]\nerp = 0.3\n");
  writeText(scratch("g2.toml"), "[gripper]\nmax_opening_m = 0.045\n");
  writeText(scratch("q.toml"), "[grasps.quality]\ncone_facets = 6\n");
  writeText(scratch("learner.toml"), "[learner]\nbatch_size = 3\n[planner.check]\ncheck_crate = false\n");
  EXPECT_EQ(nameOf("", ""), "builtin.bin");
  EXPECT_EQ(nameOf("", kDefault), "builtin.bin");
  EXPECT_EQ(nameOf("", scratch("learner.toml").string()), "builtin.bin") << "no grasp table: the default's file";
  const std::string g1 = nameOf("", scratch("g1.toml").string());
  EXPECT_EQ(g1.rfind("builtin-config", 0), 0u) << g1;
  EXPECT_EQ(nameOf("", scratch("g1.toml").string()), g1) << "same config, same name";
  EXPECT_EQ(nameOf("", scratch("g1_again.toml").string()), g1) << "same tables (other blanks, comments, sim)";
  const std::set<std::string> distinct{nameOf("", ""), g1, nameOf("", scratch("g2.toml").string()),
                                       nameOf("", scratch("q.toml").string())};
  EXPECT_EQ(distinct.size(), 4u) << "different grasp tables, different names";
}

TEST(CacheName, CatalogNamedAfterItsFolderByRealPath) {
  const fs::path folder = scratch("my meshes");
  fs::create_directories(folder);
  fs::create_directories(scratch("elsewhere") / "my meshes");
  const std::string name = nameOf(folder.string(), "");
  EXPECT_EQ(name.rfind("my meshes-", 0), 0u) << name;
  EXPECT_EQ(nameOf(folder.string() + "/", ""), name) << "a trailing slash is the same folder";
  EXPECT_NE(nameOf((scratch("elsewhere") / "my meshes").string(), ""), name) << "same folder name, other path";
  writeText(scratch("g2.toml"), "[gripper]\nmax_opening_m = 0.045\n");
  EXPECT_NE(nameOf(folder.string(), scratch("g2.toml").string()), name);
}

TEST(CacheName, UnreadableInputsNamed) {
  try {
    nameOf("", scratch("missing.toml").string());
    ADD_FAILURE() << "no error for a missing config";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.toml"), std::string::npos) << e.what();
  }
  try {
    nameOf(scratch("no such folder").string(), "");
    ADD_FAILURE() << "no error for a missing catalog folder";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no such folder"), std::string::npos) << e.what();
  }
}

}  // namespace
