// Tests of the replay buffer: round trip of stored transitions, wrap-around, sampling
// uniformity, the candidate mask after overwriting, bad input, save/load, priorities.
#include "learner/binary_io.hpp"
#include "learner/replay_buffer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>
#include <unistd.h>

namespace deepbin {
namespace {

Transition makeTransition(int tag, int items, int candidates, bool done = false) {
  Transition t;
  for (int i = 0; i < items; ++i) {
    ItemPose p;
    p.item_id = tag * 10 + i;
    p.position_m = Eigen::Vector3d(0.01 * i, -0.02 * i, 0.1 + 0.01 * tag);
    p.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * (i + tag), Eigen::Vector3d::UnitZ()));
    t.state.items.push_back(p);
    if (i > 0) t.next_state.items.push_back(p);
  }
  t.action.item_id = tag * 10;
  t.action.x_m = 0.001 * tag;
  t.action.theta_rad = 0.5;
  t.action.depth_m = 0.02;
  t.action.p_grasp = 0.75;
  t.reward = tag - 0.5;
  t.done = done;
  for (int k = 0; k < candidates; ++k) {
    ActionFeatures a;
    a.item_id = tag * 10 + 1 + k;
    a.p_grasp = 0.1 * k;
    a.y_m = -0.003 * k;
    t.next_candidates.push_back(a);
  }
  return t;
}

std::filesystem::path tempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("deepbin_replay_test_" + std::to_string(::getpid()) + "_" + name);
}

TEST(Replay, StoresAndDecodesATransition) {
  ReplayBuffer buffer(ReplayConfig{10, 10, 16});
  const Transition in = makeTransition(3, 6, 5);
  buffer.add(in);
  const Transition out = buffer.get(0);
  ASSERT_EQ(out.state.items.size(), 6u);
  ASSERT_EQ(out.next_state.items.size(), 5u);
  for (std::size_t i = 0; i < in.state.items.size(); ++i) {
    EXPECT_EQ(out.state.items[i].item_id, in.state.items[i].item_id);
    EXPECT_TRUE(out.state.items[i].position_m.isApprox(in.state.items[i].position_m, 1e-6));
    EXPECT_NEAR(out.state.items[i].orientation.angularDistance(in.state.items[i].orientation), 0.0, 1e-5);
  }
  EXPECT_EQ(out.action.item_id, 30);
  EXPECT_FLOAT_EQ(static_cast<float>(out.action.p_grasp), 0.75f);
  EXPECT_FLOAT_EQ(static_cast<float>(out.reward), 2.5f);
  EXPECT_FALSE(out.done);
  ASSERT_EQ(out.next_candidates.size(), 5u);
  EXPECT_EQ(out.next_candidates[4].item_id, 35);
  EXPECT_FLOAT_EQ(static_cast<float>(out.next_candidates[4].p_grasp), 0.4f);
}

TEST(Replay, WrapsAroundOverwritingTheOldest) {
  ReplayBuffer buffer(ReplayConfig{3, 10, 16});
  for (int i = 0; i < 5; ++i) buffer.add(makeTransition(i, 3, 2));
  EXPECT_EQ(buffer.size(), 3);
  EXPECT_EQ(buffer.totalAdded(), 5);
  std::vector<float> rewards;
  for (int slot = 0; slot < buffer.size(); ++slot) rewards.push_back(buffer.reward(slot));
  std::sort(rewards.begin(), rewards.end());
  EXPECT_EQ(rewards, (std::vector<float>{1.5f, 2.5f, 3.5f}));  // transitions 2, 3, 4
  EXPECT_EQ(buffer.slotOfAdded(4), 1);
  EXPECT_FLOAT_EQ(buffer.reward(buffer.slotOfAdded(2)), 1.5f);
  EXPECT_THROW(buffer.slotOfAdded(1), std::out_of_range);
  EXPECT_THROW(buffer.slotOfAdded(5), std::out_of_range);
}

