// Summary figures of a grasp database and the histogram of FC and p_g (the seed's Figure
// 1) as CSV, plotted to PNG by gnuplot when it is installed.
#pragma once

#include "graspdb/grasp.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace deepbin {

struct GraspDatabaseSummary {
  std::size_t items = 0;
  std::size_t grasps = 0;                 // stored (kept) grasps
  double grasps_per_item_mean = 0.0;
  std::size_t items_without_grasps = 0;
  std::size_t candidates = 0;             // distinct antipodal candidates evaluated
  double fraction_fc_above_0_001 = 0.0;   // of the candidates
  double fraction_fc_above_0_002 = 0.0;   // of the candidates
  double fc90 = 0.0;
};
GraspDatabaseSummary summarize(const GraspDatabase& database);

/// Equal-width bins: FC of all candidates over [0, fc_upper) (fc_upper: the largest
/// candidate FC, values at it in the last bin), p_g of the stored grasps over [0, 0.9].
struct GraspHistogram {
  int bins = 0;
  double fc_upper = 0.0;
  std::vector<std::size_t> fc_counts;  // (bins)
  std::vector<std::size_t> pg_counts;  // (bins)
};
/// Throws std::invalid_argument when bins < 1.
GraspHistogram graspHistogram(const GraspDatabase& database, int bins = 40);

/// CSV with a header row: bin, fc_lo, fc_hi, fc_count, pg_lo, pg_hi, pg_count. Throws
/// std::runtime_error naming the path when it cannot be written.
void writeHistogramCsv(const GraspHistogram& histogram, const std::filesystem::path& csv_path);

/// Plots the CSV to a PNG with gnuplot (Debian's /usr/bin/gnuplot, never the first on PATH;
/// pngcairo, else png). Returns false with `why` when gnuplot is not installed or fails; never
/// throws for that.
bool plotHistogramPng(const std::filesystem::path& csv_path, const std::filesystem::path& png_path, double fc90,
                      std::string& why);

}  // namespace deepbin
