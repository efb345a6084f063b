// A test process's own scratch folder under the temp dir (<prefix>_<pid>), removed after the
// last test when every test of the process passed, kept for a look when one failed: test runs
// leave nothing behind in /tmp. Include it in a test file and call processScratchDir(prefix).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <mutex>
#include <set>
#include <string>
#include <system_error>

namespace deepbin::test {

/// The folders processScratchDir made in this process.
inline std::set<std::filesystem::path>& scratchRoots() {
  static std::set<std::filesystem::path> roots;
  return roots;
}
inline std::mutex& scratchRootsMutex() {
  static std::mutex m;
  return m;
}

/// Removes every scratch folder of this process once all its tests are done, if they passed.
class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    if (!::testing::UnitTest::GetInstance()->Passed()) return;  // keep them for a look
    const std::lock_guard<std::mutex> lock(scratchRootsMutex());
    for (const std::filesystem::path& root : scratchRoots()) {
      std::error_code ignored;
      std::filesystem::remove_all(root, ignored);
    }
    scratchRoots().clear();
  }
};
inline ::testing::Environment* const kScratchCleanup = ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

/// <temp dir>/<prefix>_<pid>, created if missing.
inline std::filesystem::path processScratchDir(const std::string& prefix) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::lock_guard<std::mutex> lock(scratchRootsMutex());
  scratchRoots().insert(dir);
  return dir;
}

}  // namespace deepbin::test
