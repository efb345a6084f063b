// AVX2/FMA (function-level target, no global flags, so no Eigen ABI change) and portable
// versions of the Q-model kernels; the AVX2 path is taken when the CPU reports it.
#include "learner/dense_kernels.hpp"

#include <algorithm>
#include <cmath>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define DEEPBIN_HAVE_AVX2_PATH 1
#endif

namespace deepbin::kernels {
namespace {

void axpyPortable(float a, const float* x, float* y, int n) {
  for (int i = 0; i < n; ++i) y[i] += a * x[i];
}

void projectReluPortable(const float* base, const float* const* columns, const float* coeffs, int k, float* out, int n) {
  for (int i = 0; i < n; ++i) {
    float v = base[i];
    for (int c = 0; c < k; ++c) v += coeffs[c] * columns[c][i];
    out[i] = std::max(v, 0.0f);
  }
}

float mlpQPortable(const float* base, const float* const* columns, const float* coeffs, int k, int n1,
                   const float* w2_rows, const float* b2, const float* w3, float b3, int n2, float* h1) {
  projectReluPortable(base, columns, coeffs, k, h1, n1);
  float q = b3;
  for (int r = 0; r < n2; ++r) {
    float sum = b2[r];
    const float* row = w2_rows + static_cast<long>(r) * n1;
    for (int i = 0; i < n1; ++i) sum += row[i] * h1[i];
    q += w3[r] * std::max(sum, 0.0f);
  }
  return q;
}

void denseReluPortable(const float* w_rows, const float* bias, const float* x, int n_in, int n_out, float* out) {
  for (int r = 0; r < n_out; ++r) {
    float sum = 0.0f;
    const float* row = w_rows + static_cast<long>(r) * n_in;
    for (int i = 0; i < n_in; ++i) sum += row[i] * x[i];
    out[r] = std::max(bias[r] + sum, 0.0f);
  }
}

void projectReluBatchPortable(const float* const* bases, const float* const* columns, const float* coeffs, int k,
                              int count, float* out, long out_stride, int n) {
  for (int j = 0; j < count; ++j) {
    projectReluPortable(bases[j], columns, coeffs + static_cast<long>(j) * k, k, out + j * out_stride, n);
  }
}

void denseReluBatchPortable(const float* w_rows, const float* bias, const float* x, long x_stride, int n_in, int n_out,
                            int count, float* out, long out_stride) {
  for (int j = 0; j < count; ++j) denseReluPortable(w_rows, bias, x + j * x_stride, n_in, n_out, out + j * out_stride);
}

void mlpQBatchPortable(const float* const* bases, const float* const* columns, const float* coeffs, int k, int count,
                       int n1, const float* w2_rows, const float* b2, const float* w3, float b3, int n2, float* h1,
                       float* q) {
  for (int j = 0; j < count; ++j) {
    q[j] = mlpQPortable(bases[j], columns, coeffs + static_cast<long>(j) * k, k, n1, w2_rows, b2, w3, b3, n2, h1);
  }
}

void gatherAxpyPortable(const float* matrix, const int* columns, const float* values, int count, float* y, int n) {
  for (int k = 0; k < count; ++k) axpyPortable(values[k], matrix + static_cast<std::size_t>(columns[k]) * n, y, n);
}

void scatterAxpyPortable(float scale, const float* x, const int* columns, const float* values, int count,
                         float* matrix, int n) {
  for (int k = 0; k < count; ++k) axpyPortable(scale * values[k], x, matrix + static_cast<std::size_t>(columns[k]) * n, n);
}

void adamStepPortable(float* p, float* m, float* v, const float* g, int n, float beta1, float beta2, float step_size,
                      float eps_hat) {
  for (int i = 0; i < n; ++i) {
    const float gi = g ? g[i] : 0.0f;
    // Explicit fused multiply-adds, as the AVX2 path: both give the same bits.
    m[i] = std::fma(1.0f - beta1, gi, beta1 * m[i]);
    v[i] = std::fma((1.0f - beta2) * gi, gi, beta2 * v[i]);
    p[i] -= step_size * m[i] / (std::sqrt(v[i]) + eps_hat);
  }
}

#ifdef DEEPBIN_HAVE_AVX2_PATH
__attribute__((target("avx2,fma"))) void axpyAvx2(float a, const float* x, float* y, int n) {
  const __m256 va = _mm256_set1_ps(a);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    _mm256_storeu_ps(y + i, _mm256_fmadd_ps(va, _mm256_loadu_ps(x + i), _mm256_loadu_ps(y + i)));
  }
  for (; i < n; ++i) y[i] += a * x[i];
}

// y[i] += sum_k values[k] * columns[k][i] for i < n8 (a multiple of 8), k < K: y loaded and
// stored once for all K columns, each element the multiply-adds in the order k = 0, 1, ...
template <int K>
__attribute__((target("avx2,fma"))) void gatherBlockAvx2(const float* matrix, const int* columns, const float* values,
                                                         float* y, int n, int n8) {
  const float* c[K];
  __m256 v[K];
#pragma GCC unroll 12
  for (int k = 0; k < K; ++k) {
    c[k] = matrix + static_cast<std::size_t>(columns[k]) * n;
    v[k] = _mm256_set1_ps(values[k]);
  }
  for (int i = 0; i < n8; i += 8) {
    __m256 acc = _mm256_loadu_ps(y + i);
#pragma GCC unroll 12
    for (int k = 0; k < K; ++k) acc = _mm256_fmadd_ps(v[k], _mm256_loadu_ps(c[k] + i), acc);
    _mm256_storeu_ps(y + i, acc);
  }
}

__attribute__((target("avx2,fma"))) void gatherAxpyAvx2(const float* matrix, const int* columns, const float* values,
                                                        int count, float* y, int n) {
  // Up to 12 columns per pass over y (their broadcast values in registers). Every element gets
  // y += values[k] * column k as one fused multiply-add per k, in order, whatever the blocking.
  const int n8 = n & ~7;
  for (int k0 = 0; k0 < count;) {
    const int block = std::min(12, count - k0);
    const int* cols = columns + k0;
    const float* vals = values + k0;
    switch (block) {
      case 1: gatherBlockAvx2<1>(matrix, cols, vals, y, n, n8); break;
      case 2: gatherBlockAvx2<2>(matrix, cols, vals, y, n, n8); break;
      case 3: gatherBlockAvx2<3>(matrix, cols, vals, y, n, n8); break;
      case 4: gatherBlockAvx2<4>(matrix, cols, vals, y, n, n8); break;
      case 5: gatherBlockAvx2<5>(matrix, cols, vals, y, n, n8); break;
      case 6: gatherBlockAvx2<6>(matrix, cols, vals, y, n, n8); break;
      case 7: gatherBlockAvx2<7>(matrix, cols, vals, y, n, n8); break;
      case 8: gatherBlockAvx2<8>(matrix, cols, vals, y, n, n8); break;
      case 9: gatherBlockAvx2<9>(matrix, cols, vals, y, n, n8); break;
      case 10: gatherBlockAvx2<10>(matrix, cols, vals, y, n, n8); break;
      case 11: gatherBlockAvx2<11>(matrix, cols, vals, y, n, n8); break;
      default: gatherBlockAvx2<12>(matrix, cols, vals, y, n, n8); break;
    }
    k0 += block;
  }
  if (n8 == n) return;
  // The last n % 8 elements as the four-column version did them (groups of four columns in one
  // expression, then single columns), so that they keep their bits too.
  int k = 0;
  for (; k + 4 <= count; k += 4) {
    const float* c0 = matrix + static_cast<std::size_t>(columns[k]) * n;
    const float* c1 = matrix + static_cast<std::size_t>(columns[k + 1]) * n;
    const float* c2 = matrix + static_cast<std::size_t>(columns[k + 2]) * n;
    const float* c3 = matrix + static_cast<std::size_t>(columns[k + 3]) * n;
    for (int i = n8; i < n; ++i) y[i] += values[k] * c0[i] + values[k + 1] * c1[i] + values[k + 2] * c2[i] + values[k + 3] * c3[i];
  }
  for (; k < count; ++k) {
    const float* c = matrix + static_cast<std::size_t>(columns[k]) * n;
    for (int i = n8; i < n; ++i) y[i] += values[k] * c[i];
  }
}

// matrix column columns[k] += (scale * values[k]) * x for k < K over i < n8 (a multiple of 8):
// x loaded once per chunk for the K columns, the K factors broadcast once; per element one fused
// multiply-add per k, in the order k = 0, 1, ... (columns may repeat).
template <int K>
__attribute__((target("avx2,fma"))) void scatterBlockAvx2(float scale, const float* x, const int* columns,
                                                          const float* values, float* matrix, int n, int n8) {
  float* c[K];
  __m256 f[K];
#pragma GCC unroll 12
  for (int k = 0; k < K; ++k) {
    c[k] = matrix + static_cast<std::size_t>(columns[k]) * n;
    f[k] = _mm256_set1_ps(scale * values[k]);
  }
  for (int i = 0; i < n8; i += 8) {
    const __m256 xi = _mm256_loadu_ps(x + i);
#pragma GCC unroll 12
    for (int k = 0; k < K; ++k) _mm256_storeu_ps(c[k] + i, _mm256_fmadd_ps(f[k], xi, _mm256_loadu_ps(c[k] + i)));
  }
}

__attribute__((target("avx2,fma"))) void scatterAxpyAvx2(float scale, const float* x, const int* columns,
                                                         const float* values, int count, float* matrix, int n) {
  const int n8 = n & ~7;
  for (int k0 = 0; k0 < count;) {
    const int block = std::min(12, count - k0);
    const int* cols = columns + k0;
    const float* vals = values + k0;
    switch (block) {
      case 1: scatterBlockAvx2<1>(scale, x, cols, vals, matrix, n, n8); break;
      case 2: scatterBlockAvx2<2>(scale, x, cols, vals, matrix, n, n8); break;
      case 3: scatterBlockAvx2<3>(scale, x, cols, vals, matrix, n, n8); break;
      case 4: scatterBlockAvx2<4>(scale, x, cols, vals, matrix, n, n8); break;
      case 5: scatterBlockAvx2<5>(scale, x, cols, vals, matrix, n, n8); break;
      case 6: scatterBlockAvx2<6>(scale, x, cols, vals, matrix, n, n8); break;
      case 7: scatterBlockAvx2<7>(scale, x, cols, vals, matrix, n, n8); break;
      case 8: scatterBlockAvx2<8>(scale, x, cols, vals, matrix, n, n8); break;
      case 9: scatterBlockAvx2<9>(scale, x, cols, vals, matrix, n, n8); break;
      case 10: scatterBlockAvx2<10>(scale, x, cols, vals, matrix, n, n8); break;
      case 11: scatterBlockAvx2<11>(scale, x, cols, vals, matrix, n, n8); break;
      default: scatterBlockAvx2<12>(scale, x, cols, vals, matrix, n, n8); break;
    }
    k0 += block;
  }
  for (int i = n8; i < n; ++i) {
    for (int k = 0; k < count; ++k) matrix[static_cast<std::size_t>(columns[k]) * n + i] += scale * values[k] * x[i];
  }
}

__attribute__((target("avx2,fma"))) void projectReluAvx2(const float* base, const float* const* columns,
                                                         const float* coeffs, int k, float* out, int n) {
  const __m256 zero = _mm256_setzero_ps();
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    __m256 v = _mm256_loadu_ps(base + i);
    for (int c = 0; c < k; ++c) v = _mm256_fmadd_ps(_mm256_set1_ps(coeffs[c]), _mm256_loadu_ps(columns[c] + i), v);
    _mm256_storeu_ps(out + i, _mm256_max_ps(v, zero));
  }
  for (; i < n; ++i) {
    float v = base[i];
    for (int c = 0; c < k; ++c) v += coeffs[c] * columns[c][i];
    out[i] = std::max(v, 0.0f);
  }
}

