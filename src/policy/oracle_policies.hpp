// The bound policies of seed §3.5: always remove the lowest (or the highest) item of the
// pile unconditionally. They need no planner and give the lower/upper reference returns.
#pragma once

#include "mdp/pile_types.hpp"

#include <string>

namespace deepbin {

enum class OraclePolicy { Lowest, Highest };

/// "lowest" / "highest"; throws std::invalid_argument naming the value otherwise.
OraclePolicy parseOraclePolicy(const std::string& name);
const char* toString(OraclePolicy policy);

/// The slot (index into state.items) of the item with the smallest (Lowest) or largest
/// (Highest) centre-of-mass z; ties broken by the smaller item id. -1 for an empty pile.
int chooseOracleSlot(OraclePolicy policy, const PileState& state);

/// The OracleRemove action of `item`: removed unconditionally (p_grasp 1), at its centre.
GraspAction oracleRemoveAction(const ItemPose& item);

/// oracleRemoveAction of chooseOracleSlot's item; an empty pile gives a NoCandidate action.
GraspAction chooseOracleAction(OraclePolicy policy, const PileState& state);

}  // namespace deepbin
