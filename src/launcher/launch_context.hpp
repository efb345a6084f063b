// Where the launcher finds things (the source tree, the build, its executables, the Debian
// tools), its log lines ("[deepbin] ...") and its error type: a LaunchError ends a command
// with "[deepbin] error: <message>" and exit status 1, as the bash script's `die` did.
#pragma once

#include "supervisor/supervisor.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>

namespace deepbin::launcher {

class LaunchError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct LaunchContext {
  std::filesystem::path root;   // the source tree (configs/, runs/)
  std::filesystem::path build;  // the build folder (graspdb/, java/)
  std::filesystem::path apps;   // build/apps: the deepbin executables

  /// From this executable's own path (build/apps/deepbin): build is its folder's parent;
  /// root is $DEEPBIN_ROOT, else the source tree it was built from.
  static LaunchContext fromExecutable();
  /// build/apps/<name>.
  std::string app(const std::string& name) const { return (apps / name).string(); }
  /// The supervisor's settings (the child guard next to the apps).
  supervisor::Supervisor::Options supervisorOptions() const;
};

/// "[deepbin] <text>" on stderr.
void log(const std::string& text);

/// CPUs this process may run on (nproc).
int availableCores();

}  // namespace deepbin::launcher
