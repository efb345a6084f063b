// Sum tree (heap layout, power-of-two leaves) for prioritized replay sampling.
#include "learner/sum_tree.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace deepbin {

SumTree::SumTree(int size) : size_(size) {
  if (size < 0 || size > (1 << 30)) throw std::invalid_argument(fmt::format("SumTree: size {} outside [0, 2^30]", size));
  leaves_ = 1;
  while (leaves_ < size_) leaves_ *= 2;
  if (size_ > 0) tree_.assign(2 * static_cast<std::size_t>(leaves_), 0.0);
}

void SumTree::set(int index, double weight) {
  if (index < 0 || index >= size_) throw std::out_of_range(fmt::format("SumTree: index {} outside [0, {})", index, size_));
  if (!(weight >= 0.0) || !std::isfinite(weight)) {
    throw std::invalid_argument(fmt::format("SumTree: weight {} of index {} is not a finite number >= 0", weight, index));
  }
  std::size_t node = static_cast<std::size_t>(leaves_) + index;
  tree_[node] = weight;
  for (node /= 2; node >= 1; node /= 2) tree_[node] = tree_[2 * node] + tree_[2 * node + 1];
}

double SumTree::get(int index) const {
  if (index < 0 || index >= size_) throw std::out_of_range(fmt::format("SumTree: index {} outside [0, {})", index, size_));
  return tree_[static_cast<std::size_t>(leaves_) + index];
}

int SumTree::find(double value) const {
  if (!(total() > 0.0)) throw std::logic_error("SumTree::find: all weights are 0");
  value = std::clamp(value, 0.0, total());
  std::size_t node = 1;
  while (node < static_cast<std::size_t>(leaves_)) {
    const double left = tree_[2 * node], right = tree_[2 * node + 1];
    // Rounding can leave `value` at or past the left sum when the right side is empty (or
    // exactly at total()); such a value belongs to the last non-empty leaf on the left.
    if (value < left || !(right > 0.0)) {
      node = 2 * node;
    } else {
      value -= left;
      node = 2 * node + 1;
    }
  }
  return static_cast<int>(node - static_cast<std::size_t>(leaves_));
}

}  // namespace deepbin