TEST(Replay, MaskHidesStaleCandidatesOfAnOverwrittenSlot) {
  ReplayBuffer buffer(ReplayConfig{1, 10, 16});
  buffer.add(makeTransition(1, 9, 8));
  buffer.add(makeTransition(2, 4, 2));
  EXPECT_EQ(buffer.nextCandidateCount(0), 2);
  EXPECT_EQ(buffer.get(0).next_candidates.size(), 2u);
  EXPECT_EQ(buffer.get(0).state.items.size(), 4u);
  buffer.add(makeTransition(3, 2, 0, /*done=*/true));
  EXPECT_EQ(buffer.nextCandidateCount(0), 0);
  EXPECT_TRUE(buffer.done(0));
}

TEST(Replay, SamplesUniformlyFromHeldSlots) {
  ReplayBuffer buffer(ReplayConfig{8, 10, 16});
  for (int i = 0; i < 5; ++i) buffer.add(makeTransition(i, 2, 1));
  std::mt19937_64 rng(9);
  std::vector<int> counts(5, 0);
  const int n = 50000;
  for (int i : buffer.sampleIndices(rng, n)) {
    ASSERT_GE(i, 0);
    ASSERT_LT(i, 5);
    ++counts[i];
  }
  // Chi-square with 4 dof: 99.9% quantile 18.47.
  double chi2 = 0.0;
  for (int c : counts) chi2 += (c - n / 5.0) * (c - n / 5.0) / (n / 5.0);
  EXPECT_LT(chi2, 18.47);
  const std::vector<Transition> batch = buffer.sample(rng, 7);
  EXPECT_EQ(batch.size(), 7u);
  std::mt19937_64 a(4), b(4);
  EXPECT_EQ(buffer.sampleIndices(a, 20), buffer.sampleIndices(b, 20));
  ReplayBuffer empty(ReplayConfig{8, 10, 16});
  EXPECT_THROW(empty.sampleIndices(rng, 1), std::logic_error);
}

TEST(Replay, RejectsWhatDoesNotFit) {
  ReplayBuffer buffer(ReplayConfig{4, 5, 3});
  EXPECT_THROW(buffer.add(makeTransition(1, 6, 2)), std::invalid_argument);   // items
  EXPECT_THROW(buffer.add(makeTransition(1, 5, 4)), std::invalid_argument);   // candidates
  EXPECT_THROW(buffer.add(makeTransition(1, 3, 0)), std::invalid_argument);   // not done, no candidates
  Transition t = makeTransition(1, 3, 1);
  t.reward = NAN;
  EXPECT_THROW(buffer.add(t), std::invalid_argument);
  EXPECT_EQ(buffer.size(), 0);
  EXPECT_THROW(ReplayBuffer(ReplayConfig{0, 5, 3}), std::invalid_argument);
}

TEST(Replay, HundredThousandTransitionsFitIn200MB) {
  const ReplayBuffer buffer(ReplayConfig{});  // 100 000 x 10 items x 16 candidates
  // The default action space with pushes keeps up to 30 candidates per state: still within 200 MB.
  EXPECT_LE(ReplayBuffer(ReplayConfig{100000, 10, 30}).bytesAllocated(), 200u * 1000 * 1000);
  EXPECT_EQ(buffer.capacity(), 100000);
  EXPECT_LE(buffer.bytesAllocated(), 200u * 1000 * 1000);
  EXPECT_GT(buffer.bytesPerTransition(), 2u * 10 * 30);  // at least the two states' ids and poses
  // Priorities add the sum tree: 2 x 131072 doubles over 100 000 slots = 20.97 -> 21 bytes each.
  ReplayConfig prioritized;
  prioritized.prioritized = true;
  EXPECT_EQ(ReplayBuffer(prioritized).bytesPerTransition(), buffer.bytesPerTransition() + 21);
}