__attribute__((target("avx2,fma"))) inline float horizontalSum(__m256 x) {
  __m128 s = _mm_add_ps(_mm256_castps256_ps128(x), _mm256_extractf128_ps(x, 1));
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  s = _mm_add_ss(s, _mm_movehdup_ps(s));
  return _mm_cvtss_f32(s);
}

// horizontalSum of x0 .. x7 at once, the same additions on the same pairs (so the same bits):
// per x, (x_i + x_i+4) for i < 4, then (. + . two apart), then the two left. The lanes hold
// x0, x1, x2, x3 | x4, x5, x6, x7 as they go: permute2f128 pairs x_i with x_i+4.
__attribute__((target("avx2,fma"))) inline __m256 sumHalves(__m256 a, __m256 b) {  // [a0+a4 .. a3+a7 | b0+b4 ..]
  return _mm256_add_ps(_mm256_permute2f128_ps(a, b, 0x20), _mm256_permute2f128_ps(a, b, 0x31));
}
__attribute__((target("avx2,fma"))) inline __m256 sumQuarters(__m256 u, __m256 v) {  // lane: [u0+u2, u1+u3, v0+v2, v1+v3]
  return _mm256_add_ps(_mm256_shuffle_ps(u, v, _MM_SHUFFLE(1, 0, 1, 0)), _mm256_shuffle_ps(u, v, _MM_SHUFFLE(3, 2, 3, 2)));
}
__attribute__((target("avx2,fma"))) inline __m256 horizontalSums8(const __m256* x) {
  const __m256 g0 = sumQuarters(sumHalves(x[0], x[4]), sumHalves(x[1], x[5]));  // lanes: x0, x1 | x4, x5
  const __m256 g1 = sumQuarters(sumHalves(x[2], x[6]), sumHalves(x[3], x[7]));  // lanes: x2, x3 | x6, x7
  return _mm256_hadd_ps(g0, g1);                                                 // x0, x1, x2, x3 | x4 .. x7
}

