// Per-slot feature records of a replay buffer, built once per added transition.
#include "learner/replay_features.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

namespace deepbin {

ReplayFeatures::ReplayFeatures(const FeatureSpec& spec, const ReplayConfig& replay)
    : spec_(spec),
      builder_(spec),
      capacity_(replay.capacity),
      max_items_(replay.max_items),
      max_candidates_(replay.max_candidates) {
  replay.validate();
  max_nnz_ = spec_.nonZerosPerItem() * replay.max_items;
  action_dim_ = spec_.actionDim();
  int_stride_ = 3 + 2 * max_nnz_;
  float_stride_ = 1 + 2 * max_nnz_ + (1 + max_candidates_) * action_dim_;
  items_.resize(replay.max_items);
}

std::size_t ReplayFeatures::bytesPerSlot() const {
  return sizeof(std::int32_t) * static_cast<std::size_t>(int_stride_) + sizeof(float) * static_cast<std::size_t>(float_stride_);
}

void ReplayFeatures::sync(const ReplayBuffer& replay) {
  const ReplayConfig& c = replay.config();
  if (c.capacity != capacity_ || c.max_items != max_items_ || c.max_candidates != max_candidates_) {
    throw std::invalid_argument(fmt::format("ReplayFeatures::sync: buffer of capacity/max_items/max_candidates {}/{}/{} "
                                            "is not the one these records are for",
                                            c.capacity, c.max_items, c.max_candidates));
  }
  // Records for the held slots only (slots fill from 0 up): memory grows with the buffer.
  const std::size_t held = static_cast<std::size_t>(replay.size());
  if (ints_.size() < held * int_stride_) {
    ints_.resize(held * int_stride_);
    floats_.resize(held * float_stride_);
  }
  const std::int64_t added = replay.totalAdded();
  if (valid_ && added >= synced_added_ && added - synced_added_ <= replay.size()) {
    for (std::int64_t a = synced_added_; a < added; ++a) build(replay, replay.slotOfAdded(a));
  } else {
    for (int slot = 0; slot < replay.size(); ++slot) build(replay, slot);
  }
  synced_added_ = added;
  valid_ = true;
}

void ReplayFeatures::build(const ReplayBuffer& replay, int slot) {
  std::int32_t* ints = ints_.data() + static_cast<std::size_t>(slot) * int_stride_;
  float* floats = floats_.data() + static_cast<std::size_t>(slot) * float_stride_;
  *floats++ = replay.reward(slot);
  // (s, a): exactly what FeatureBuilder appends for it.
  scratch_.clear(spec_.stateDim(), spec_.actionDim());
  int items = replay.stateItems(slot, false, items_.data());
  int s = builder_.addState(scratch_, items_.data(), items);
  const ActionFeatures a = replay.action(slot);
  builder_.addSample(scratch_, s, a, builder_.targetFor(items_.data(), items, a));
  const int nnz = static_cast<int>(scratch_.state_index.size());
  checkNonZeros(nnz, items);
  ints[0] = nnz;
  std::copy_n(scratch_.state_index.data(), nnz, ints + 3);
  std::copy_n(scratch_.state_value.data(), nnz, floats);
  float* action = floats + 2 * max_nnz_;
  std::copy_n(scratch_.actions.data(), action_dim_, action);
  // s' and its candidates; nothing for a terminal transition (its target is r alone).
  ints[1] = 0;
  ints[2] = 0;
  if (replay.done(slot)) return;
  scratch_.clear(spec_.stateDim(), spec_.actionDim());
  items = replay.stateItems(slot, true, items_.data());
  s = builder_.addState(scratch_, items_.data(), items);
  const int candidates = replay.nextCandidateCount(slot);
  for (int k = 0; k < candidates; ++k) {
    const ActionFeatures c = replay.nextCandidate(slot, k);
    builder_.addSample(scratch_, s, c, builder_.targetFor(items_.data(), items, c));
  }
  const int next_nnz = static_cast<int>(scratch_.state_index.size());
  checkNonZeros(next_nnz, items);
  ints[1] = next_nnz;
  ints[2] = candidates;
  std::copy_n(scratch_.state_index.data(), next_nnz, ints + 3 + max_nnz_);
  std::copy_n(scratch_.state_value.data(), next_nnz, floats + max_nnz_);
  std::copy_n(scratch_.actions.data(), static_cast<std::size_t>(candidates) * action_dim_, action + action_dim_);
}

void ReplayFeatures::checkNonZeros(int nnz, int items) const {
  if (nnz > max_nnz_) {
    throw std::logic_error(fmt::format("ReplayFeatures: a state of {} items has {} non-zeros, more than the {} "
                                       "FeatureSpec::nonZerosPerItem() allows for {} items",
                                       items, nnz, max_nnz_, max_items_));
  }
}

void ReplayFeatures::prefetch(int slot) const {
  auto lines = [](const void* begin, std::size_t bytes) {
    const char* p = static_cast<const char*>(begin);
    for (std::size_t offset = 0; offset < bytes; offset += 64) __builtin_prefetch(p + offset);
    __builtin_prefetch(p + bytes - 1);
  };
  lines(ints_.data() + static_cast<std::size_t>(slot) * int_stride_, sizeof(std::int32_t) * int_stride_);
  lines(floats_.data() + static_cast<std::size_t>(slot) * float_stride_, sizeof(float) * float_stride_);
}

int ReplayFeatures::appendBlock(FeatureBatch& batch, const std::int32_t* index, const float* value, int nnz) {
  batch.state_index.insert(batch.state_index.end(), index, index + nnz);
  batch.state_value.insert(batch.state_value.end(), value, value + nnz);
  batch.state_start.push_back(static_cast<int>(batch.state_index.size()));
  return batch.states() - 1;
}

void ReplayFeatures::appendSample(FeatureBatch& batch, int state, const float* column) {
  const int j = batch.samples();
  batch.sample_state.push_back(state);
  if (batch.actions.cols() <= j) {  // as FeatureBuilder::addSample grows it
    batch.actions.conservativeResize(batch.action_dim, std::max<Eigen::Index>(8, 2 * batch.actions.cols()));
  }
  std::copy_n(column, batch.action_dim, batch.actions.col(j).data());
}

void ReplayFeatures::checkBatch(const FeatureBatch& batch) const {
  if (batch.state_dim != spec_.stateDim() || batch.action_dim != spec_.actionDim()) {
    throw std::invalid_argument(fmt::format("ReplayFeatures: batch dims {}+{} differ from the spec's {}+{}",
                                            batch.state_dim, batch.action_dim, spec_.stateDim(), spec_.actionDim()));
  }
}

float ReplayFeatures::reward(int slot) const { return floats_[static_cast<std::size_t>(slot) * float_stride_]; }

void ReplayFeatures::addCurrent(int slot, FeatureBatch& batch) const {
  checkBatch(batch);
  const std::int32_t* ints = ints_.data() + static_cast<std::size_t>(slot) * int_stride_;
  const float* floats = floats_.data() + static_cast<std::size_t>(slot) * float_stride_ + 1;
  const int s = appendBlock(batch, ints + 3, floats, ints[0]);
  appendSample(batch, s, floats + 2 * max_nnz_);
}

int ReplayFeatures::addNext(int slot, FeatureBatch& batch) const {
  checkBatch(batch);
  const std::int32_t* ints = ints_.data() + static_cast<std::size_t>(slot) * int_stride_;
  const float* floats = floats_.data() + static_cast<std::size_t>(slot) * float_stride_ + 1;
  const int candidates = ints[2];
  if (candidates == 0) return 0;
  const int s = appendBlock(batch, ints + 3 + max_nnz_, floats + max_nnz_, ints[1]);
  const float* columns = floats + 2 * max_nnz_ + action_dim_;
  for (int k = 0; k < candidates; ++k) appendSample(batch, s, columns + static_cast<std::size_t>(k) * action_dim_);
  return candidates;
}

}  // namespace deepbin
