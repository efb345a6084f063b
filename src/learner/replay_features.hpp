// The feature blocks of every transition a ReplayBuffer holds, built once per transition
// instead of once per draw (with Table 1's settings a transition is drawn about 12 times, and
// building its features was a fifth of an update), kept as one record per slot.
#pragma once

#include "learner/q_features.hpp"
#include "learner/replay_buffer.hpp"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace deepbin {

/// Per replay slot, what learning reads of it, as FeatureBuilder builds it from the stored
/// transition: the state block and the action's column (the sample of (s, a)), the next
/// state's block and its candidates' columns (the samples the target max runs over). Appending
/// a slot to a batch gives exactly the batch that FeatureBuilder::addState/addSample give on
/// the decoded transition. Follows one buffer through its adds: sync() before reading.
///
/// Layout per slot (fixed size, the buffer's capacity of them): counts (state non-zeros, next
/// state non-zeros, next candidates) and the two blocks' row indices as int32; the reward, the
/// two blocks' values, the action column (action_dim) and the next candidates' columns
/// (max_candidates x action_dim) as float.
class ReplayFeatures {
 public:
  /// `spec` is the learner's; `replay` the buffer's config (capacity, max_items, max_candidates).
  ReplayFeatures(const FeatureSpec& spec, const ReplayConfig& replay);

  /// Builds the records of the transitions added to `replay` since the last sync (all held ones
  /// after invalidate(), or when more than its capacity were added meanwhile). Throws
  /// std::invalid_argument for a buffer of another config.
  void sync(const ReplayBuffer& replay);
  /// Forgets every record (the buffer was replaced, e.g. loaded from a file).
  void invalidate() { valid_ = false; }

  /// The slot's reward (as the buffer stores it).
  float reward(int slot) const;
  /// Hints the CPU to fetch slot `slot`'s record.
  void prefetch(int slot) const;
  /// Appends slot's state block and (s, a) sample to `batch`.
  void addCurrent(int slot, FeatureBatch& batch) const;
  /// Appends slot's next-state block and one sample per stored next candidate (in the buffer's
  /// order); returns how many samples (0 for a terminal transition, and then no block).
  int addNext(int slot, FeatureBatch& batch) const;

  std::size_t bytesPerSlot() const;
  /// Records are allocated for the held slots as the buffer fills (at most its capacity).
  std::size_t bytesAllocated() const {
    return sizeof(std::int32_t) * ints_.capacity() + sizeof(float) * floats_.capacity();
  }

 private:
  void build(const ReplayBuffer& replay, int slot);
  /// Throws std::invalid_argument when `batch` is not for this spec.
  void checkBatch(const FeatureBatch& batch) const;
  /// Throws std::logic_error when a state block has more non-zeros than a record holds.
  void checkNonZeros(int nnz, int items) const;
  /// Appends a block of `nnz` non-zeros to `batch`; returns its state index.
  static int appendBlock(FeatureBatch& batch, const std::int32_t* index, const float* value, int nnz);
  static void appendSample(FeatureBatch& batch, int state, const float* column);

  FeatureSpec spec_;
  FeatureBuilder builder_;
  int capacity_ = 0;
  int max_items_ = 0;
  int max_candidates_ = 0;
  int max_nnz_ = 0;        // non-zeros of a state block with max_items items
  int action_dim_ = 0;
  int int_stride_ = 0;     // 3 + 2 max_nnz
  int float_stride_ = 0;   // 1 + 2 max_nnz + (1 + max_candidates) action_dim
  std::vector<std::int32_t> ints_;  // (held slots x int_stride)
  std::vector<float> floats_;       // (held slots x float_stride)
  bool valid_ = false;
  std::int64_t synced_added_ = 0;   // replay.totalAdded() at the last sync
  // scratch
  FeatureBatch scratch_;
  std::vector<ItemPose> items_;
};

}  // namespace deepbin