// The same for x0 .. x3.
__attribute__((target("avx2,fma"))) inline __m128 sumHalf(__m256 a) {
  return _mm_add_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1));
}
__attribute__((target("avx2,fma"))) inline __m128 sumQuarters(__m128 u, __m128 v) {
  return _mm_add_ps(_mm_shuffle_ps(u, v, _MM_SHUFFLE(1, 0, 1, 0)), _mm_shuffle_ps(u, v, _MM_SHUFFLE(3, 2, 3, 2)));
}
__attribute__((target("avx2,fma"))) inline __m128 horizontalSums4(const __m256* x) {
  return _mm_hadd_ps(sumQuarters(sumHalf(x[0]), sumHalf(x[1])), sumQuarters(sumHalf(x[2]), sumHalf(x[3])));
}

// out[k] = horizontalSum(x[k]) for k < N, eight or four at a time.
template <int N>
__attribute__((target("avx2,fma"))) inline void horizontalSumsAvx2(const __m256* x, float* out) {
  int k = 0;
  for (; k + 8 <= N; k += 8) _mm256_storeu_ps(out + k, horizontalSums8(x + k));
  for (; k + 4 <= N; k += 4) _mm_storeu_ps(out + k, horizontalSums4(x + k));
  for (; k < N; ++k) out[k] = horizontalSum(x[k]);
}

