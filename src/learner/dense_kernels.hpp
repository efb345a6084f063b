// Small float kernels of the Q model (axpy, fused projection + ReLU, fused MLP head, Adam step),
// with an AVX2/FMA path chosen at run time and a portable fallback. Raw pointers only.
#pragma once

namespace deepbin::kernels {

/// y[i] += a * x[i] for i < n.
void axpy(float a, const float* x, float* y, int n);
/// y += sum_k values[k] * matrix column columns[k] (column-major, n rows) for k < count.
void gatherAxpy(const float* matrix, const int* columns, const float* values, int count, float* y, int n);
/// Hints the CPU to fetch matrix columns columns[k] (column-major, n rows) for k < count.
void prefetchColumns(const float* matrix, const int* columns, int count, int n);
/// matrix column columns[k] += scale * values[k] * x for k < count (in order; repeats allowed).
void scatterAxpy(float scale, const float* x, const int* columns, const float* values, int count, float* matrix, int n);
/// out[i] = max(0, base[i] + sum_c coeffs[c] * columns[c][i]) for i < n, c < k.
void projectRelu(const float* base, const float* const* columns, const float* coeffs, int k, float* out, int n);
/// Rest of an MLP 200-10-1 forward for one sample, without keeping activations:
///   h1[i] = max(0, base[i] + sum_c coeffs[c] * columns[c][i])            (i < n1, into h1_scratch)
///   returns b3 + sum_r w3[r] * max(0, b2[r] + sum_i w2_rows[r * n1 + i] * h1[i])   (r < n2)
/// w2_rows is the second-layer matrix row-major (n2 x n1); h1_scratch holds n1 floats.
float mlpQ(const float* base, const float* const* columns, const float* coeffs, int k, int n1, const float* w2_rows,
           const float* b2, const float* w3, float b3, int n2, float* h1_scratch);
/// out[r] = max(0, bias[r] + sum_i w_rows[r * n_in + i] * x[i]) for r < n_out (w_rows row-major).
void denseRelu(const float* w_rows, const float* bias, const float* x, int n_in, int n_out, float* out);
/// One Adam step over n parameters, in one pass (g == nullptr: zero gradient):
///   m = beta1 m + (1 - beta1) g;  v = beta2 v + (1 - beta2) g^2;  p -= step_size m / (sqrt(v) + eps_hat)
/// with the multiply-adds fused on both paths, so a call on a sub-range gives the same bits as
/// the elements get in a call on the whole range.
void adamStep(float* p, float* m, float* v, const float* g, int n, float beta1, float beta2, float step_size,
              float eps_hat);

// Batched forms: the same bits as one call per sample, with the samples taken two at a time
// so that every weight loaded serves both (the single-sample kernels are load-bound).
/// projectRelu for `count` samples: out + j * out_stride gets projectRelu(bases[j], columns,
/// coeffs + j * k, k, ., n).
void projectReluBatch(const float* const* bases, const float* const* columns, const float* coeffs, int k, int count,
                      float* out, long out_stride, int n);
/// denseRelu for `count` inputs: out + j * out_stride gets denseRelu(w_rows, bias, x + j * x_stride, n_in, n_out, .).
void denseReluBatch(const float* w_rows, const float* bias, const float* x, long x_stride, int n_in, int n_out, int count,
                    float* out, long out_stride);
/// mlpQ for `count` samples: q[j] = mlpQ(bases[j], columns, coeffs + j * k, k, n1, w2_rows, b2, w3, b3, n2, .);
/// h1_scratch holds 2 * n1 floats.
void mlpQBatch(const float* const* bases, const float* const* columns, const float* coeffs, int k, int count, int n1,
               const float* w2_rows, const float* b2, const float* w3, float b3, int n2, float* h1_scratch, float* q);
/// True when the AVX2/FMA path is used on this CPU.
bool usingAvx2();

}  // namespace deepbin::kernels
