// Resume input (curve.csv, curve_workers.csv) and the worker episodes table.
#include "agent/training_files.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace deepbin::agent {

void reloadCurve(const std::filesystem::path& path, std::int64_t max_step, LearningCurve& curve) {
  std::ifstream in(path);
  if (!in) return;
  std::string line;
  std::getline(in, line);  // header: episode,step,return,running_average,epsilon,loss
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    if (cells.size() < 6) {
      throw std::runtime_error(fmt::format("'{}' line {}: {} cells, expected 6", path.string(), line_number, cells.size()));
    }
    const std::int64_t step = std::stoll(cells[1]);
    if (step > max_step) break;
    curve.addEpisode(step, std::stod(cells[2]), std::stod(cells[4]), std::stod(cells[5]));
  }
}

std::vector<std::string> reloadWorkerRows(const std::filesystem::path& path, std::size_t rows) {
  std::vector<std::string> kept;
  std::ifstream in(path);
  if (!in) return kept;
  std::string line;
  std::getline(in, line);  // header: row,worker_id,episode_id,steps,return
  while (kept.size() < rows && std::getline(in, line)) {
    if (std::count(line.begin(), line.end(), ',') != 4 || line.rfind(std::to_string(kept.size()) + ",", 0) != 0) {
      throw std::runtime_error(fmt::format("'{}' line {}: expected row {} as row,worker_id,episode_id,steps,return, got '{}'",
                                           path.string(), kept.size() + 2, kept.size(), line));
    }
    kept.push_back(line);
  }
  return kept;
}

std::string workerEpisodesCsv(const std::vector<std::string>& earlier_rows, const std::vector<EpisodeRecord>& records,
                              const std::vector<int>& record_workers) {
  std::string csv = "row,worker_id,episode_id,steps,return\n";
  for (const std::string& row : earlier_rows) csv += row + '\n';
  for (std::size_t i = 0; i < records.size(); ++i) {
    csv += fmt::format("{},{},{},{},{:.17g}\n", earlier_rows.size() + i, record_workers[i], records[i].episode_id,
                       records[i].steps, records[i].discounted_return);
  }
  return csv;
}

}  // namespace deepbin::agent
