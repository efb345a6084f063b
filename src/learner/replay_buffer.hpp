// Circular experience-replay buffer storing states and variable-size candidate sets
// compactly (int16 ids, float poses, fixed-size candidate arrays with a count as mask), with
// optional priorities for prioritized replay (Schaul et al. 2016, proportional variant).
#pragma once

#include "learner/q_features.hpp"
#include "learner/sum_tree.hpp"
#include "mdp/pile_types.hpp"

#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

namespace deepbin {

/// One step of experience. The chosen action is stored by its features (what phi(s, a)
/// needs), so the current state's candidate list is not kept.
struct Transition {
  PileState state;
  ActionFeatures action;
  double reward = 0.0;
  bool done = false;                            // terminal: the target is r, no bootstrap
  PileState next_state;
  std::vector<ActionFeatures> next_candidates;  // candidates planned in next_state
};

struct ReplayConfig {
  int capacity = 100000;
  int max_items = 10;       // items per stored state (more: add() throws)
  int max_candidates = 16;  // candidates per stored next state (more: add() throws)
  bool prioritized = false; // keep a priority per slot (a sum tree) for samplePrioritized()
  void validate() const;
};

/// Circular buffer: once full, add() overwrites the oldest transition. Layout per slot
/// (fixed size): state and next state as (count: uint8, ids: int16 x max_items,
/// poses: float x 7 x max_items [x y z qw qx qy qz]); action as (id int16, 5 floats
/// [x y theta depth p_g]); reward float; done uint8; next candidates as (count uint8,
/// max_candidates actions). Poses are stored in float (about 1e-7 relative).
class ReplayBuffer {
 public:
  explicit ReplayBuffer(const ReplayConfig& config);
  const ReplayConfig& config() const { return config_; }

  /// Stores a copy. Throws std::invalid_argument (naming the field and count) for more
  /// items/candidates than the config allows, an id outside int16, or a non-done transition
  /// without next candidates.
  void add(const Transition& transition);
  /// Transitions currently held (min(totalAdded, capacity)).
  int size() const { return size_; }
  int capacity() const { return config_.capacity; }
  /// Transitions ever added (the oldest held is number totalAdded() - size()).
  std::int64_t totalAdded() const { return total_added_; }

  /// `n` slot indices drawn uniformly with replacement among the held transitions.
  /// Throws std::logic_error when the buffer is empty.
  std::vector<int> sampleIndices(std::mt19937_64& rng, int n) const;
  /// Prioritized replay (config().prioritized): `n` slots drawn with probability
  /// priority / priorityTotal(), stratified (one uniform draw in each of n equal slices of
  /// the total), into `slots`; `probabilities` gets each one's draw probability. Throws
  /// std::logic_error when the buffer is empty or not prioritized.
  void samplePrioritized(std::mt19937_64& rng, int n, std::vector<int>& slots, std::vector<double>& probabilities) const;
  /// A new transition's priority is the largest ever set (1 at first), so it is drawn soon.
  /// Throws std::logic_error when not prioritized, std::out_of_range for a slot not held,
  /// std::invalid_argument for a priority that is not finite and > 0.
  void setPriority(int slot, double priority);
  double priority(int slot) const;
  double priorityTotal() const { return priorities_.total(); }
  double maxPriority() const { return max_priority_; }
  /// Turns priorities on (every held slot at 1, the maximum reset to 1) or off (dropped):
  /// for resuming with a config that differs from the saved buffer's.
  void setPrioritized(bool prioritized);
  /// `n` transitions drawn as sampleIndices() does, decoded.
  std::vector<Transition> sample(std::mt19937_64& rng, int n) const;
  /// The transition in slot `index` (0 <= index < size()), decoded.
  Transition get(int index) const;
  /// Slot of the transition added as number `added_index` (0-based over all adds);
  /// throws std::out_of_range when it has been overwritten or not added yet.
  int slotOfAdded(std::int64_t added_index) const;

  /// Hints the CPU to fetch slot `index` (the learner calls it for a whole batch first).
  void prefetch(int index) const;
  // Direct access for the learner (no allocation): decoded into `items` (max_items).
  int stateItems(int index, bool next, ItemPose* items) const;
  ActionFeatures action(int index) const;
  float reward(int index) const { return reward_[index]; }
  bool done(int index) const { return done_[index] != 0; }
  int nextCandidateCount(int index) const { return candidate_count_[index]; }
  ActionFeatures nextCandidate(int index, int k) const;

  /// Bytes of storage per transition slot (all arrays, allocated up front).
  std::size_t bytesPerTransition() const;
  std::size_t bytesAllocated() const { return bytesPerTransition() * static_cast<std::size_t>(config_.capacity); }

  /// Whole buffer to one file, atomically (temporary file, fsync, rename, fsync folder),
  /// with magic, version, config, the priorities when prioritized, and a checksum; load()
  /// validates and throws std::runtime_error naming the file and what is wrong. Version-1
  /// files (before priorities) load as not prioritized; versions 1-2 (top-down grasps only)
  /// with every action a grasp of tilt 0 and opening 0.
  void save(const std::filesystem::path& path) const;
  static ReplayBuffer load(const std::filesystem::path& path);

 private:
  struct CompactAction {
    std::int16_t item_id;
    std::int16_t push;  // 1: a push (since version 3)
    /// x, y, theta, depth, p_g, then (since version 3) a grasp's approach tilt and opening or a
    /// push's direction angle atan2(dy, dx) and length.
    float values[7];
  };
  struct CompactActionV2 {  // versions 1 and 2: top-down grasps only
    std::int16_t item_id;
    float values[5];
  };
  void storeState(int slot, bool next, const PileState& state);
  static CompactAction compact(const ActionFeatures& a, const char* field);
  static ActionFeatures expand(const CompactAction& c);

  ReplayConfig config_;
  int size_ = 0;
  int next_slot_ = 0;
  std::int64_t total_added_ = 0;
  std::vector<std::uint8_t> item_count_[2];   // [0] state, [1] next state: (capacity)
  std::vector<std::int16_t> item_id_[2];      // (capacity x max_items)
  std::vector<float> item_pose_[2];           // (capacity x max_items x 7)
  std::vector<CompactAction> action_;         // (capacity)
  std::vector<float> reward_;                 // (capacity)
  std::vector<std::uint8_t> done_;            // (capacity)
  std::vector<std::uint8_t> candidate_count_; // (capacity)
  std::vector<CompactAction> candidates_;     // (capacity x max_candidates)
  SumTree priorities_;                        // (capacity) when prioritized, else empty
  double max_priority_ = 1.0;
};

}  // namespace deepbin
