// The grasp database cache file names (graspdb/cache_name.hpp): cksum as POSIX cksum (the names
// existing caches have), "-config<cksum>" exactly when the identity differs from the default's,
// a catalog named after its folder, a folder that cannot be resolved an error naming it. The
// identities from parsed configs: tests/config/config_identity_test.cpp.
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

/// The name with `identity` against the default identity "defaults".
std::string nameOf(const std::string& catalog, const std::string& identity = "defaults") {
  return deepbin::graspdbCacheName(catalog, identity, "defaults");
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

TEST(CacheName, ConfigSuffixOnlyForAnotherIdentity) {
  EXPECT_EQ(nameOf(""), "builtin.bin");
  const std::string other = "[gripper]\nmax_opening_m = 0.04\n";
  EXPECT_EQ(nameOf("", other), "builtin-config" + std::to_string(deepbin::posixCksum(other)) + ".bin");
  EXPECT_NE(nameOf("", other), nameOf("", other + " "));
}

TEST(CacheName, CatalogNamedAfterItsFolderByRealPath) {
  const fs::path folder = scratch("my meshes");
  fs::create_directories(folder);
  fs::create_directories(scratch("elsewhere") / "my meshes");
  const std::string name = nameOf(folder.string());
  EXPECT_EQ(name.rfind("my meshes-", 0), 0u) << name;
  EXPECT_EQ(nameOf(folder.string() + "/"), name) << "a trailing slash is the same folder";
  EXPECT_NE(nameOf((scratch("elsewhere") / "my meshes").string()), name) << "same folder name, other path";
  EXPECT_NE(nameOf(folder.string(), "other"), name);
}

TEST(CacheName, MissingFolderNamed) {
  try {
    nameOf(scratch("no such folder").string());
    ADD_FAILURE() << "no error for a missing catalog folder";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no such folder"), std::string::npos) << e.what();
  }
}

}  // namespace
