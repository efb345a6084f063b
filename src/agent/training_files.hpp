// Files of a training run read back on --resume (curve.csv, curve_workers.csv) and the
// per-episode worker table (row,worker_id,episode_id,steps,return) the agent writes.
#pragma once

#include "evaluation/episode_stats.hpp"
#include "learner/dqn_agent.hpp"

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace deepbin::agent {

/// Episodes of an earlier run's curve.csv up to `max_step`, appended to `curve` (resume).
/// Nothing when the file is missing; throws naming the file and line for a short line.
void reloadCurve(const std::filesystem::path& path, std::int64_t max_step, LearningCurve& curve);

/// The first `rows` data lines of a curve_workers.csv (those of the curve rows a resume kept);
/// none when the file is missing (a run from before it existed). Throws for a malformed line.
std::vector<std::string> reloadWorkerRows(const std::filesystem::path& path, std::size_t rows);

/// How many of the first `rows` data lines of a curve_workers.csv are there (read line by line,
/// nothing kept); checked as reloadWorkerRows does. 0 when the file is missing.
std::size_t countWorkerRows(const std::filesystem::path& path, std::size_t rows);

/// The header line of a worker episodes table, and its row `row` (both with their newline).
const std::string& workerEpisodesCsvHeader();
std::string workerEpisodeRow(std::size_t row, int worker_id, const EpisodeRecord& record);

/// The text of a worker episodes table: `earlier_rows` (verbatim, resume) first, then one row
/// per record with the worker it came from (records[i] from record_workers[i]).
std::string workerEpisodesCsv(const std::vector<std::string>& earlier_rows, const std::vector<EpisodeRecord>& records,
                              const std::vector<int>& record_workers);

}  // namespace deepbin::agent
