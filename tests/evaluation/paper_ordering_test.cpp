// Tests of the paper's policy ordering: the five non-learning policies from the weakest to the
// strongest, with the paper's relations.
#include "evaluation/paper_ordering.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <string>
#include <vector>

namespace deepbin {
namespace {

TEST(PaperOrdering, LowestRandomGreedyGreedyHighestHighest) {
  const std::vector<std::string> expected = {"lowest", "random", "greedy", "greedy_highest", "highest"};
  EXPECT_EQ(paperOrderedPolicies(), expected);
  const std::vector<PaperOrderingStep>& steps = paperOrdering();
  ASSERT_EQ(steps.size(), expected.size());
  const std::vector<std::string> relations = {"<", "<=", "<", "<", ""};
  for (std::size_t i = 0; i < steps.size(); ++i) {
    EXPECT_EQ(steps[i].policy, expected[i]);
    EXPECT_EQ(steps[i].relation_to_next, relations[i]) << steps[i].policy;
  }
}

}  // namespace
}  // namespace deepbin
