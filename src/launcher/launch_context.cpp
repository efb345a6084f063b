// The launcher's paths and log line (see launch_context.hpp).
#include "launcher/launch_context.hpp"

#include <sched.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>

namespace deepbin::launcher {

LaunchContext LaunchContext::fromExecutable() {
  std::error_code error;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) throw LaunchError("cannot read /proc/self/exe: " + error.message());
  LaunchContext context;
  context.apps = exe.parent_path();
  context.build = context.apps.parent_path();
  const char* root = std::getenv("DEEPBIN_ROOT");
  context.root = (root != nullptr && *root != '\0') ? std::filesystem::path(root) : std::filesystem::path(DEEPBIN_SOURCE_DIR);
  return context;
}

supervisor::Supervisor::Options LaunchContext::supervisorOptions() const {
  supervisor::Supervisor::Options options;
  options.guard_path = app("deepbin_child_guard");
  options.grace_s = 5.0;
  options.log_tail_lines = 20;
  return options;
}

void log(const std::string& text) { std::fprintf(stderr, "[deepbin] %s\n", text.c_str()); }

int availableCores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return 1;
}

}  // namespace deepbin::launcher
