// Test helpers of the catalog tests: a temporary folder to write files into, OBJ text of
// cubes, and catching a CatalogError's message.
#pragma once

#include "catalog/catalog.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <sstream>

namespace deepbin::test {

namespace fs = std::filesystem;

/// A fresh folder under the system temp dir, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = fs::temp_directory_path() /
            ("deepbin_import_test_" + std::to_string(stamp) + "_" + std::to_string(counter++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path file = path_ / name;
    fs::create_directories(file.parent_path());
    std::ofstream(file) << text;
    return file;
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

/// OBJ text of an axis-aligned cube (edge `edge`, centred at `center`), 12 triangles,
/// as object `name`; `first_vertex` is the OBJ index (1-based) of its first vertex.
inline std::string objCube(const std::string& name, double edge, const Eigen::Vector3d& center, int first_vertex = 1,
                    bool drop_last_triangle = false) {
  std::ostringstream out;
  out << "o " << name << "\n";
  for (int i = 0; i < 8; ++i) {
    out << "v " << center.x() + (i & 1 ? 0.5 : -0.5) * edge << " " << center.y() + (i & 2 ? 0.5 : -0.5) * edge << " "
        << center.z() + (i & 4 ? 0.5 : -0.5) * edge << "\n";
  }
  const int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                            {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  for (int f = 0; f < (drop_last_triangle ? 11 : 12); ++f) {
    out << "f " << faces[f][0] + first_vertex << " " << faces[f][1] + first_vertex << " " << faces[f][2] + first_vertex
        << "\n";
  }
  return out.str();
}

inline std::string catchMessage(const std::function<void()>& action) {
  try {
    action();
  } catch (const CatalogError& error) {
    return error.what();
  }
  return "(no CatalogError thrown)";
}

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "'" << (text) << "' lacks '" << (part) << "'"

}  // namespace deepbin::test