// sums[r] = w2_rows[(r0 + r) * n1 + .] . h1 for r < R, R accumulators kept in registers.
template <int R>
__attribute__((target("avx2,fma"))) void rowDotsAvx2(const float* w2_rows, int r0, const float* h1, int n1, float* sums) {
  __m256 acc[R];
  for (int r = 0; r < R; ++r) acc[r] = _mm256_setzero_ps();
  int i = 0;
  for (; i + 8 <= n1; i += 8) {
    const __m256 x = _mm256_loadu_ps(h1 + i);
    for (int r = 0; r < R; ++r) {
      acc[r] = _mm256_fmadd_ps(_mm256_loadu_ps(w2_rows + static_cast<long>(r0 + r) * n1 + i), x, acc[r]);
    }
  }
  for (int r = 0; r < R; ++r) {
    float s = horizontalSum(acc[r]);
    const float* row = w2_rows + static_cast<long>(r0 + r) * n1;
    for (int t = i; t < n1; ++t) s += row[t] * h1[t];
    sums[r] = s;
  }
}

__attribute__((target("avx2,fma"))) void rowDotsGroupAvx2(const float* w2_rows, int r0, int rows, const float* h1,
                                                          int n1, float* sums) {
  switch (rows) {
    case 1: return rowDotsAvx2<1>(w2_rows, r0, h1, n1, sums);
    case 2: return rowDotsAvx2<2>(w2_rows, r0, h1, n1, sums);
    case 3: return rowDotsAvx2<3>(w2_rows, r0, h1, n1, sums);
    case 4: return rowDotsAvx2<4>(w2_rows, r0, h1, n1, sums);
    case 5: return rowDotsAvx2<5>(w2_rows, r0, h1, n1, sums);
    case 6: return rowDotsAvx2<6>(w2_rows, r0, h1, n1, sums);
    case 7: return rowDotsAvx2<7>(w2_rows, r0, h1, n1, sums);
    case 8: return rowDotsAvx2<8>(w2_rows, r0, h1, n1, sums);
    case 9: return rowDotsAvx2<9>(w2_rows, r0, h1, n1, sums);
    case 10: return rowDotsAvx2<10>(w2_rows, r0, h1, n1, sums);
    case 11: return rowDotsAvx2<11>(w2_rows, r0, h1, n1, sums);
    default: return rowDotsAvx2<12>(w2_rows, r0, h1, n1, sums);
  }
}

__attribute__((target("avx2,fma"))) void denseReluAvx2(const float* w_rows, const float* bias, const float* x, int n_in,
                                                       int n_out, float* out) {
  constexpr int kMaxGroup = 12;  // accumulators in registers (16 ymm registers)
  for (int r0 = 0; r0 < n_out;) {
    const int left = n_out - r0;
    const int rows = left <= kMaxGroup ? left : 8;
    rowDotsGroupAvx2(w_rows, r0, rows, x, n_in, out + r0);
    for (int r = r0; r < r0 + rows; ++r) out[r] = std::max(bias[r] + out[r], 0.0f);
    r0 += rows;
  }
}

