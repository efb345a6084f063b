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

__attribute__((target("avx2,fma"))) void gatherAxpyAvx2(const float* matrix, const int* columns, const float* values,
                                                        int count, float* y, int n) {
  // Four columns per pass over y: y is loaded and stored once per four columns.
  int k = 0;
  for (; k + 4 <= count; k += 4) {
    const float* c0 = matrix + static_cast<std::size_t>(columns[k]) * n;
    const float* c1 = matrix + static_cast<std::size_t>(columns[k + 1]) * n;
    const float* c2 = matrix + static_cast<std::size_t>(columns[k + 2]) * n;
    const float* c3 = matrix + static_cast<std::size_t>(columns[k + 3]) * n;
    const __m256 v0 = _mm256_set1_ps(values[k]), v1 = _mm256_set1_ps(values[k + 1]);
    const __m256 v2 = _mm256_set1_ps(values[k + 2]), v3 = _mm256_set1_ps(values[k + 3]);
    int i = 0;
    for (; i + 8 <= n; i += 8) {
      __m256 acc = _mm256_loadu_ps(y + i);
      acc = _mm256_fmadd_ps(v0, _mm256_loadu_ps(c0 + i), acc);
      acc = _mm256_fmadd_ps(v1, _mm256_loadu_ps(c1 + i), acc);
      acc = _mm256_fmadd_ps(v2, _mm256_loadu_ps(c2 + i), acc);
      acc = _mm256_fmadd_ps(v3, _mm256_loadu_ps(c3 + i), acc);
      _mm256_storeu_ps(y + i, acc);
    }
    for (; i < n; ++i) y[i] += values[k] * c0[i] + values[k + 1] * c1[i] + values[k + 2] * c2[i] + values[k + 3] * c3[i];
  }
  for (; k < count; ++k) axpyAvx2(values[k], matrix + static_cast<std::size_t>(columns[k]) * n, y, n);
}

__attribute__((target("avx2,fma"))) void scatterAxpyAvx2(float scale, const float* x, const int* columns,
                                                         const float* values, int count, float* matrix, int n) {
  // x is loaded once per chunk for all columns (columns may repeat: updates stay in order).
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 xi = _mm256_loadu_ps(x + i);
    for (int k = 0; k < count; ++k) {
      float* c = matrix + static_cast<std::size_t>(columns[k]) * n + i;
      _mm256_storeu_ps(c, _mm256_fmadd_ps(_mm256_set1_ps(scale * values[k]), xi, _mm256_loadu_ps(c)));
    }
  }
  for (; i < n; ++i) {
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
