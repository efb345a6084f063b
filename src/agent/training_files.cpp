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
  curve.markWritten();  // those rows are the file's first lines: a save copies them, cuts what follows
}

namespace {
/// Reads the first `rows` data lines of a curve_workers.csv, checking each, handing each to `keep`.
template <typename Keep>
void readWorkerRows(const std::filesystem::path& path, std::size_t rows, Keep keep) {
  std::ifstream in(path);
  if (!in) return;
  std::string line;
  std::getline(in, line);  // header: row,worker_id,episode_id,steps,return
  std::size_t kept = 0;
  while (kept < rows && std::getline(in, line)) {
    if (std::count(line.begin(), line.end(), ',') != 4 || line.rfind(std::to_string(kept) + ",", 0) != 0) {
      throw std::runtime_error(fmt::format("'{}' line {}: expected row {} as row,worker_id,episode_id,steps,return, got '{}'",
                                           path.string(), kept + 2, kept, line));
    }
    keep(line);
    ++kept;
  }
}
}  // namespace

std::vector<std::string> reloadWorkerRows(const std::filesystem::path& path, std::size_t rows) {
  std::vector<std::string> kept;
  readWorkerRows(path, rows, [&kept](const std::string& line) { kept.push_back(line); });
  return kept;
}

std::size_t countWorkerRows(const std::filesystem::path& path, std::size_t rows) {
  std::size_t count = 0;
  readWorkerRows(path, rows, [&count](const std::string&) { ++count; });
  return count;
}

const std::string& workerEpisodesCsvHeader() {
  static const std::string header = "row,worker_id,episode_id,steps,return\n";
  return header;
}

std::string workerEpisodeRow(std::size_t row, int worker_id, const EpisodeRecord& record) {
  return fmt::format("{},{},{},{},{:.17g}\n", row, worker_id, record.episode_id, record.steps, record.discounted_return);
}

std::string workerEpisodesCsv(const std::vector<std::string>& earlier_rows, const std::vector<EpisodeRecord>& records,
                              const std::vector<int>& record_workers) {
  std::string csv = workerEpisodesCsvHeader();
  for (const std::string& row : earlier_rows) csv += row + '\n';
  for (std::size_t i = 0; i < records.size(); ++i) {
    csv += workerEpisodeRow(earlier_rows.size() + i, record_workers[i], records[i]);
  }
  return csv;
}

}  // namespace deepbin::agent
