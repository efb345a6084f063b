// Circular replay buffer with compact fixed-size slots; save/load as one checksummed file.
#include "learner/replay_buffer.hpp"

#include "learner/binary_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace deepbin {

namespace {
constexpr char kReplayMagic[8] = {'D', 'B', 'R', 'E', 'P', 'L', 'Y', '\0'};
constexpr std::uint32_t kReplayVersion = 3;  // 2: priorities, 3: pushes and tilted grasps
}  // namespace

void ReplayConfig::validate() const {
  if (capacity < 1) throw std::invalid_argument(fmt::format("ReplayConfig.capacity = {} must be >= 1", capacity));
  if (max_items < 1 || max_items > 255) {
    throw std::invalid_argument(fmt::format("ReplayConfig.max_items = {} must be in [1, 255]", max_items));
  }
  if (max_candidates < 1 || max_candidates > 255) {
    throw std::invalid_argument(fmt::format("ReplayConfig.max_candidates = {} must be in [1, 255]", max_candidates));
  }
}

ReplayBuffer::ReplayBuffer(const ReplayConfig& config) : config_(config) {
  config_.validate();
  const std::size_t cap = static_cast<std::size_t>(config_.capacity);
  for (int k = 0; k < 2; ++k) {
    item_count_[k].assign(cap, 0);
    item_id_[k].assign(cap * config_.max_items, -1);
    item_pose_[k].assign(cap * config_.max_items * 7, 0.0f);
  }
  action_.assign(cap, CompactAction{-1, 0, {0, 0, 0, 0, 0, 0, 0}});
  reward_.assign(cap, 0.0f);
  done_.assign(cap, 0);
  candidate_count_.assign(cap, 0);
  candidates_.assign(cap * config_.max_candidates, CompactAction{-1, 0, {0, 0, 0, 0, 0, 0, 0}});
  if (config_.prioritized) priorities_ = SumTree(config_.capacity);
}

ReplayBuffer::CompactAction ReplayBuffer::compact(const ActionFeatures& a, const char* field) {
  if (a.item_id < 0 || a.item_id > std::numeric_limits<std::int16_t>::max()) {
    throw std::invalid_argument(fmt::format("replay: {}.item_id = {} outside [0, 32767]", field, a.item_id));
  }
  CompactAction c;
  c.item_id = static_cast<std::int16_t>(a.item_id);
  c.values[0] = static_cast<float>(a.x_m);
  c.values[1] = static_cast<float>(a.y_m);
  c.values[2] = static_cast<float>(a.theta_rad);
  c.values[3] = static_cast<float>(a.depth_m);
  c.values[4] = static_cast<float>(a.p_grasp);
  c.push = a.push ? 1 : 0;
  c.values[5] = static_cast<float>(a.push ? std::atan2(a.push_dy, a.push_dx) : a.tilt_rad);
  c.values[6] = static_cast<float>(a.push ? a.push_length_m : a.opening_m);
  return c;
}

ActionFeatures ReplayBuffer::expand(const CompactAction& c) {
  ActionFeatures a;
  a.item_id = c.item_id;
  a.x_m = c.values[0];
  a.y_m = c.values[1];
  a.theta_rad = c.values[2];
  a.depth_m = c.values[3];
  a.p_grasp = c.values[4];
  a.push = c.push != 0;
  if (a.push) {
    a.push_dx = std::cos(c.values[5]);
    a.push_dy = std::sin(c.values[5]);
    a.push_length_m = c.values[6];
  } else {
    a.tilt_rad = c.values[5];
    a.opening_m = c.values[6];
  }
  return a;
}

void ReplayBuffer::storeState(int slot, bool next, const PileState& state) {
  const int k = next ? 1 : 0;
  const int n = static_cast<int>(state.items.size());
  item_count_[k][slot] = static_cast<std::uint8_t>(n);
  const std::size_t base = static_cast<std::size_t>(slot) * config_.max_items;
  for (int i = 0; i < n; ++i) {
    const ItemPose& p = state.items[i];
    item_id_[k][base + i] = static_cast<std::int16_t>(p.item_id);
    float* pose = &item_pose_[k][(base + i) * 7];
    pose[0] = static_cast<float>(p.position_m.x());
    pose[1] = static_cast<float>(p.position_m.y());
    pose[2] = static_cast<float>(p.position_m.z());
    pose[3] = static_cast<float>(p.orientation.w());
    pose[4] = static_cast<float>(p.orientation.x());
    pose[5] = static_cast<float>(p.orientation.y());
    pose[6] = static_cast<float>(p.orientation.z());
  }
}

