// Tests of the grasp histogram's plot: Debian's gnuplot (found by its path, started without a
// shell) renders a PNG from the CSV; a gnuplot error is a false return with the reason.
#include "graspdb/grasp_statistics.hpp"

#include "scratch_dir.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace deepbin {
namespace {

namespace fs = std::filesystem;

TEST(GraspHistogramPlot, GnuplotRendersThePngAndReportsItsFailures) {
  const fs::path dir = test::processScratchDir("deepbin_grasp_plot_test") / "with space";  // one argv entry
  fs::create_directories(dir);
  GraspHistogram histogram;
  histogram.bins = 4;
  histogram.fc_upper = 0.004;
  histogram.fc_counts = {5, 3, 2, 1};
  histogram.pg_counts = {0, 1, 4, 2};
  writeHistogramCsv(histogram, dir / "histogram.csv");

  std::string why;
  ASSERT_TRUE(plotHistogramPng(dir / "histogram.csv", dir / "histogram.png", 0.003, why)) << why;
  std::ifstream png(dir / "histogram.png", std::ios::binary);
  char magic[4] = {};
  png.read(magic, 4);
  EXPECT_EQ(std::string(magic, 4), "\x89PNG");
  EXPECT_TRUE(fs::exists(dir / "histogram.png.gp"));

  // gnuplot exits non-zero on a CSV that is not there.
  why.clear();
  EXPECT_FALSE(plotHistogramPng(dir / "missing.csv", dir / "missing.png", 0.003, why));
  EXPECT_NE(why.find("gnuplot failed on " + (dir / "missing.png.gp").string()), std::string::npos) << why;
}

}  // namespace
}  // namespace deepbin
