// Tests of the per-slot feature records: appending a slot gives bit for bit the batch that
// FeatureBuilder builds from the decoded transition (every feature kind, terminal transitions,
// several slots in one batch), through partial syncs, wrap-around and invalidation.
#include "learner/replay_features.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace deepbin {
namespace {

constexpr int kCatalog = 12;

Transition randomTransition(std::mt19937_64& rng, int max_items, int max_candidates) {
  std::uniform_real_distribution<double> xy(-0.1, 0.1), z(0.0, 0.2), unit(-1.0, 1.0), p(0.0, 1.0);
  std::uniform_int_distribution<int> item_count(1, max_items);
  std::vector<int> ids(kCatalog);
  for (int i = 0; i < kCatalog; ++i) ids[i] = i;
  std::shuffle(ids.begin(), ids.end(), rng);
  Transition t;
  const int items = item_count(rng);
  for (int i = 0; i < items; ++i) {
    ItemPose pose;
    pose.item_id = ids[i];
    // Some equal heights, so that the slot order's tie-breaks are exercised too.
    pose.position_m = Eigen::Vector3d(xy(rng), xy(rng), i % 3 == 2 ? t.state.items[0].position_m.z() : z(rng));
    pose.orientation = Eigen::Quaterniond(Eigen::Vector4d(unit(rng), unit(rng), unit(rng), unit(rng)).normalized());
    t.state.items.push_back(pose);
  }
  const int removed = std::uniform_int_distribution<int>(0, items - 1)(rng);
  auto action = [&](int id) {
    ActionFeatures a;
    a.item_id = id;
    a.x_m = xy(rng);
    a.y_m = xy(rng);
    a.theta_rad = 3.0 * unit(rng);
    a.depth_m = 0.03 * p(rng);
    a.p_grasp = p(rng);
    if (p(rng) < 0.3) {  // a push (phi_pile reads its direction, length and corridor)
      const double angle = 6.0 * unit(rng);
      a.push = true;
      a.p_grasp = 0.0;
      a.push_dx = std::cos(angle);
      a.push_dy = std::sin(angle);
      a.push_length_m = 0.05 + 0.02 * p(rng);
    } else {
      a.tilt_rad = 0.5 * p(rng);
      a.opening_m = 0.05 * p(rng);
    }
    return a;
  };
  t.action = action(t.state.items[removed].item_id);
  t.reward = std::round(10.0 * unit(rng)) / 4.0;
  t.next_state = t.state;
  t.next_state.items.erase(t.next_state.items.begin() + removed);
  for (ItemPose& pose : t.next_state.items) pose.position_m.z() -= 0.01 * p(rng);  // the pile settles
  t.done = t.next_state.items.empty() || p(rng) < 0.2;
  if (!t.next_state.items.empty() && (!t.done || p(rng) < 0.5)) {
    const int candidates = std::uniform_int_distribution<int>(1, max_candidates)(rng);
    std::uniform_int_distribution<int> pick(0, static_cast<int>(t.next_state.items.size()) - 1);
    for (int k = 0; k < candidates; ++k) t.next_candidates.push_back(action(t.next_state.items[pick(rng)].item_id));
  }
  return t;
}

// What learning appended for a slot before the records: FeatureBuilder on the decoded transition.
void appendByBuilder(const ReplayBuffer& replay, int slot, FeatureBuilder& builder, FeatureBatch& current,
                     FeatureBatch& next) {
  const Transition t = replay.get(slot);
  const int n = static_cast<int>(t.state.items.size());
  const int s = builder.addState(current, t.state);
  builder.addSample(current, s, t.action, builder.targetFor(t.state.items.data(), n, t.action));
  if (t.done) return;
  const int m = static_cast<int>(t.next_state.items.size());
  const int s2 = builder.addState(next, t.next_state);
  for (const ActionFeatures& c : t.next_candidates) {
    builder.addSample(next, s2, c, builder.targetFor(t.next_state.items.data(), m, c));
  }
}

void expectSameBatch(const FeatureBatch& a, const FeatureBatch& b) {
  EXPECT_EQ(a.state_start, b.state_start);
  EXPECT_EQ(a.state_index, b.state_index);
  EXPECT_EQ(a.state_value, b.state_value);  // exact: the same floats
  EXPECT_EQ(a.sample_state, b.sample_state);
  ASSERT_EQ(a.samples(), b.samples());
  for (int j = 0; j < a.samples(); ++j) {
    for (int r = 0; r < a.action_dim; ++r) EXPECT_EQ(a.actions(r, j), b.actions(r, j)) << "sample " << j << ", row " << r;
  }
}

// Every held slot alone, then all of them (in a scrambled order, repeats included) in one batch.
void checkAllSlots(const ReplayBuffer& replay, const ReplayFeatures& records, FeatureBuilder& builder,
                   std::mt19937_64& rng) {
  const FeatureSpec& spec = builder.spec();
  std::vector<int> order;
  for (int slot = 0; slot < replay.size(); ++slot) order.push_back(slot);
  for (int slot = 0; slot < replay.size(); slot += 2) order.push_back(slot);
  std::shuffle(order.begin(), order.end(), rng);
  FeatureBatch all_current, all_next, all_expected_current, all_expected_next;
  for (FeatureBatch* b : {&all_current, &all_next, &all_expected_current, &all_expected_next}) {
    b->clear(spec.stateDim(), spec.actionDim());
  }
  for (int slot : order) {
    SCOPED_TRACE(testing::Message() << "slot " << slot);
    FeatureBatch current, next, expected_current, expected_next;
    for (FeatureBatch* b : {&current, &next, &expected_current, &expected_next}) b->clear(spec.stateDim(), spec.actionDim());
    records.addCurrent(slot, current);
    const int samples = records.addNext(slot, next);
    appendByBuilder(replay, slot, builder, expected_current, expected_next);
    expectSameBatch(current, expected_current);
    expectSameBatch(next, expected_next);
    EXPECT_EQ(samples, expected_next.samples());
    EXPECT_EQ(records.reward(slot), replay.reward(slot));
    records.addCurrent(slot, all_current);
    records.addNext(slot, all_next);
    appendByBuilder(replay, slot, builder, all_expected_current, all_expected_next);
  }
  expectSameBatch(all_current, all_expected_current);
  expectSameBatch(all_next, all_expected_next);
}

class ReplayFeaturesTest : public ::testing::TestWithParam<FeatureKind> {};

TEST_P(ReplayFeaturesTest, SlotsAppendWhatFeatureBuilderBuildsFromTheDecodedTransition) {
  std::mt19937_64 rng(7);
  const ReplayConfig config{7, 6, 5};
  FeatureBuilder builder(FeatureSpec{GetParam(), kCatalog, config.max_items, 0.02});
  ReplayBuffer replay(config);
  ReplayFeatures records(builder.spec(), config);
  int terminal = 0, terminal_with_candidates = 0;
  // Partial syncs (3, then 2 more), a wrap-around of more than the capacity between two syncs
  // (every slot rebuilt), single adds over the wrap, and an invalidation.
  for (const int adds : {3, 2, 10, 1, 1, 4, 0, 6, 6, 6, 6, 6}) {
    SCOPED_TRACE(testing::Message() << "after " << replay.totalAdded() << " + " << adds << " adds");
    for (int i = 0; i < adds; ++i) {
      const Transition t = randomTransition(rng, config.max_items, config.max_candidates);
      terminal += t.done;
      terminal_with_candidates += t.done && !t.next_candidates.empty();
      replay.add(t);
    }
    if (adds == 0) records.invalidate();
    records.sync(replay);
    checkAllSlots(replay, records, builder, rng);
  }
  EXPECT_GT(terminal, 0);
  EXPECT_GT(terminal_with_candidates, 0);
  EXPECT_GT(records.bytesAllocated(), 0u);
}

INSTANTIATE_TEST_SUITE_P(AllKinds, ReplayFeaturesTest,
                         ::testing::Values(FeatureKind::Simple, FeatureKind::Complete, FeatureKind::Stack, FeatureKind::Pile),
                         [](const auto& info) { return std::string(toString(info.param)); });

TEST(ReplayFeatures, RefusesAnotherBufferAndAnotherBatch) {
  const FeatureSpec spec{FeatureKind::Simple, kCatalog, 6, 0.02};
  ReplayFeatures records(spec, ReplayConfig{7, 6, 5});
  EXPECT_THROW(records.sync(ReplayBuffer(ReplayConfig{8, 6, 5})), std::invalid_argument);
  EXPECT_THROW(records.sync(ReplayBuffer(ReplayConfig{7, 6, 4})), std::invalid_argument);
  ReplayBuffer replay(ReplayConfig{7, 6, 5});
  std::mt19937_64 rng(1);
  replay.add(randomTransition(rng, 6, 5));
  records.sync(replay);
  FeatureBatch other;
  other.clear(FeatureSpec{FeatureKind::Complete, kCatalog, 6}.stateDim(), 6);
  EXPECT_THROW(records.addCurrent(0, other), std::invalid_argument);
  EXPECT_THROW(records.addNext(0, other), std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