void ReplayBuffer::add(const Transition& t) {
  auto checkState = [&](const PileState& s, const char* field) {
    if (static_cast<int>(s.items.size()) > config_.max_items) {
      throw std::invalid_argument(fmt::format("replay: {} has {} items, more than max_items = {}", field, s.items.size(),
                                              config_.max_items));
    }
    for (std::size_t i = 0; i < s.items.size(); ++i) {
      const int id = s.items[i].item_id;
      if (id < 0 || id > std::numeric_limits<std::int16_t>::max()) {
        throw std::invalid_argument(fmt::format("replay: {}.items[{}].item_id = {} outside [0, 32767]", field, i, id));
      }
    }
  };
  checkState(t.state, "state");
  checkState(t.next_state, "next_state");
  if (static_cast<int>(t.next_candidates.size()) > config_.max_candidates) {
    throw std::invalid_argument(fmt::format("replay: next_candidates has {} entries, more than max_candidates = {}",
                                            t.next_candidates.size(), config_.max_candidates));
  }
  if (!t.done && t.next_candidates.empty()) {
    throw std::invalid_argument("replay: transition not done but next_candidates is empty (nothing to bootstrap from)");
  }
  if (!std::isfinite(t.reward)) throw std::invalid_argument(fmt::format("replay: reward = {} is not finite", t.reward));
  const CompactAction action = compact(t.action, "action");
  std::vector<CompactAction> next(t.next_candidates.size());
  for (std::size_t i = 0; i < next.size(); ++i) next[i] = compact(t.next_candidates[i], "next_candidates[]");

  const int slot = next_slot_;
  storeState(slot, false, t.state);
  storeState(slot, true, t.next_state);
  action_[slot] = action;
  reward_[slot] = static_cast<float>(t.reward);
  done_[slot] = t.done ? 1 : 0;
  candidate_count_[slot] = static_cast<std::uint8_t>(next.size());
  for (std::size_t i = 0; i < next.size(); ++i) candidates_[static_cast<std::size_t>(slot) * config_.max_candidates + i] = next[i];
  if (config_.prioritized) priorities_.set(slot, max_priority_);
  next_slot_ = (next_slot_ + 1) % config_.capacity;
  if (size_ < config_.capacity) ++size_;
  ++total_added_;
}

