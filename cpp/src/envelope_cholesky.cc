#include "envelope_cholesky.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "simd.h"

namespace motionrecon::internal {

void FindEnvelope(const double* a, int n, int* env) {
  for (int i = 0; i < n; ++i) {
    const double* ai = a + static_cast<size_t>(i) * n;
    int j = 0;
    while (j < i && ai[j] == 0.0) ++j;
    env[i] = j;
  }
}

// Row by row, the Cholesky-Crout order: each entry is one dot product of two
// row prefixes inside both rows' envelopes.
bool EnvelopeCholesky(double* a, int n, const int* env) { return PartialEnvelopeCholesky(a, n, n, env); }

MR_VECTOR_CLONES bool PartialEnvelopeCholesky(double* a, int n, int k, const int* env) {
  for (int i = 0; i < n; ++i) {
    double* li = a + static_cast<size_t>(i) * n;
    const int fi = env[i];
    const int factored = std::min(i, k);  // the columns of row i that become L (or W^T)
    for (int j = fi; j < factored; ++j) {
      const double* lj = a + static_cast<size_t>(j) * n;
      const int k0 = std::max(fi, env[j]);
      li[j] = (li[j] - SimdDot(li + k0, lj + k0, j - k0)) / lj[j];
    }
    if (i < k) {
      const double d = li[i] - SimdDot(li + fi, li + fi, i - fi);
      if (!(d > 0.0) || !std::isfinite(d)) return false;
      li[i] = std::sqrt(d);
      continue;
    }
    // The trailing block: A22 - W^T W, over the factored columns both rows reach.
    for (int j = std::max(fi, k); j <= i; ++j) {
      const double* lj = a + static_cast<size_t>(j) * n;
      const int k0 = std::max(fi, env[j]);
      if (k0 < k) li[j] -= SimdDot(li + k0, lj + k0, k - k0);
    }
  }
  return true;
}

MR_VECTOR_CLONES void EnvelopeForward(const double* l, int stride, int k, const int* env, double* b) {
  for (int i = 0; i < k; ++i) {
    const double* li = l + static_cast<size_t>(i) * stride;
    b[i] = (b[i] - SimdDot(li + env[i], b + env[i], i - env[i])) / li[i];
  }
}

MR_VECTOR_CLONES void EnvelopeBackward(const double* l, int stride, int k, const int* env, double* b) {
  for (int i = k - 1; i >= 0; --i) {
    const double* li = l + static_cast<size_t>(i) * stride;
    b[i] /= li[i];
    const double xi = b[i];
    for (int j = env[i]; j < i; ++j) b[j] -= li[j] * xi;
  }
}

MR_VECTOR_CLONES void EnvelopeSymmetricProduct(const double* a, int n, const int* env, const double* x,
                                               double* y) {
  std::fill(y, y + n, 0.0);
  for (int i = 0; i < n; ++i) {
    const double* ai = a + static_cast<size_t>(i) * n;
    const int fi = env[i];
    const double xi = x[i];
    y[i] += SimdDot(ai + fi, x + fi, i - fi) + ai[i] * xi;
    for (int j = fi; j < i; ++j) y[j] += ai[j] * xi;
  }
}

double EnvelopeRowDot(const double* l, int stride, int i, int k, const int* env, const double* b) {
  const int first = std::min(env[i], k);
  return SimdDot(l + static_cast<size_t>(i) * stride + first, b + first, k - first);
}

void EnvelopeRowAxpy(const double* l, int stride, int i, int k, const int* env, double s, double* b) {
  const double* li = l + static_cast<size_t>(i) * stride;
  for (int j = std::min(env[i], k); j < k; ++j) b[j] -= s * li[j];
}

}  // namespace motionrecon::internal