__attribute__((target("avx2,fma"))) float mlpQAvx2(const float* base, const float* const* columns, const float* coeffs,
                                                   int k, int n1, const float* w2_rows, const float* b2,
                                                   const float* w3, float b3, int n2, float* h1) {
  projectReluAvx2(base, columns, coeffs, k, h1, n1);
  constexpr int kMaxOutputs = 64;
  float h2[kMaxOutputs];
  float q = b3;
  for (int r0 = 0; r0 < n2; r0 += kMaxOutputs) {
    const int rows = std::min(kMaxOutputs, n2 - r0);
    denseReluAvx2(w2_rows + static_cast<long>(r0) * n1, b2 + r0, h1, n1, rows, h2);
    for (int r = 0; r < rows; ++r) q += w3[r0 + r] * h2[r];
  }
  return q;
}

// projectReluAvx2 for samples a and b at once (each column chunk loaded once, K coefficients
// broadcast once); per element the same operations in the same order as projectReluAvx2.
template <int K>
__attribute__((target("avx2,fma"))) void projectReluPairFixedAvx2(const float* base_a, const float* base_b,
                                                                  const float* const* columns, const float* coeffs_a,
                                                                  const float* coeffs_b, float* out_a, float* out_b,
                                                                  int n) {
  const __m256 zero = _mm256_setzero_ps();
  __m256 ca[K > 0 ? K : 1], cb[K > 0 ? K : 1];
  const float* col[K > 0 ? K : 1];
#pragma GCC unroll 8
  for (int c = 0; c < K; ++c) {
    ca[c] = _mm256_set1_ps(coeffs_a[c]);
    cb[c] = _mm256_set1_ps(coeffs_b[c]);
    col[c] = columns[c];
  }
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    __m256 va = _mm256_loadu_ps(base_a + i);
    __m256 vb = _mm256_loadu_ps(base_b + i);
#pragma GCC unroll 8
    for (int c = 0; c < K; ++c) {
      __m256 column = _mm256_loadu_ps(col[c] + i);
      __asm__("" : "+x"(column));  // one load for both (not folded into each multiply-add)
      va = _mm256_fmadd_ps(ca[c], column, va);
      vb = _mm256_fmadd_ps(cb[c], column, vb);
    }
    _mm256_storeu_ps(out_a + i, _mm256_max_ps(va, zero));
    _mm256_storeu_ps(out_b + i, _mm256_max_ps(vb, zero));
  }
  for (; i < n; ++i) {
    float va = base_a[i], vb = base_b[i];
    for (int c = 0; c < K; ++c) va += coeffs_a[c] * columns[c][i];
    for (int c = 0; c < K; ++c) vb += coeffs_b[c] * columns[c][i];
    out_a[i] = std::max(va, 0.0f);
    out_b[i] = std::max(vb, 0.0f);
  }
}

__attribute__((target("avx2,fma"))) void projectReluPairAvx2(const float* base_a, const float* base_b,
                                                             const float* const* columns, const float* coeffs_a,
                                                             const float* coeffs_b, int k, float* out_a, float* out_b,
                                                             int n) {
  switch (k) {  // the action blocks have 3 (phi_simple) or 6 (phi_complete, phi_stack) values
    case 0: return projectReluPairFixedAvx2<0>(base_a, base_b, columns, coeffs_a, coeffs_b, out_a, out_b, n);
    case 1: return projectReluPairFixedAvx2<1>(base_a, base_b, columns, coeffs_a, coeffs_b, out_a, out_b, n);
    case 2: return projectReluPairFixedAvx2<2>(base_a, base_b, columns, coeffs_a, coeffs_b, out_a, out_b, n);
    case 3: return projectReluPairFixedAvx2<3>(base_a, base_b, columns, coeffs_a, coeffs_b, out_a, out_b, n);
    case 4: return projectReluPairFixedAvx2<4>(base_a, base_b, columns, coeffs_a, coeffs_b, out_a, out_b, n);
    case 5: return projectReluPairFixedAvx2<5>(base_a, base_b, columns, coeffs_a, coeffs_b, out_a, out_b, n);
    case 6: return projectReluPairFixedAvx2<6>(base_a, base_b, columns, coeffs_a, coeffs_b, out_a, out_b, n);
    default: break;
  }
  const __m256 zero = _mm256_setzero_ps();
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    __m256 va = _mm256_loadu_ps(base_a + i);
    __m256 vb = _mm256_loadu_ps(base_b + i);
    for (int c = 0; c < k; ++c) {
      const __m256 column = _mm256_loadu_ps(columns[c] + i);
      va = _mm256_fmadd_ps(_mm256_set1_ps(coeffs_a[c]), column, va);
      vb = _mm256_fmadd_ps(_mm256_set1_ps(coeffs_b[c]), column, vb);
    }
    _mm256_storeu_ps(out_a + i, _mm256_max_ps(va, zero));
    _mm256_storeu_ps(out_b + i, _mm256_max_ps(vb, zero));
  }
  for (; i < n; ++i) {
    float va = base_a[i], vb = base_b[i];
    for (int c = 0; c < k; ++c) va += coeffs_a[c] * columns[c][i];
    for (int c = 0; c < k; ++c) vb += coeffs_b[c] * columns[c][i];
    out_a[i] = std::max(va, 0.0f);
    out_b[i] = std::max(vb, 0.0f);
  }
}

