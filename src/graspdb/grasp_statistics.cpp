// Grasp database figures, the FC / p_g histogram CSV and its gnuplot rendering (Debian's
// gnuplot by its path, started without a shell).
#include "graspdb/grasp_statistics.hpp"

#include "files/atomic_file.hpp"
#include "files/tool_paths.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

extern char** environ;

namespace deepbin {
namespace {

/// Runs `argv` (argv[0] an absolute path) to its end, its stderr into this process's stdout
/// (as "2>&1" did); the exit code, or -1 with `why` when it could not be started or was killed.
int runToEnd(std::vector<std::string> argv, std::string& why) {
  std::vector<char*> args;
  for (std::string& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int error = ::posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (error != 0) {
    why = argv[0] + " could not be started: " + std::strerror(error);
    return -1;
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      why = argv[0] + ": waitpid failed: " + std::strerror(errno);
      return -1;
    }
  }
  if (!WIFEXITED(status)) {
    why = argv[0] + " was killed by signal " + std::to_string(WTERMSIG(status));
    return -1;
  }
  return WEXITSTATUS(status);
}

std::size_t binOf(double value, double upper, int bins) {
  if (!(upper > 0.0)) return 0;
  const double scaled = value / upper * bins;
  return static_cast<std::size_t>(std::clamp(scaled, 0.0, static_cast<double>(bins - 1)));
}

}  // namespace

GraspDatabaseSummary summarize(const GraspDatabase& database) {
  GraspDatabaseSummary summary;
  summary.items = database.items.size();
  summary.fc90 = database.fc90;
  std::size_t above_1 = 0, above_2 = 0;
  for (const ItemGrasps& item : database.items) {
    summary.grasps += item.grasps.size();
    if (item.grasps.empty()) ++summary.items_without_grasps;
    summary.candidates += item.candidate_ferrari_canny.size();
    for (const double fc : item.candidate_ferrari_canny) {
      above_1 += fc > 0.001;
      above_2 += fc > 0.002;
    }
  }
  if (summary.items > 0) summary.grasps_per_item_mean = static_cast<double>(summary.grasps) / summary.items;
  if (summary.candidates > 0) {
    summary.fraction_fc_above_0_001 = static_cast<double>(above_1) / summary.candidates;
    summary.fraction_fc_above_0_002 = static_cast<double>(above_2) / summary.candidates;
  }
  return summary;
}

GraspHistogram graspHistogram(const GraspDatabase& database, int bins) {
  if (bins < 1) throw std::invalid_argument("graspHistogram: bins must be >= 1, got " + std::to_string(bins));
  GraspHistogram histogram;
  histogram.bins = bins;
  histogram.fc_counts.assign(static_cast<std::size_t>(bins), 0);
  histogram.pg_counts.assign(static_cast<std::size_t>(bins), 0);
  for (const ItemGrasps& item : database.items)
    for (const double fc : item.candidate_ferrari_canny) histogram.fc_upper = std::max(histogram.fc_upper, fc);
  for (const ItemGrasps& item : database.items) {
    for (const double fc : item.candidate_ferrari_canny) ++histogram.fc_counts[binOf(fc, histogram.fc_upper, bins)];
    for (const Grasp& grasp : item.grasps) ++histogram.pg_counts[binOf(grasp.p_grasp, 0.9, bins)];
  }
  return histogram;
}

void writeHistogramCsv(const GraspHistogram& histogram, const std::filesystem::path& csv_path) {
  if (csv_path.has_parent_path()) std::filesystem::create_directories(csv_path.parent_path());
  std::ostringstream out;
  out << "bin,fc_lo,fc_hi,fc_count,pg_lo,pg_hi,pg_count\n";
  const double fc_step = histogram.fc_upper / histogram.bins, pg_step = 0.9 / histogram.bins;
  for (int b = 0; b < histogram.bins; ++b) {
    out << b << ',' << b * fc_step << ',' << (b + 1) * fc_step << ',' << histogram.fc_counts[b] << ','
        << b * pg_step << ',' << (b + 1) * pg_step << ',' << histogram.pg_counts[b] << '\n';
  }
  writeFileAtomically(csv_path, out.str());
}

bool plotHistogramPng(const std::filesystem::path& csv_path, const std::filesystem::path& png_path, double fc90,
                      std::string& why) {
  std::string gnuplot;
  try {
    gnuplot = resolveDebianTool("gnuplot", "gnuplot-nox");
  } catch (const std::runtime_error& error) {
    why = error.what();  // "/usr/bin/gnuplot is missing or not executable (Debian package gnuplot-nox)"
    return false;
  }
  std::filesystem::path script_path = png_path;
  script_path += ".gp";
  {
    std::ostringstream script;
    script << "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) { set terminal pngcairo size 1000,420 } "
              "else { set terminal png size 1000,420 }\n"
           << "set output '" << png_path.string() << "'\n"
           << "set datafile separator ','\nset key off\nset style fill solid 0.8 border -1\n"
           << "set multiplot layout 1,2 title 'Grasp database'\n"
           << "set title 'Ferrari-Canny L1 of all antipodal candidates'\nset xlabel 'FC'\nset ylabel 'grasps'\n"
           << "set arrow 1 from 0.001, graph 0 to 0.001, graph 1 nohead dt 2 lc rgb 'red'\n"
           << "set arrow 2 from " << fc90 << ", graph 0 to " << fc90 << ", graph 1 nohead dt 3 lc rgb 'blue'\n"
           << "plot '" << csv_path.string() << "' every ::1 using (($2+$3)/2):4:($3-$2) with boxes lc rgb '#4472c4'\n"
           << "unset arrow 1\nunset arrow 2\n"
           << "set title 'grasp success probability p_g (stored grasps)'\nset xlabel 'p_g'\n"
           << "plot '" << csv_path.string() << "' every ::1 using (($5+$6)/2):7:($6-$5) with boxes lc rgb '#ed7d31'\n"
           << "unset multiplot\n";
    try {
      writeFileAtomically(script_path, script.str());
    } catch (const FileError& error) {
      why = error.what();
      return false;
    }
  }
  std::string spawn_problem;
  const int exit_code = runToEnd({gnuplot, script_path.string()}, spawn_problem);
  if (exit_code != 0 || !std::filesystem::exists(png_path)) {
    why = "gnuplot failed on " + script_path.string() + (spawn_problem.empty() ? "" : " (" + spawn_problem + ")");
    return false;
  }
  return true;
}

}  // namespace deepbin
