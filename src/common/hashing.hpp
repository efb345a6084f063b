// Stable hashing and seed mixing shared by every library: FNV-1a/64 over explicitly
// serialised values (never pointers or padding) and splitmix64 for deriving seeds.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <cstring>
#include <string>

namespace deepbin {

/// Mixes a 64-bit value (splitmix64's finaliser): derives independent seeds from ids.
inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// The pile seed of simulator `worker_id` in a run of seed `base_seed` (PileSim::reset gets it
/// with the episode id; deepbin_sim derives it so), also the seed of the agent's policy draws
/// for that worker's episodes.
inline std::uint64_t workerPileSeed(std::uint64_t base_seed, int worker_id) {
  return splitmix64(base_seed ^ splitmix64(static_cast<std::uint64_t>(worker_id)));
}

/// FNV-1a, 64 bit. Integers are fed as 8 little-endian bytes, doubles by their bits
/// (-0 and +0 alike), strings with their length first: same values, same hash, anywhere.
class Fnv1a64 {
 public:
  void bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      state_ ^= p[i];
      state_ *= 0x100000001b3ULL;
    }
  }
  void integer(std::uint64_t value) {
    unsigned char le[8];
    for (int i = 0; i < 8; ++i) le[i] = static_cast<unsigned char>(value >> (8 * i));
    bytes(le, 8);
  }
  void real(double value) {
    if (value == 0.0) value = 0.0;
    std::uint64_t bits;
    std::memcpy(&bits, &value, sizeof(bits));
    integer(bits);
  }
  void text(const std::string& s) {
    integer(s.size());
    bytes(s.data(), s.size());
  }
  template <typename Derived>
  void matrix(const Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      for (Eigen::Index c = 0; c < m.cols(); ++c) real(static_cast<double>(m(r, c)));
  }
  std::uint64_t value() const { return state_; }

 private:
  std::uint64_t state_ = 0xcbf29ce484222325ULL;
};

}  // namespace deepbin