TEST(Replay, SaveAndLoadRoundTrip) {
  ReplayBuffer buffer(ReplayConfig{4, 10, 16});
  for (int i = 0; i < 6; ++i) buffer.add(makeTransition(i, 4, 3));
  const auto path = tempPath("rt.bin");
  buffer.save(path);
  const ReplayBuffer loaded = ReplayBuffer::load(path);
  EXPECT_EQ(loaded.size(), 4);
  EXPECT_EQ(loaded.totalAdded(), 6);
  for (int slot = 0; slot < 4; ++slot) {
    EXPECT_EQ(loaded.reward(slot), buffer.reward(slot));
    EXPECT_EQ(loaded.get(slot).next_candidates.size(), 3u);
  }
  loaded.slotOfAdded(5);
  // Truncated: rejected with the file named.
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 9);
  try {
    ReplayBuffer::load(path);
    FAIL() << "truncated file accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(Replay, APartlyFilledBufferSavesOnlyItsTransitions) {
  ReplayBuffer young(ReplayConfig{1000, 10, 16});
  for (int i = 0; i < 3; ++i) young.add(makeTransition(i, 4, 3));
  ReplayBuffer full_size(ReplayConfig{1000, 10, 16});
  for (int i = 0; i < 1000; ++i) full_size.add(makeTransition(i, 4, 3));
  const auto young_path = tempPath("young.bin"), full_path = tempPath("full.bin");
  young.save(young_path);
  full_size.save(full_path);
  // 3 of 1000 slots: well under 1% of the full file.
  EXPECT_LT(std::filesystem::file_size(young_path) * 100, std::filesystem::file_size(full_path));
  ReplayBuffer loaded = ReplayBuffer::load(young_path);
  ASSERT_EQ(loaded.size(), 3);
  for (int slot = 0; slot < 3; ++slot) {
    EXPECT_EQ(loaded.reward(slot), young.reward(slot));
    EXPECT_EQ(loaded.get(slot).next_candidates.size(), 3u);
  }
  // It goes on filling like the original: the same transitions in the same slots.
  for (int i = 3; i < 8; ++i) {
    loaded.add(makeTransition(i, 4, 3));
    young.add(makeTransition(i, 4, 3));
  }
  for (int slot = 0; slot < 8; ++slot) EXPECT_EQ(loaded.reward(slot), young.reward(slot));
  std::filesystem::remove(young_path);
  std::filesystem::remove(full_path);
}

ReplayConfig prioritizedConfig(int capacity) {
  ReplayConfig c{capacity, 10, 16};
  c.prioritized = true;
  return c;
}

TEST(PrioritizedReplay, DrawsInProportionToPriorityAndReportsTheProbability) {
  ReplayBuffer buffer(prioritizedConfig(8));
  for (int i = 0; i < 4; ++i) buffer.add(makeTransition(i, 2, 1));
  for (int slot = 0; slot < 4; ++slot) EXPECT_EQ(buffer.priority(slot), 1.0);  // new: the maximum, 1 at first
  buffer.setPriority(0, 0.5);
  buffer.setPriority(1, 1.5);
  buffer.setPriority(2, 3.0);
  buffer.setPriority(3, 0.01);
  EXPECT_EQ(buffer.maxPriority(), 3.0);
  EXPECT_DOUBLE_EQ(buffer.priorityTotal(), 5.01);
  buffer.add(makeTransition(4, 2, 1));
  EXPECT_EQ(buffer.priority(4), 3.0);  // the largest so far
  std::mt19937_64 rng(5);
  std::vector<int> slots;
  std::vector<double> probabilities;
  std::vector<int> counts(5, 0);
  const int batches = 4000, n = 20;
  for (int b = 0; b < batches; ++b) {
    buffer.samplePrioritized(rng, n, slots, probabilities);
    ASSERT_EQ(slots.size(), static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      ASSERT_GE(slots[i], 0);
      ASSERT_LT(slots[i], 5);
      EXPECT_DOUBLE_EQ(probabilities[i], buffer.priority(slots[i]) / buffer.priorityTotal());
      ++counts[slots[i]];
    }
  }
  // Stratified draws: each frequency close to priority / total (chi-square, 4 dof, 99.9%: 18.47;
  // stratification only lowers the spread).
  double chi2 = 0.0;
  for (int slot = 0; slot < 5; ++slot) {
    const double expected = batches * n * buffer.priority(slot) / buffer.priorityTotal();
    chi2 += (counts[slot] - expected) * (counts[slot] - expected) / expected;
  }
  EXPECT_LT(chi2, 18.47);
  EXPECT_THROW(buffer.setPriority(0, 0.0), std::invalid_argument);
  EXPECT_THROW(buffer.setPriority(0, NAN), std::invalid_argument);
  EXPECT_THROW(buffer.setPriority(5, 1.0), std::out_of_range);  // not held
  ReplayBuffer uniform(ReplayConfig{8, 10, 16});
  uniform.add(makeTransition(0, 2, 1));
  EXPECT_THROW(uniform.samplePrioritized(rng, 1, slots, probabilities), std::logic_error);
  EXPECT_THROW(uniform.setPriority(0, 1.0), std::logic_error);
  ReplayBuffer empty(prioritizedConfig(8));
  EXPECT_THROW(empty.samplePrioritized(rng, 1, slots, probabilities), std::logic_error);
}

