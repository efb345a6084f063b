// The seed paper's ordering of its five non-learning policies by mean return (seed §3.5,
// Table 2): lowest < random <= greedy < greedy_highest < highest. The one definition that
// `bench episodes` (its neighbours' p values), deepbin_compare (the ordering check) and the
// main job's baselines (`deepbin run`) follow.
#pragma once

#include <string>
#include <vector>

namespace deepbin {

/// One policy of the ordering and what the paper claims of the next one: "<" (the next has
/// the higher mean return, significantly), "<=" (the next is not significantly lower), ""
/// for the last.
struct PaperOrderingStep {
  std::string policy;
  std::string relation_to_next;
};

/// The five steps, from the weakest policy (lowest) to the strongest (highest).
const std::vector<PaperOrderingStep>& paperOrdering();

/// The five policies' names in that order.
std::vector<std::string> paperOrderedPolicies();

}  // namespace deepbin
