// Every saved fuzz input (fuzz/corpus/<target>/seed_* and regressions/*) run through the same
// checks as the fuzz targets, with the normal compiler: each must give a clean rejection or a
// valid result, so that every crash the fuzzers found stays fixed.
#include "fuzz/fuzz_targets.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>
#include <iostream>

namespace deepbin::fuzz {
namespace {

namespace fs = std::filesystem;

fs::path corpusDir() { return fs::path(DEEPBIN_SOURCE_DIR) / "fuzz" / "corpus"; }

std::vector<fs::path> filesIn(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().filename().string()[0] != '.') files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// Runs one saved input; returns its outcome. A PropertyViolation or any other exception
/// fails the test naming the file; a crash kills the test, whose log names the file last.
Outcome runInput(const Target& target, const fs::path& file) {
  std::cout << "[ input    ] " << target.name << " " << file.filename().string() << std::endl;
  const std::string bytes = readBytes(file);
  try {
    return target.check(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  } catch (const std::exception& error) {
    ADD_FAILURE() << file << ": " << error.what();
  }
  return Outcome::Rejected;
}

class CorpusRegression : public ::testing::TestWithParam<std::string> {};

TEST_P(CorpusRegression, EverySavedInputIsRejectedCleanlyOrValid) {
  const Target& target = targetNamed(GetParam());
  const fs::path dir = corpusDir() / target.name;
  int seeds = 0;
  for (const fs::path& file : filesIn(dir)) {
    const Outcome outcome = runInput(target, file);
    if (file.filename().string().rfind("seed_", 0) == 0) {
      // The seeds are valid inputs (written by fuzz_make_seed_corpus): they must be accepted.
      EXPECT_EQ(outcome, Outcome::Accepted) << file;
      ++seeds;
    }
  }
  EXPECT_GE(seeds, 2) << "seed inputs missing in " << dir;
  for (const fs::path& regression : filesIn(dir / "regressions")) runInput(target, regression);
}

std::vector<std::string> targetNames() {
  std::vector<std::string> names;
  for (const Target& target : allTargets()) names.push_back(target.name);
  return names;
}

// `deepbin fuzz` runs (and CMake builds) the targets of DEEPBIN_FUZZ_TARGETS: the same as here.
TEST(FuzzTargets, CMakesListIsEveryCheckedTarget) {
  std::istringstream words(DEEPBIN_FUZZ_TARGETS);
  std::vector<std::string> listed;
  for (std::string w; words >> w;) listed.push_back(w);
  EXPECT_EQ(listed, targetNames());
}

INSTANTIATE_TEST_SUITE_P(AllTargets, CorpusRegression, ::testing::ValuesIn(targetNames()),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

}  // namespace
}  // namespace deepbin::fuzz