// rowDotsAvx2<R> for inputs a and b at once: each weight chunk loaded once for both (2 R
// accumulators); per sum the same operations in the same order as rowDotsAvx2.
template <int R>
__attribute__((target("avx2,fma"))) void rowDotsPairAvx2(const float* w_rows, int r0, const float* xa, const float* xb,
                                                         int n1, float* sums_a, float* sums_b) {
  // (Loops over r fully unrolled, so that the accumulators live in registers and nothing is
  // zeroed or spilled through memory.)
  __m256 acc[2 * R];  // a's R, then b's R
#pragma GCC unroll 16
  for (int r = 0; r < 2 * R; ++r) acc[r] = _mm256_setzero_ps();
  int i = 0;
  for (; i + 8 <= n1; i += 8) {
    const __m256 va = _mm256_loadu_ps(xa + i), vb = _mm256_loadu_ps(xb + i);
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      __m256 w = _mm256_loadu_ps(w_rows + static_cast<long>(r0 + r) * n1 + i);
      // In a register: else GCC folds the load into both multiply-adds (two loads, not one).
      __asm__("" : "+x"(w));
      acc[r] = _mm256_fmadd_ps(w, va, acc[r]);
      acc[R + r] = _mm256_fmadd_ps(w, vb, acc[R + r]);
    }
  }
  float sums[2 * R];
  horizontalSumsAvx2<2 * R>(acc, sums);
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r) {
    sums_a[r] = sums[r];
    sums_b[r] = sums[R + r];
  }
  if (i == n1) return;
  for (int r = 0; r < R; ++r) {
    const float* row = w_rows + static_cast<long>(r0 + r) * n1;
    float s = sums_a[r];
    for (int t = i; t < n1; ++t) s += row[t] * xa[t];
    sums_a[r] = s;
    float u = sums_b[r];
    for (int t = i; t < n1; ++t) u += row[t] * xb[t];
    sums_b[r] = u;
  }
}

__attribute__((target("avx2,fma"))) void rowDotsPairGroupAvx2(const float* w_rows, int r0, int rows, const float* xa,
                                                              const float* xb, int n1, float* sums_a, float* sums_b) {
  switch (rows) {
    case 1: return rowDotsPairAvx2<1>(w_rows, r0, xa, xb, n1, sums_a, sums_b);
    case 2: return rowDotsPairAvx2<2>(w_rows, r0, xa, xb, n1, sums_a, sums_b);
    case 3: return rowDotsPairAvx2<3>(w_rows, r0, xa, xb, n1, sums_a, sums_b);
    case 4: return rowDotsPairAvx2<4>(w_rows, r0, xa, xb, n1, sums_a, sums_b);
    case 5: return rowDotsPairAvx2<5>(w_rows, r0, xa, xb, n1, sums_a, sums_b);
    default: return rowDotsPairAvx2<6>(w_rows, r0, xa, xb, n1, sums_a, sums_b);
  }
}

// denseReluAvx2 for inputs a and b: rows in groups of at most 6 (2 x 6 accumulators, the two
// inputs and a weight chunk in the 16 ymm registers), as evenly sized as possible.
__attribute__((target("avx2,fma"))) void denseReluPairAvx2(const float* w_rows, const float* bias, const float* xa,
                                                           const float* xb, int n_in, int n_out, float* out_a,
                                                           float* out_b) {
  constexpr int kMaxGroup = 6;
  const int groups = (n_out + kMaxGroup - 1) / kMaxGroup;
  for (int g = 0, r0 = 0; g < groups; ++g) {
    const int rows = (n_out - r0) / (groups - g);  // the remaining rows spread over the remaining groups
    rowDotsPairGroupAvx2(w_rows, r0, rows, xa, xb, n_in, out_a + r0, out_b + r0);
    r0 += rows;
  }
  for (int r = 0; r < n_out; ++r) out_a[r] = std::max(bias[r] + out_a[r], 0.0f);
  for (int r = 0; r < n_out; ++r) out_b[r] = std::max(bias[r] + out_b[r], 0.0f);
}

