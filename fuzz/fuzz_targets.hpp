// Every fuzz target by name (= its corpus folder fuzz/corpus/<name>/ and the libFuzzer binary
// fuzz_<name>): the decoders and loaders of fuzz_checks.hpp, then the consumers of
// consumer_checks.hpp. CMake's DEEPBIN_FUZZ_TARGETS lists the same names (checked by ctest).
#pragma once

#include "fuzz/consumer_checks.hpp"
#include "fuzz/fuzz_checks.hpp"

#include <stdexcept>
#include <string>
#include <vector>

namespace deepbin::fuzz {

struct Target {
  const char* name;
  Outcome (*check)(const std::uint8_t*, std::size_t);
};

inline const std::vector<Target>& allTargets() {
  static const std::vector<Target> targets = {
      {"pile_state", &checkMessage<deepbin::pile_state_t>},
      {"grasp_candidates", &checkMessage<deepbin::grasp_candidates_t>},
      {"grasp_action", &checkMessage<deepbin::grasp_action_t>},
      {"step_result", &checkMessage<deepbin::step_result_t>},
      {"sim_info", &checkMessage<deepbin::sim_info_t>},
      {"mesh_obj", &checkObj},
      {"mesh_stl", &checkStl},
      {"mesh_ply", &checkPly},
      {"urdf", &checkUrdf},
      {"config", &checkConfig},
      {"planner_state", &checkPlannerState},
      {"sim_action", &checkSimAction},
      {"agent_messages", &checkAgentMessages},
  };
  return targets;
}

inline const Target& targetNamed(const std::string& name) {
  for (const Target& target : allTargets()) {
    if (name == target.name) return target;
  }
  throw std::invalid_argument("no fuzz target named '" + name + "'");
}

}  // namespace deepbin::fuzz