void ReplayBuffer::samplePrioritized(std::mt19937_64& rng, int n, std::vector<int>& slots,
                                     std::vector<double>& probabilities) const {
  if (!config_.prioritized) throw std::logic_error("ReplayBuffer::samplePrioritized: the buffer keeps no priorities");
  if (size_ == 0) throw std::logic_error("ReplayBuffer::samplePrioritized: the buffer is empty");
  if (n < 0) throw std::invalid_argument(fmt::format("ReplayBuffer::samplePrioritized: n = {} < 0", n));
  const double total = priorities_.total();
  const double slice = total / std::max(n, 1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  slots.resize(n);
  probabilities.resize(n);
  for (int i = 0; i < n; ++i) {
    slots[i] = priorities_.find((i + unit(rng)) * slice);
    probabilities[i] = priorities_.get(slots[i]) / total;
  }
}

void ReplayBuffer::setPriority(int slot, double priority) {
  if (!config_.prioritized) throw std::logic_error("ReplayBuffer::setPriority: the buffer keeps no priorities");
  if (slot < 0 || slot >= size_) throw std::out_of_range(fmt::format("replay: slot {} outside [0, {})", slot, size_));
  if (!(priority > 0.0) || !std::isfinite(priority)) {
    throw std::invalid_argument(fmt::format("replay: priority {} of slot {} is not finite and > 0", priority, slot));
  }
  priorities_.set(slot, priority);
  max_priority_ = std::max(max_priority_, priority);
}

double ReplayBuffer::priority(int slot) const {
  if (!config_.prioritized) throw std::logic_error("ReplayBuffer::priority: the buffer keeps no priorities");
  if (slot < 0 || slot >= size_) throw std::out_of_range(fmt::format("replay: slot {} outside [0, {})", slot, size_));
  return priorities_.get(slot);
}

void ReplayBuffer::setPrioritized(bool prioritized) {
  if (prioritized == config_.prioritized) return;
  config_.prioritized = prioritized;
  max_priority_ = 1.0;
  priorities_ = SumTree(prioritized ? config_.capacity : 0);
  if (prioritized) {
    for (int slot = 0; slot < size_; ++slot) priorities_.set(slot, 1.0);
  }
}

std::vector<int> ReplayBuffer::sampleIndices(std::mt19937_64& rng, int n) const {
  if (size_ == 0) throw std::logic_error("ReplayBuffer::sampleIndices: the buffer is empty");
  if (n < 0) throw std::invalid_argument(fmt::format("ReplayBuffer::sampleIndices: n = {} < 0", n));
  std::uniform_int_distribution<int> pick(0, size_ - 1);
  std::vector<int> out(n);
  for (int& i : out) i = pick(rng);
  return out;
}

std::vector<Transition> ReplayBuffer::sample(std::mt19937_64& rng, int n) const {
  std::vector<Transition> out;
  for (int i : sampleIndices(rng, n)) out.push_back(get(i));
  return out;
}

int ReplayBuffer::slotOfAdded(std::int64_t added_index) const {
  if (added_index < total_added_ - size_ || added_index >= total_added_) {
    throw std::out_of_range(fmt::format("replay: transition #{} is not held (held: #{} .. #{})", added_index,
                                        total_added_ - size_, total_added_ - 1));
  }
  return static_cast<int>(added_index % config_.capacity);
}

int ReplayBuffer::stateItems(int index, bool next, ItemPose* items) const {
  const int k = next ? 1 : 0;
  const int n = item_count_[k][index];
  const std::size_t base = static_cast<std::size_t>(index) * config_.max_items;
  for (int i = 0; i < n; ++i) {
    const float* pose = &item_pose_[k][(base + i) * 7];
    items[i].item_id = item_id_[k][base + i];
    items[i].position_m = Eigen::Vector3d(pose[0], pose[1], pose[2]);
    items[i].orientation = Eigen::Quaterniond(pose[3], pose[4], pose[5], pose[6]);
  }
  return n;
}

void ReplayBuffer::prefetch(int index) const {
  auto lines = [](const void* begin, std::size_t bytes) {
    const char* p = static_cast<const char*>(begin);
    for (std::size_t offset = 0; offset < bytes; offset += 64) __builtin_prefetch(p + offset);
  };
  const std::size_t items = static_cast<std::size_t>(index) * config_.max_items;
  for (int k = 0; k < 2; ++k) {
    lines(&item_id_[k][items], sizeof(std::int16_t) * config_.max_items);
    lines(&item_pose_[k][items * 7], sizeof(float) * 7 * config_.max_items);
    __builtin_prefetch(&item_count_[k][index]);
  }
  lines(&candidates_[static_cast<std::size_t>(index) * config_.max_candidates],
        sizeof(CompactAction) * std::max<int>(1, candidate_count_[index]));
  __builtin_prefetch(&action_[index]);
}

ActionFeatures ReplayBuffer::action(int index) const { return expand(action_[index]); }

ActionFeatures ReplayBuffer::nextCandidate(int index, int k) const {
  return expand(candidates_[static_cast<std::size_t>(index) * config_.max_candidates + k]);
}

Transition ReplayBuffer::get(int index) const {
  if (index < 0 || index >= size_) throw std::out_of_range(fmt::format("replay: slot {} outside [0, {})", index, size_));
  Transition t;
  std::vector<ItemPose> items(config_.max_items);
  t.state.items.assign(items.begin(), items.begin() + stateItems(index, false, items.data()));
  t.next_state.items.assign(items.begin(), items.begin() + stateItems(index, true, items.data()));
  t.action = action(index);
  t.reward = reward_[index];
  t.done = done_[index] != 0;
  for (int k = 0; k < candidate_count_[index]; ++k) t.next_candidates.push_back(nextCandidate(index, k));
  return t;
}

std::size_t ReplayBuffer::bytesPerTransition() const {
  const std::size_t per_state = sizeof(std::uint8_t) + config_.max_items * (sizeof(std::int16_t) + 7 * sizeof(float));
  // Priorities (when kept): the sum tree's bytes spread over the slots, rounded up.
  const std::size_t capacity = static_cast<std::size_t>(config_.capacity);
  const std::size_t tree = (priorities_.bytesAllocated() + capacity - 1) / capacity;
  return 2 * per_state + sizeof(CompactAction) + sizeof(float) + sizeof(std::uint8_t) + sizeof(std::uint8_t) +
         config_.max_candidates * sizeof(CompactAction) + tree;
}

void ReplayBuffer::save(const std::filesystem::path& path) const {
  BlobWriter w;
  w.put<std::int32_t>(config_.capacity);
  w.put<std::int32_t>(config_.max_items);
  w.put<std::int32_t>(config_.max_candidates);
  w.put<std::int32_t>(size_);
  w.put<std::int32_t>(next_slot_);
  w.put<std::int64_t>(total_added_);
  // Slots 0 .. size_ - 1 are the filled ones (the buffer fills from slot 0 and only wraps once
  // full): only those are written, so a young buffer makes a small file.
  const std::size_t n = static_cast<std::size_t>(size_);
  const std::size_t items = static_cast<std::size_t>(config_.max_items);
  for (int k = 0; k < 2; ++k) {
    w.putArrayPrefix(item_count_[k], n);
    w.putArrayPrefix(item_id_[k], n * items);
    w.putArrayPrefix(item_pose_[k], n * items * 7);
  }
  w.putArrayPrefix(action_, n);
  w.putArrayPrefix(reward_, n);
  w.putArrayPrefix(done_, n);
  w.putArrayPrefix(candidate_count_, n);
  w.putArrayPrefix(candidates_, n * static_cast<std::size_t>(config_.max_candidates));
  w.put<std::uint8_t>(config_.prioritized ? 1 : 0);  // since version 2
  if (config_.prioritized) {
    w.put<double>(max_priority_);
    std::vector<double> priorities(n);
    for (std::size_t i = 0; i < n; ++i) priorities[i] = priorities_.get(static_cast<int>(i));
    w.putArrayPrefix(priorities, n);
  }
  writeContainerFile(path, kReplayMagic, kReplayVersion, w.blob());
}

ReplayBuffer ReplayBuffer::load(const std::filesystem::path& path) {
  std::uint32_t version = 0;
  const std::string payload = readContainerFile(path, kReplayMagic, 1, kReplayVersion, &version);
  BlobReader r(payload, "'" + path.string() + "'");
  ReplayConfig config;
  config.capacity = r.get<std::int32_t>("capacity");
  config.max_items = r.get<std::int32_t>("max_items");
  config.max_candidates = r.get<std::int32_t>("max_candidates");
  try {
    config.validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(fmt::format("'{}': {}", path.string(), e.what()));
  }
  ReplayBuffer buffer(config);
  buffer.size_ = r.get<std::int32_t>("size");
  buffer.next_slot_ = r.get<std::int32_t>("next_slot");
  buffer.total_added_ = r.get<std::int64_t>("total_added");
  if (buffer.size_ < 0 || buffer.size_ > config.capacity || buffer.next_slot_ < 0 || buffer.next_slot_ >= config.capacity) {
    throw std::runtime_error(fmt::format("'{}': size {} / next slot {} inconsistent with capacity {}", path.string(),
                                         buffer.size_, buffer.next_slot_, config.capacity));
  }
  // Files hold the filled slots only (older files: every slot).
  const std::size_t cap = static_cast<std::size_t>(config.capacity), n = static_cast<std::size_t>(buffer.size_);
  const std::size_t items = static_cast<std::size_t>(config.max_items);
  const std::size_t cands = static_cast<std::size_t>(config.max_candidates);
  for (int k = 0; k < 2; ++k) {
    r.getArrayPrefix("item_count", buffer.item_count_[k], n, cap);
    r.getArrayPrefix("item_id", buffer.item_id_[k], n * items, cap * items);
    r.getArrayPrefix("item_pose", buffer.item_pose_[k], n * items * 7, cap * items * 7);
  }
  // Versions 1-2 hold top-down grasps only (no push flag, tilt, opening or push fields).
  auto getActions = [&](const char* field, std::vector<CompactAction>& out, std::size_t prefix, std::size_t full) {
    if (version >= 3) {
      r.getArrayPrefix(field, out, prefix, full);
      return;
    }
    std::vector<CompactActionV2> old;
    r.getArrayPrefix(field, old, prefix, full);
    for (std::size_t i = 0; i < old.size() && i < out.size(); ++i) {
      out[i] = CompactAction{old[i].item_id, 0, {0, 0, 0, 0, 0, 0, 0}};
      std::copy_n(old[i].values, 5, out[i].values);
    }
  };
  getActions("action", buffer.action_, n, cap);
  r.getArrayPrefix("reward", buffer.reward_, n, cap);
  r.getArrayPrefix("done", buffer.done_, n, cap);
  r.getArrayPrefix("candidate_count", buffer.candidate_count_, n, cap);
  getActions("candidates", buffer.candidates_, n * cands, cap * cands);
  if (version >= 2 && r.get<std::uint8_t>("prioritized") != 0) {
    buffer.setPrioritized(true);
    const double max_priority = r.get<double>("max_priority");
    std::vector<double> priorities;
    r.getArrayPrefix("priorities", priorities, n, n);
    try {
      for (std::size_t i = 0; i < n; ++i) buffer.setPriority(static_cast<int>(i), priorities[i]);
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("'{}': {}", path.string(), e.what()));
    }
    if (!(max_priority >= buffer.max_priority_) || !std::isfinite(max_priority)) {
      throw std::runtime_error(fmt::format("'{}': max_priority {} is below a held priority ({})", path.string(),
                                           max_priority, buffer.max_priority_));
    }
    buffer.max_priority_ = max_priority;
  }
  if (!r.atEnd()) throw std::runtime_error(fmt::format("'{}': unexpected bytes after the last field", path.string()));
  return buffer;
}

}  // namespace deepbin