__attribute__((target("avx2,fma"))) void projectReluBatchAvx2(const float* const* bases, const float* const* columns,
                                                              const float* coeffs, int k, int count, float* out,
                                                              long out_stride, int n) {
  int j = 0;
  for (; j + 2 <= count; j += 2) {
    projectReluPairAvx2(bases[j], bases[j + 1], columns, coeffs + static_cast<long>(j) * k,
                        coeffs + static_cast<long>(j + 1) * k, k, out + j * out_stride, out + (j + 1) * out_stride, n);
  }
  if (j < count) projectReluAvx2(bases[j], columns, coeffs + static_cast<long>(j) * k, k, out + j * out_stride, n);
}

__attribute__((target("avx2,fma"))) void denseReluBatchAvx2(const float* w_rows, const float* bias, const float* x,
                                                            long x_stride, int n_in, int n_out, int count, float* out,
                                                            long out_stride) {
  int j = 0;
  for (; j + 2 <= count; j += 2) {
    denseReluPairAvx2(w_rows, bias, x + j * x_stride, x + (j + 1) * x_stride, n_in, n_out, out + j * out_stride,
                      out + (j + 1) * out_stride);
  }
  if (j < count) denseReluAvx2(w_rows, bias, x + j * x_stride, n_in, n_out, out + j * out_stride);
}

__attribute__((target("avx2,fma"))) void mlpQBatchAvx2(const float* const* bases, const float* const* columns,
                                                       const float* coeffs, int k, int count, int n1,
                                                       const float* w2_rows, const float* b2, const float* w3, float b3,
                                                       int n2, float* h1, float* q) {
  constexpr int kMaxOutputs = 64;  // as mlpQAvx2: the head adds w3[r] h2[r] in the order r = 0, 1, ...
  float h2a[kMaxOutputs], h2b[kMaxOutputs];
  float* h1a = h1;
  float* h1b = h1 + n1;
  int j = 0;
  for (; j + 2 <= count; j += 2) {
    projectReluPairAvx2(bases[j], bases[j + 1], columns, coeffs + static_cast<long>(j) * k,
                        coeffs + static_cast<long>(j + 1) * k, k, h1a, h1b, n1);
    float qa = b3, qb = b3;
    for (int r0 = 0; r0 < n2; r0 += kMaxOutputs) {
      const int rows = std::min(kMaxOutputs, n2 - r0);
      denseReluPairAvx2(w2_rows + static_cast<long>(r0) * n1, b2 + r0, h1a, h1b, n1, rows, h2a, h2b);
      for (int r = 0; r < rows; ++r) qa += w3[r0 + r] * h2a[r];
      for (int r = 0; r < rows; ++r) qb += w3[r0 + r] * h2b[r];
    }
    q[j] = qa;
    q[j + 1] = qb;
  }
  if (j < count) {
    q[j] = mlpQAvx2(bases[j], columns, coeffs + static_cast<long>(j) * k, k, n1, w2_rows, b2, w3, b3, n2, h1a);
  }
}

__attribute__((target("avx2,fma"))) void adamStepAvx2(float* p, float* m, float* v, const float* g, int n, float beta1,
                                                      float beta2, float step_size, float eps_hat) {
  const __m256 b1 = _mm256_set1_ps(beta1), c1 = _mm256_set1_ps(1.0f - beta1);
  const __m256 b2 = _mm256_set1_ps(beta2), c2 = _mm256_set1_ps(1.0f - beta2);
  const __m256 lr = _mm256_set1_ps(step_size), eps = _mm256_set1_ps(eps_hat);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 gi = g ? _mm256_loadu_ps(g + i) : _mm256_setzero_ps();
    // Explicit fused multiply-adds, as the portable loop (std::fma): both give the same bits.
    const __m256 mi = _mm256_fmadd_ps(c1, gi, _mm256_mul_ps(b1, _mm256_loadu_ps(m + i)));
    const __m256 vi = _mm256_fmadd_ps(_mm256_mul_ps(c2, gi), gi, _mm256_mul_ps(b2, _mm256_loadu_ps(v + i)));
    _mm256_storeu_ps(m + i, mi);
    _mm256_storeu_ps(v + i, vi);
    const __m256 step = _mm256_div_ps(_mm256_mul_ps(lr, mi), _mm256_add_ps(_mm256_sqrt_ps(vi), eps));
    _mm256_storeu_ps(p + i, _mm256_sub_ps(_mm256_loadu_ps(p + i), step));
  }
  adamStepPortable(p + i, m + i, v + i, g ? g + i : nullptr, n - i, beta1, beta2, step_size, eps_hat);
}