TEST(PrioritizedReplay, OverwrittenSlotsStartAtTheMaximumAgain) {
  ReplayBuffer buffer(prioritizedConfig(3));
  for (int i = 0; i < 3; ++i) buffer.add(makeTransition(i, 2, 1));
  buffer.setPriority(0, 0.2);
  buffer.setPriority(1, 7.0);
  buffer.setPriority(2, 0.3);
  buffer.add(makeTransition(3, 2, 1));  // overwrites slot 0
  EXPECT_EQ(buffer.priority(0), 7.0);
  EXPECT_DOUBLE_EQ(buffer.priorityTotal(), 14.3);
}

// The payload a version-2 build wrote for an unprioritized, not yet wrapped buffer (written
// field by field here, as that build laid it out): actions as (item id, x, y, theta, depth, p_g).
std::string versionTwoPayload(const ReplayBuffer& buffer) {
  const ReplayConfig& c = buffer.config();
  const std::size_t n = static_cast<std::size_t>(buffer.size());
  BlobWriter w;
  w.put<std::int32_t>(c.capacity);
  w.put<std::int32_t>(c.max_items);
  w.put<std::int32_t>(c.max_candidates);
  w.put<std::int32_t>(buffer.size());
  w.put<std::int32_t>(buffer.size() % c.capacity);  // next slot of a buffer that has not wrapped
  w.put<std::int64_t>(buffer.totalAdded());
  std::vector<ItemPose> items(c.max_items);
  for (int k = 0; k < 2; ++k) {
    std::vector<std::uint8_t> count(n);
    std::vector<std::int16_t> ids(n * c.max_items, -1);
    std::vector<float> poses(n * c.max_items * 7, 0.0f);
    for (std::size_t slot = 0; slot < n; ++slot) {
      count[slot] = static_cast<std::uint8_t>(buffer.stateItems(static_cast<int>(slot), k == 1, items.data()));
      for (int i = 0; i < count[slot]; ++i) {
        const ItemPose& p = items[i];
        ids[slot * c.max_items + i] = static_cast<std::int16_t>(p.item_id);
        const float values[7] = {float(p.position_m.x()), float(p.position_m.y()), float(p.position_m.z()),
                                 float(p.orientation.w()), float(p.orientation.x()), float(p.orientation.y()),
                                 float(p.orientation.z())};
        std::copy_n(values, 7, &poses[(slot * c.max_items + i) * 7]);
      }
    }
    w.putArray(count);
    w.putArray(ids);
    w.putArray(poses);
  }
  struct OldAction {
    std::int16_t item_id;
    float values[5];
  };
  auto old = [](const ActionFeatures& a) {
    return OldAction{static_cast<std::int16_t>(a.item_id),
                     {float(a.x_m), float(a.y_m), float(a.theta_rad), float(a.depth_m), float(a.p_grasp)}};
  };
  std::vector<OldAction> actions, candidates(n * c.max_candidates, OldAction{-1, {0, 0, 0, 0, 0}});
  std::vector<float> rewards;
  std::vector<std::uint8_t> done, candidate_count;
  for (std::size_t slot = 0; slot < n; ++slot) {
    const int i = static_cast<int>(slot);
    actions.push_back(old(buffer.action(i)));
    rewards.push_back(buffer.reward(i));
    done.push_back(buffer.done(i) ? 1 : 0);
    candidate_count.push_back(static_cast<std::uint8_t>(buffer.nextCandidateCount(i)));
    for (int k = 0; k < buffer.nextCandidateCount(i); ++k) candidates[slot * c.max_candidates + k] = old(buffer.nextCandidate(i, k));
  }
  w.putArray(actions);
  w.putArray(rewards);
  w.putArray(done);
  w.putArray(candidate_count);
  w.putArray(candidates);
  w.put<std::uint8_t>(0);  // not prioritized
  return w.blob();
}

