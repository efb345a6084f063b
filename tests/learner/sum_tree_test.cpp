// Tests of the sum tree behind prioritized replay: totals after updates, proportional
// finding (every boundary, zero weights never found), draw frequencies, bad input.
#include "learner/sum_tree.hpp"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

namespace deepbin {
namespace {

TEST(SumTree, TotalFollowsEveryUpdate) {
  SumTree tree(5);  // not a power of two: padded leaves stay 0
  EXPECT_EQ(tree.total(), 0.0);
  const double w[5] = {1.0, 0.0, 2.5, 0.5, 4.0};
  for (int i = 0; i < 5; ++i) tree.set(i, w[i]);
  EXPECT_DOUBLE_EQ(tree.total(), 8.0);
  tree.set(2, 0.25);
  EXPECT_DOUBLE_EQ(tree.total(), 5.75);
  EXPECT_EQ(tree.get(2), 0.25);
  // Many updates: every node is recomputed from its children, so the total is the exact sum.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  SumTree big(1000);
  double last[1000] = {};
  for (int k = 0; k < 100000; ++k) {
    const int i = static_cast<int>(rng() % 1000);
    last[i] = u(rng);
    big.set(i, last[i]);
  }
  double sum = 0.0;
  for (double v : last) sum += v;
  EXPECT_NEAR(big.total(), sum, 1e-9 * sum);
}

TEST(SumTree, FindsTheIntervalHoldingTheValue) {
  SumTree tree(6);
  const double w[6] = {1.0, 0.0, 2.0, 0.0, 3.0, 0.0};  // cumulative: [0,1) [1,3) [3,6)
  for (int i = 0; i < 6; ++i) tree.set(i, w[i]);
  EXPECT_EQ(tree.find(0.0), 0);
  EXPECT_EQ(tree.find(0.999), 0);
  EXPECT_EQ(tree.find(1.0), 2);
  EXPECT_EQ(tree.find(2.999), 2);
  EXPECT_EQ(tree.find(3.0), 4);
  // At or past the total, and below 0: clamped, still a leaf of weight > 0.
  EXPECT_EQ(tree.find(6.0), 4);
  EXPECT_EQ(tree.find(1e9), 4);
  EXPECT_EQ(tree.find(-1.0), 0);
  tree.set(0, 0.0);
  EXPECT_EQ(tree.find(0.0), 2);  // the first weight is 0 now: never found
}

TEST(SumTree, DrawsInProportionToTheWeights) {
  SumTree tree(7);
  const double w[7] = {1, 2, 0, 4, 8, 0, 1};
  for (int i = 0; i < 7; ++i) tree.set(i, w[i]);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int counts[7] = {};
  const int n = 160000;
  for (int k = 0; k < n; ++k) ++counts[tree.find(u(rng) * tree.total())];
  EXPECT_EQ(counts[2], 0);
  EXPECT_EQ(counts[5], 0);
  // Chi-square over the 5 drawable indices (4 dof): 99.9% quantile 18.47.
  double chi2 = 0.0;
  for (int i = 0; i < 7; ++i) {
    if (w[i] == 0) continue;
    const double expected = n * w[i] / 16.0;
    chi2 += (counts[i] - expected) * (counts[i] - expected) / expected;
  }
  EXPECT_LT(chi2, 18.47);
}

TEST(SumTree, RejectsBadInput) {
  EXPECT_THROW(SumTree(-1), std::invalid_argument);
  EXPECT_THROW(SumTree((1 << 30) + 1), std::invalid_argument);
  SumTree tree(3);
  EXPECT_THROW(tree.find(0.5), std::logic_error);  // all zero
  EXPECT_THROW(tree.set(3, 1.0), std::out_of_range);
  EXPECT_THROW(tree.set(-1, 1.0), std::out_of_range);
  EXPECT_THROW(tree.set(0, -0.5), std::invalid_argument);
  EXPECT_THROW(tree.set(0, std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
  EXPECT_THROW(tree.set(0, std::numeric_limits<double>::infinity()), std::invalid_argument);
  EXPECT_THROW(tree.get(5), std::out_of_range);
  EXPECT_EQ(tree.total(), 0.0);
  EXPECT_EQ(SumTree(0).bytesAllocated(), 0u);
  EXPECT_EQ(SumTree(5).bytesAllocated(), 16 * sizeof(double));  // 8 leaves
}

}  // namespace
}  // namespace deepbin
