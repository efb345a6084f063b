// The Q model's float kernels: the batched forms give the same bits as one call per sample
// (the training is bit for bit the same whichever the model uses), on sizes that exercise the
// vector tails, odd sample counts and several output groups.
#include "learner/dense_kernels.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace deepbin::kernels {
namespace {

std::vector<float> randomVector(std::mt19937_64& rng, int n) {
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<float> v(n);
  for (float& x : v) x = normal(rng);
  return v;
}

bool sameBits(const float* a, const float* b, int n) { return std::memcmp(a, b, sizeof(float) * n) == 0; }

struct Sizes {
  int n1, n2, k, count;
};

const Sizes kSizes[] = {{200, 10, 3, 450}, {200, 10, 6, 7}, {13, 29, 4, 5}, {8, 1, 1, 2}, {1, 7, 2, 3},
                        {37, 70, 5, 4},    {16, 12, 0, 1},  {203, 13, 3, 6}, {24, 5, 8, 3}};

TEST(DenseKernels, ProjectReluBatchEqualsOneCallPerSample) {
  std::mt19937_64 rng(1);
  for (const Sizes& s : kSizes) {
    SCOPED_TRACE(testing::Message() << "n " << s.n1 << ", k " << s.k << ", count " << s.count);
    const int states = 3;
    const std::vector<float> projection = randomVector(rng, states * s.n1);
    const std::vector<float> weights = randomVector(rng, std::max(s.k, 1) * s.n1);
    const std::vector<float> coeffs = randomVector(rng, std::max(s.k, 1) * s.count);
    std::vector<const float*> columns(std::max(s.k, 1)), bases(s.count);
    for (int c = 0; c < s.k; ++c) columns[c] = weights.data() + c * s.n1;
    for (int j = 0; j < s.count; ++j) bases[j] = projection.data() + (j * 7 % states) * s.n1;
    const long stride = s.n1 + 3;  // a column stride other than n
    std::vector<float> batched(s.count * stride, -1.0f), single(s.count * stride, -1.0f);
    projectReluBatch(bases.data(), columns.data(), coeffs.data(), s.k, s.count, batched.data(), stride, s.n1);
    for (int j = 0; j < s.count; ++j) {
      projectRelu(bases[j], columns.data(), coeffs.data() + j * s.k, s.k, single.data() + j * stride, s.n1);
    }
    EXPECT_TRUE(sameBits(batched.data(), single.data(), s.count * stride));
  }
}

TEST(DenseKernels, DenseReluBatchEqualsOneCallPerSample) {
  std::mt19937_64 rng(2);
  for (const Sizes& s : kSizes) {
    SCOPED_TRACE(testing::Message() << "n_in " << s.n1 << ", n_out " << s.n2 << ", count " << s.count);
    const std::vector<float> w_rows = randomVector(rng, s.n2 * s.n1), bias = randomVector(rng, s.n2);
    const std::vector<float> x = randomVector(rng, s.count * (s.n1 + 1));
    const long out_stride = s.n2 + 2;
    std::vector<float> batched(s.count * out_stride, -1.0f), single(s.count * out_stride, -1.0f);
    denseReluBatch(w_rows.data(), bias.data(), x.data(), s.n1 + 1, s.n1, s.n2, s.count, batched.data(), out_stride);
    for (int j = 0; j < s.count; ++j) {
      denseRelu(w_rows.data(), bias.data(), x.data() + j * (s.n1 + 1), s.n1, s.n2, single.data() + j * out_stride);
    }
    EXPECT_TRUE(sameBits(batched.data(), single.data(), s.count * out_stride));
    int positive = 0;
    for (float v : single) positive += v > 0.0f;
    EXPECT_GT(positive, 0);  // not all cut by the ReLU
  }
}

TEST(DenseKernels, MlpQBatchEqualsOneCallPerSample) {
  std::mt19937_64 rng(3);
  for (const Sizes& s : kSizes) {
    SCOPED_TRACE(testing::Message() << "n1 " << s.n1 << ", n2 " << s.n2 << ", k " << s.k << ", count " << s.count);
    const int states = 4;
    const std::vector<float> projection = randomVector(rng, states * s.n1);
    const std::vector<float> weights = randomVector(rng, std::max(s.k, 1) * s.n1);
    const std::vector<float> coeffs = randomVector(rng, std::max(s.k, 1) * s.count);
    const std::vector<float> w2_rows = randomVector(rng, s.n2 * s.n1), b2 = randomVector(rng, s.n2);
    const std::vector<float> w3 = randomVector(rng, s.n2);
    std::vector<const float*> columns(std::max(s.k, 1)), bases(s.count);
    for (int c = 0; c < s.k; ++c) columns[c] = weights.data() + c * s.n1;
    for (int j = 0; j < s.count; ++j) bases[j] = projection.data() + (j / 3 % states) * s.n1;
    std::vector<float> scratch(2 * s.n1), batched(s.count), single(s.count);
    mlpQBatch(bases.data(), columns.data(), coeffs.data(), s.k, s.count, s.n1, w2_rows.data(), b2.data(), w3.data(), 0.25f,
              s.n2, scratch.data(), batched.data());
    for (int j = 0; j < s.count; ++j) {
      single[j] = mlpQ(bases[j], columns.data(), coeffs.data() + j * s.k, s.k, s.n1, w2_rows.data(), b2.data(), w3.data(),
                       0.25f, s.n2, scratch.data());
    }
    EXPECT_TRUE(sameBits(batched.data(), single.data(), s.count));
  }
}

// gatherAxpy = one axpy per column in order, bit for bit, where n is a multiple of 8 (whatever
// the column count: the AVX2 path takes up to 12 columns per pass); close to a double
// reference with any n. Repeated columns are allowed.
TEST(DenseKernels, GatherAxpyEqualsOneAxpyPerColumn) {
  std::mt19937_64 rng(4);
  for (const int n : {200, 8, 16, 13, 1, 203}) {
    for (const int count : {1, 3, 4, 9, 10, 12, 13, 25, 80}) {
      SCOPED_TRACE(testing::Message() << "n " << n << ", count " << count);
      const int matrix_columns = 30;
      const std::vector<float> matrix = randomVector(rng, matrix_columns * n), values = randomVector(rng, count);
      std::uniform_int_distribution<int> pick(0, matrix_columns - 1);
      std::vector<int> columns(count);
      for (int& c : columns) c = pick(rng);
      const std::vector<float> start = randomVector(rng, n);
      std::vector<float> gathered = start, one_by_one = start;
      gatherAxpy(matrix.data(), columns.data(), values.data(), count, gathered.data(), n);
      for (int k = 0; k < count; ++k) axpy(values[k], matrix.data() + columns[k] * n, one_by_one.data(), n);
      const int n8 = n / 8 * 8;
      EXPECT_TRUE(sameBits(gathered.data(), one_by_one.data(), n8));
      for (int i = 0; i < n; ++i) {
        double reference = start[i];
        for (int k = 0; k < count; ++k) reference += static_cast<double>(values[k]) * matrix[columns[k] * n + i];
        EXPECT_NEAR(gathered[i], reference, 1e-5 * (1.0 + std::abs(reference)) * count) << i;
      }
    }
  }
}

// scatterAxpy = one axpy of scale * values[k] per column, in order, bit for bit where n is a
// multiple of 8, repeated columns included (each gets every update); close to double elsewhere.
TEST(DenseKernels, ScatterAxpyEqualsOneAxpyPerColumnInOrder) {
  std::mt19937_64 rng(6);
  for (const int n : {200, 8, 13, 1, 203}) {
    for (const int count : {1, 4, 10, 12, 13, 30, 80}) {
      SCOPED_TRACE(testing::Message() << "n " << n << ", count " << count);
      const int matrix_columns = 20;  // fewer than 30, 80: repeats
      const std::vector<float> start = randomVector(rng, matrix_columns * n), values = randomVector(rng, count);
      const std::vector<float> x = randomVector(rng, n);
      std::uniform_int_distribution<int> pick(0, matrix_columns - 1);
      std::vector<int> columns(count);
      for (int& c : columns) c = pick(rng);
      if (count > 1) columns[1] = columns[0];
      const float scale = -0.37f;
      std::vector<float> scattered = start, one_by_one = start;
      scatterAxpy(scale, x.data(), columns.data(), values.data(), count, scattered.data(), n);
      for (int k = 0; k < count; ++k) axpy(scale * values[k], x.data(), one_by_one.data() + columns[k] * n, n);
      for (int c = 0; c < matrix_columns; ++c) {
        const int n8 = n / 8 * 8;
        EXPECT_TRUE(sameBits(scattered.data() + c * n, one_by_one.data() + c * n, n8)) << "column " << c;
        for (int i = 0; i < n; ++i) {
          double reference = start[c * n + i];
          for (int k = 0; k < count; ++k) {
            if (columns[k] == c) reference += static_cast<double>(scale) * values[k] * x[i];
          }
          EXPECT_NEAR(scattered[c * n + i], reference, 1e-5 * (1.0 + std::abs(reference)) * count);
        }
      }
    }
  }
}

}  // namespace
}  // namespace deepbin::kernels