// Version-2 files (top-down grasps only) load with every action a grasp, tilt and opening 0,
// and every stored field as it was; pushes and tilted grasps round-trip through version 3.
TEST(Replay, VersionTwoFilesLoadAsGraspsAndPushesRoundTrip) {
  ReplayBuffer plain(ReplayConfig{6, 10, 16});
  for (int i = 0; i < 4; ++i) plain.add(makeTransition(i, 3, 2));
  static const char magic[8] = {'D', 'B', 'R', 'E', 'P', 'L', 'Y', '\0'};
  const auto path = tempPath("v2.bin");
  writeContainerFile(path, magic, 2, versionTwoPayload(plain));
  const ReplayBuffer old = ReplayBuffer::load(path);
  ASSERT_EQ(old.size(), 4);
  for (int slot = 0; slot < 4; ++slot) {
    const Transition a = plain.get(slot), b = old.get(slot);
    EXPECT_EQ(b.action.item_id, a.action.item_id);
    EXPECT_EQ(b.action.x_m, a.action.x_m);
    EXPECT_EQ(b.action.theta_rad, a.action.theta_rad);
    EXPECT_EQ(b.action.depth_m, a.action.depth_m);
    EXPECT_EQ(b.action.p_grasp, a.action.p_grasp);
    EXPECT_FALSE(b.action.push);
    ASSERT_EQ(b.next_candidates.size(), a.next_candidates.size());
    for (std::size_t k = 0; k < a.next_candidates.size(); ++k) {
      EXPECT_EQ(b.next_candidates[k].y_m, a.next_candidates[k].y_m);
      EXPECT_EQ(b.next_candidates[k].p_grasp, a.next_candidates[k].p_grasp);
    }
    EXPECT_EQ(b.state.items.size(), a.state.items.size());
    EXPECT_EQ(b.reward, a.reward);
  }

  Transition t = makeTransition(5, 3, 2);
  t.action.tilt_rad = 0.5;
  t.action.opening_m = 0.03;
  ActionFeatures push;
  push.item_id = 52;
  push.push = true;
  push.depth_m = 0.025;
  push.push_dx = 0.6;
  push.push_dy = 0.8;
  push.push_length_m = 0.05;
  t.next_candidates.push_back(push);
  ReplayBuffer mixed(ReplayConfig{4, 10, 16});
  mixed.add(t);
  mixed.save(path);
  const Transition back = ReplayBuffer::load(path).get(0);
  EXPECT_FALSE(back.action.push);
  EXPECT_FLOAT_EQ(static_cast<float>(back.action.tilt_rad), 0.5f);
  EXPECT_FLOAT_EQ(static_cast<float>(back.action.opening_m), 0.03f);
  ASSERT_EQ(back.next_candidates.size(), 3u);
  const ActionFeatures& p = back.next_candidates[2];
  EXPECT_TRUE(p.push);
  EXPECT_EQ(p.item_id, 52);
  EXPECT_FLOAT_EQ(static_cast<float>(p.push_dx), 0.6f);
  EXPECT_FLOAT_EQ(static_cast<float>(p.push_dy), 0.8f);
  EXPECT_FLOAT_EQ(static_cast<float>(p.push_length_m), 0.05f);
  EXPECT_FLOAT_EQ(static_cast<float>(p.depth_m), 0.025f);
  std::filesystem::remove(path);
}

