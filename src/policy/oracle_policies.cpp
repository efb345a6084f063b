// Lowest/highest oracle policies (see oracle_policies.hpp).
#include "policy/oracle_policies.hpp"

#include <stdexcept>

namespace deepbin {

OraclePolicy parseOraclePolicy(const std::string& name) {
  if (name == "lowest") return OraclePolicy::Lowest;
  if (name == "highest") return OraclePolicy::Highest;
  throw std::invalid_argument("oracle policy '" + name + "' is not one of: lowest, highest");
}

const char* toString(OraclePolicy policy) {
  return policy == OraclePolicy::Lowest ? "lowest" : "highest";
}

int chooseOracleSlot(OraclePolicy policy, const PileState& state) {
  if (state.items.empty()) return -1;
  std::size_t best = 0;
  for (std::size_t i = 0; i < state.items.size(); ++i) {
    const ItemPose& item = state.items[i];
    const double z = item.position_m.z();
    const double best_z = state.items[best].position_m.z();
    const bool better = policy == OraclePolicy::Lowest ? z < best_z : z > best_z;
    if (better || (z == best_z && item.item_id < state.items[best].item_id)) best = i;
  }
  return static_cast<int>(best);
}

GraspAction oracleRemoveAction(const ItemPose& item) {
  GraspAction action;
  action.kind = GraspAction::Kind::OracleRemove;
  action.item_id = item.item_id;
  action.x_m = item.position_m.x();
  action.y_m = item.position_m.y();
  action.depth_m = item.position_m.z();
  action.p_grasp = 1.0;
  return action;
}

GraspAction chooseOracleAction(OraclePolicy policy, const PileState& state) {
  const int slot = chooseOracleSlot(policy, state);
  if (slot < 0) {
    GraspAction none;
    none.kind = GraspAction::Kind::NoCandidate;
    return none;
  }
  return oracleRemoveAction(state.items[static_cast<std::size_t>(slot)]);
}

}  // namespace deepbin
