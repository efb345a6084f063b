// Binary blobs for the learner's checkpoint and replay files: a little-endian writer/reader of
// the payloads that files/container_file.hpp wraps (header, checksum) and writes atomically.
#pragma once

#include "files/container_file.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace deepbin {

class BlobWriter {
 public:
  template <typename T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    blob_.append(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  void putString(const std::string& s) {
    put<std::uint64_t>(s.size());
    blob_ += s;
  }
  void putVector(const Eigen::VectorXf& v) {
    put<std::uint64_t>(static_cast<std::uint64_t>(v.size()));
    blob_.append(reinterpret_cast<const char*>(v.data()), sizeof(float) * static_cast<std::size_t>(v.size()));
  }
  template <typename T>
  void putArray(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    put<std::uint64_t>(v.size());
    blob_.append(reinterpret_cast<const char*>(v.data()), sizeof(T) * v.size());
  }
  /// The first `count` values of `v` (count <= v.size()), with the count first.
  template <typename T>
  void putArrayPrefix(const std::vector<T>& v, std::size_t count) {
    static_assert(std::is_trivially_copyable_v<T>);
    count = std::min(count, v.size());
    put<std::uint64_t>(count);
    blob_.append(reinterpret_cast<const char*>(v.data()), sizeof(T) * count);
  }
  const std::string& blob() const { return blob_; }

 private:
  std::string blob_;
};

/// Reads what BlobWriter wrote; every read past the end throws std::runtime_error naming
/// `what` (the file) and the field.
class BlobReader {
 public:
  BlobReader(const std::string& blob, std::string what) : blob_(blob), what_(std::move(what)) {}
  template <typename T>
  T get(const char* field) {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T), field);
    T value;
    std::memcpy(&value, blob_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }
  std::string getString(const char* field) {
    const auto n = get<std::uint64_t>(field);
    need(n, field);
    std::string s = blob_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  Eigen::VectorXf getVector(const char* field, Eigen::Index expected_size) {
    const auto n = get<std::uint64_t>(field);
    if (expected_size >= 0 && n != static_cast<std::uint64_t>(expected_size)) {
      throw std::runtime_error(what_ + ": field " + field + " has " + std::to_string(n) + " values, expected " +
                               std::to_string(expected_size));
    }
    need(n * sizeof(float), field);
    Eigen::VectorXf v(static_cast<Eigen::Index>(n));
    std::memcpy(v.data(), blob_.data() + pos_, n * sizeof(float));
    pos_ += n * sizeof(float);
    return v;
  }
  template <typename T>
  void getArray(const char* field, std::vector<T>& v, std::size_t expected_size) {
    const auto n = get<std::uint64_t>(field);
    if (n != expected_size) {
      throw std::runtime_error(what_ + ": field " + field + " has " + std::to_string(n) + " values, expected " +
                               std::to_string(expected_size));
    }
    need(n * sizeof(T), field);
    v.resize(n);
    std::memcpy(v.data(), blob_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
  }
  /// An array of `prefix_size` or `full_size` values (a prefix written by putArrayPrefix, or
  /// the whole array) copied over the start of `v`, which is resized to `full_size` (values
  /// past the prefix keep what `v` held); any other length throws naming the field.
  template <typename T>
  void getArrayPrefix(const char* field, std::vector<T>& v, std::size_t prefix_size, std::size_t full_size) {
    const auto n = get<std::uint64_t>(field);
    if (n != prefix_size && n != full_size) {
      throw std::runtime_error(what_ + ": field " + field + " has " + std::to_string(n) + " values, expected " +
                               std::to_string(prefix_size) + " or " + std::to_string(full_size));
    }
    need(n * sizeof(T), field);
    v.resize(full_size);
    std::memcpy(v.data(), blob_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
  }
  bool atEnd() const { return pos_ == blob_.size(); }
  const std::string& what() const { return what_; }

 private:
  void need(std::size_t n, const char* field) const {
    if (blob_.size() - pos_ < n) throw std::runtime_error(what_ + ": payload ends inside field " + field);
  }
  const std::string& blob_;
  std::string what_;
  std::size_t pos_ = 0;
};

}  // namespace deepbin
