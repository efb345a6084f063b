// The seed paper's ordering of the non-learning policies (see paper_ordering.hpp).
#include "evaluation/paper_ordering.hpp"

namespace deepbin {

const std::vector<PaperOrderingStep>& paperOrdering() {
  static const std::vector<PaperOrderingStep> steps = {
      {"lowest", "<"}, {"random", "<="}, {"greedy", "<"}, {"greedy_highest", "<"}, {"highest", ""}};
  return steps;
}

std::vector<std::string> paperOrderedPolicies() {
  std::vector<std::string> names;
  for (const PaperOrderingStep& step : paperOrdering()) names.push_back(step.policy);
  return names;
}

}  // namespace deepbin