bool detectAvx2() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }
#else
bool detectAvx2() { return false; }
#endif

const bool kAvx2 = detectAvx2();

}  // namespace

bool usingAvx2() { return kAvx2; }

float mlpQ(const float* base, const float* const* columns, const float* coeffs, int k, int n1, const float* w2_rows,
           const float* b2, const float* w3, float b3, int n2, float* h1_scratch) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return mlpQAvx2(base, columns, coeffs, k, n1, w2_rows, b2, w3, b3, n2, h1_scratch);
#endif
  return mlpQPortable(base, columns, coeffs, k, n1, w2_rows, b2, w3, b3, n2, h1_scratch);
}

void projectReluBatch(const float* const* bases, const float* const* columns, const float* coeffs, int k, int count,
                      float* out, long out_stride, int n) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return projectReluBatchAvx2(bases, columns, coeffs, k, count, out, out_stride, n);
#endif
  projectReluBatchPortable(bases, columns, coeffs, k, count, out, out_stride, n);
}

void denseReluBatch(const float* w_rows, const float* bias, const float* x, long x_stride, int n_in, int n_out, int count,
                    float* out, long out_stride) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return denseReluBatchAvx2(w_rows, bias, x, x_stride, n_in, n_out, count, out, out_stride);
#endif
  denseReluBatchPortable(w_rows, bias, x, x_stride, n_in, n_out, count, out, out_stride);
}

void mlpQBatch(const float* const* bases, const float* const* columns, const float* coeffs, int k, int count, int n1,
               const float* w2_rows, const float* b2, const float* w3, float b3, int n2, float* h1_scratch, float* q) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return mlpQBatchAvx2(bases, columns, coeffs, k, count, n1, w2_rows, b2, w3, b3, n2, h1_scratch, q);
#endif
  mlpQBatchPortable(bases, columns, coeffs, k, count, n1, w2_rows, b2, w3, b3, n2, h1_scratch, q);
}

void gatherAxpy(const float* matrix, const int* columns, const float* values, int count, float* y, int n) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return gatherAxpyAvx2(matrix, columns, values, count, y, n);
#endif
  gatherAxpyPortable(matrix, columns, values, count, y, n);
}

void scatterAxpy(float scale, const float* x, const int* columns, const float* values, int count, float* matrix, int n) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return scatterAxpyAvx2(scale, x, columns, values, count, matrix, n);
#endif
  scatterAxpyPortable(scale, x, columns, values, count, matrix, n);
}

void denseRelu(const float* w_rows, const float* bias, const float* x, int n_in, int n_out, float* out) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return denseReluAvx2(w_rows, bias, x, n_in, n_out, out);
#endif
  denseReluPortable(w_rows, bias, x, n_in, n_out, out);
}

void adamStep(float* p, float* m, float* v, const float* g, int n, float beta1, float beta2, float step_size,
              float eps_hat) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return adamStepAvx2(p, m, v, g, n, beta1, beta2, step_size, eps_hat);
#endif
  adamStepPortable(p, m, v, g, n, beta1, beta2, step_size, eps_hat);
}

void prefetchColumns(const float* matrix, const int* columns, int count, int n) {
  for (int k = 0; k < count; ++k) {
    const char* begin = reinterpret_cast<const char*>(matrix + static_cast<std::size_t>(columns[k]) * n);
    const char* end = begin + sizeof(float) * static_cast<std::size_t>(n);
    // Every 64-byte line the column touches (its start need not be line-aligned).
    for (const char* p = begin; p < end; p += 64) __builtin_prefetch(p);
    __builtin_prefetch(end - 1);
  }
}

void axpy(float a, const float* x, float* y, int n) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return axpyAvx2(a, x, y, n);
#endif
  axpyPortable(a, x, y, n);
}

void projectRelu(const float* base, const float* const* columns, const float* coeffs, int k, float* out, int n) {
#ifdef DEEPBIN_HAVE_AVX2_PATH
  if (kAvx2) return projectReluAvx2(base, columns, coeffs, k, out, n);
#endif
  projectReluPortable(base, columns, coeffs, k, out, n);
}

}  // namespace deepbin::kernels