TEST(PrioritizedReplay, PrioritiesSurviveSaveAndLoadAndOldFilesLoadUnprioritized) {
  ReplayBuffer buffer(prioritizedConfig(6));
  for (int i = 0; i < 4; ++i) buffer.add(makeTransition(i, 3, 2));
  buffer.setPriority(1, 2.5);
  buffer.setPriority(2, 0.125);
  const auto path = tempPath("prio.bin"), old_path = tempPath("prio_v1.bin");
  buffer.save(path);
  ReplayBuffer loaded = ReplayBuffer::load(path);
  ASSERT_TRUE(loaded.config().prioritized);
  for (int slot = 0; slot < 4; ++slot) EXPECT_EQ(loaded.priority(slot), buffer.priority(slot));
  EXPECT_EQ(loaded.maxPriority(), 2.5);
  std::mt19937_64 a(8), b(8);
  std::vector<int> sa, sb;
  std::vector<double> pa, pb;
  buffer.samplePrioritized(a, 10, sa, pa);
  loaded.samplePrioritized(b, 10, sb, pb);
  EXPECT_EQ(sa, sb);
  EXPECT_EQ(pa, pb);
  loaded.add(makeTransition(4, 3, 2));
  EXPECT_EQ(loaded.priority(4), 2.5);
  // Turning priorities off and on (a resume with the other setting): all 1 again.
  loaded.setPrioritized(false);
  EXPECT_THROW(loaded.priority(0), std::logic_error);
  loaded.setPrioritized(true);
  for (int slot = 0; slot < 5; ++slot) EXPECT_EQ(loaded.priority(slot), 1.0);

  // Version 1 = version 2 of an unprioritized buffer without the trailing flag byte.
  ReplayBuffer plain(ReplayConfig{6, 10, 16});
  for (int i = 0; i < 4; ++i) plain.add(makeTransition(i, 3, 2));
  static const char magic[8] = {'D', 'B', 'R', 'E', 'P', 'L', 'Y', '\0'};
  std::string payload = versionTwoPayload(plain);
  ASSERT_EQ(payload.back(), '\0');
  payload.pop_back();
  writeContainerFile(old_path, magic, 1, payload);
  const ReplayBuffer old = ReplayBuffer::load(old_path);
  EXPECT_FALSE(old.config().prioritized);
  EXPECT_EQ(old.size(), 4);
  for (int slot = 0; slot < 4; ++slot) EXPECT_EQ(old.reward(slot), plain.reward(slot));

  // A priority that is not > 0 in the file: refused with the file named.
  buffer.save(path);
  payload = readContainerFile(path, magic, 3);
  const double held = 0.125, bad = -1.0;
  const std::string held_bytes(reinterpret_cast<const char*>(&held), sizeof held);
  const std::size_t at = payload.rfind(held_bytes);
  ASSERT_NE(at, std::string::npos);
  payload.replace(at, sizeof bad, std::string(reinterpret_cast<const char*>(&bad), sizeof bad));
  writeContainerFile(old_path, magic, 3, payload);
  try {
    ReplayBuffer::load(old_path);
    ADD_FAILURE() << "negative priority accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(old_path.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("priority"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  std::filesystem::remove(old_path);
}

}  // namespace
}  // namespace deepbin
