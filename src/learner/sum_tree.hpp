// Binary sum tree over non-negative weights: the sampling structure behind prioritized
// replay (draw index i with probability w_i / sum w in O(log n), update a weight in O(log n)).
#pragma once

#include <cstddef>
#include <vector>

namespace deepbin {

class SumTree {
 public:
  /// `size` weights, all 0. Throws std::invalid_argument for size < 0 or > 2^30.
  explicit SumTree(int size = 0);
  int size() const { return size_; }
  /// Bytes the tree holds (2 x size rounded up to a power of two, doubles; 0 for size 0).
  std::size_t bytesAllocated() const { return tree_.size() * sizeof(double); }

  /// Sets weight `index`. Throws std::out_of_range outside [0, size) and
  /// std::invalid_argument for a negative or non-finite weight.
  void set(int index, double weight);
  double get(int index) const;
  /// Sum of all weights (exact up to double rounding: every node is recomputed from its
  /// children on set(), so no error accumulates over many updates).
  double total() const { return tree_.empty() ? 0.0 : tree_[1]; }

  /// The index whose cumulative interval [w_0 + ... + w_{i-1}, w_0 + ... + w_i) holds
  /// `value` (clamped into [0, total())); never an index of weight 0. Throws
  /// std::logic_error when total() is 0.
  int find(double value) const;

 private:
  int size_ = 0;
  int leaves_ = 0;              // power of two >= size_
  std::vector<double> tree_;    // 1-based heap layout: node k has children 2k, 2k + 1; leaves at leaves_ + i
};

}  // namespace deepbin
