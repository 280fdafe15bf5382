// Operations on the control lattices of the multilevel B-spline (their
// interface: multilevel_bspline_lattice.h).
#include "multilevel_bspline_lattice.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "simd.h"
#include "small_solve.h"

namespace motionrecon::internal {

MR_VECTOR_CLONES void BandCholeskySolve(const std::vector<double>& band, int m, double* b, int channels,
                                        int channel) {
  // L L^T with L(j, j - d) stored at band[j * 4 + d] (d = 0 diagonal).
  std::vector<double> l(static_cast<size_t>(m) * 4, 0.0);
  for (int j = 0; j < m; ++j) {
    for (int d = 3; d >= 1; --d) {  // L(j, j-d)
      const int i = j - d;
      if (i < 0) continue;
      double s = band[i * 4 + d];         // A(i, j) = A(j, i)
      for (int e = 1; e + d <= 3; ++e) {  // sum_k L(j,k) L(i,k), k = i - e
        const int k = i - e;
        if (k < 0) break;
        s -= l[j * 4 + d + e] * l[i * 4 + e];
      }
      l[j * 4 + d] = s / l[i * 4];
    }
    double s = band[j * 4];
    for (int d = 1; d <= 3 && j - d >= 0; ++d) s -= l[j * 4 + d] * l[j * 4 + d];
    l[j * 4] = std::sqrt(std::max(s, 1e-300));
  }
  std::vector<double> inv(m);
  for (int j = 0; j < m; ++j) inv[j] = 1.0 / l[j * 4];
  // Channels innermost: their substitutions are independent, so they run
  // side by side instead of waiting on one long dependency chain.
  const int c0 = channel >= 0 ? channel : 0, c1 = channel >= 0 ? channel + 1 : channels;
  for (int j = 0; j < m; ++j) {  // forward: L y = b
    double* bj = b + static_cast<size_t>(j) * channels;
    for (int d = 1; d <= 3 && j - d >= 0; ++d) {
      const double ljd = l[j * 4 + d];
      const double* bk = b + static_cast<size_t>(j - d) * channels;
      for (int c = c0; c < c1; ++c) bj[c] -= ljd * bk[c];
    }
    for (int c = c0; c < c1; ++c) bj[c] *= inv[j];
  }
  for (int j = m - 1; j >= 0; --j) {  // backward: L^T x = y
    double* bj = b + static_cast<size_t>(j) * channels;
    for (int d = 1; d <= 3 && j + d < m; ++d) {
      const double ljd = l[(j + d) * 4 + d];
      const double* bk = b + static_cast<size_t>(j + d) * channels;
      for (int c = c0; c < c1; ++c) bj[c] -= ljd * bk[c];
    }
    for (int c = c0; c < c1; ++c) bj[c] *= inv[j];
  }
}

MR_VECTOR_CLONES std::vector<double> PolynomialTarget(const std::vector<double>& times,
                                                      const std::vector<double>& weights,
                                                      const std::vector<double>& values,
                                                      const std::vector<char>& present, bool per_channel,
                                                      int channels, double start, double length, double h,
                                                      int n) {
  std::vector<double> out(static_cast<size_t>(n + 3) * channels, 0.0);
  const double scale = length > 0.0 ? length : 1.0;
  // Normal equations in s = (t - start) / length, monomials 1, s, s^2, s^3:
  // one Gram matrix for all channels unless some values are missing.
  std::vector<double> rhs(4 * static_cast<size_t>(channels), 0.0);
  auto solve = [&](int c0, int c1, double g_in[4][4], int distinct) {
    const int degree = std::min(3, distinct - 1);
    if (degree < 0) return;
    const int d1 = degree + 1;
    for (int c = c0; c < c1; ++c) {
      double g[4][4], r[4], coef[4] = {0.0, 0.0, 0.0, 0.0};
      for (int a = 0; a < 4; ++a) {
        r[a] = rhs[a * channels + c];
        for (int b2 = 0; b2 < 4; ++b2) g[a][b2] = g_in[a][b2];
      }
      internal::SolveSmall(g, r, d1, coef);
      for (int i = 0; i < n + 3; ++i) {
        const double x = (i - 1) * h / scale;
        const double p = coef[0] + x * (coef[1] + x * (coef[2] + x * coef[3]));
        const double p2 = (2.0 * coef[2] + 6.0 * coef[3] * x) / (scale * scale);
        out[static_cast<size_t>(i) * channels + c] = p - h * h * p2 / 6.0;
      }
    }
  };
  auto accumulate = [&](int channel, double g[4][4], int* distinct) {
    double last = NAN;
    for (size_t k = 0; k < times.size(); ++k) {
      if (channel >= 0 && !present[k * channels + channel]) continue;
      if (weights[k] <= 0.0) continue;
      if (!(times[k] == last)) ++*distinct, last = times[k];
      const double x = (times[k] - start) / scale;
      const double p[4] = {1.0, x, x * x, x * x * x};
      for (int a = 0; a < 4; ++a) {
        for (int b2 = 0; b2 < 4; ++b2) g[a][b2] += weights[k] * p[a] * p[b2];
        const double wp = weights[k] * p[a];
        const double* z = &values[k * channels];
        if (channel >= 0) {
          rhs[a * channels + channel] += wp * z[channel];
        } else {
          for (int c = 0; c < channels; ++c) rhs[a * channels + c] += wp * z[c];
        }
      }
    }
  };
  if (!per_channel) {
    double g[4][4] = {};
    int distinct = 0;
    accumulate(-1, g, &distinct);
    solve(0, channels, g, distinct);
  } else {
    for (int c = 0; c < channels; ++c) {
      double g[4][4] = {};
      int distinct = 0;
      accumulate(c, g, &distinct);
      solve(c, c + 1, g, distinct);
    }
  }
  return out;
}

MR_VECTOR_CLONES void AccumulateRhs(const std::vector<double>& times, const std::vector<double>& weights,
                                    const double* z, int channels, double start, double h, int n,
                                    double* out) {
  for (size_t k = 0; k < times.size(); ++k) {
    double u, b[4];
    const int i = Locate(times[k], start, h, n, &u);
    Basis(u, b);
    const double* zk = z + k * channels;
    for (int a = 0; a < 4; ++a) {
      const double wb = weights[k] * b[a];
      double* row = out + static_cast<size_t>(i + a) * channels;
      for (int c = 0; c < channels; ++c) row[c] += wb * zk[c];
    }
  }
}

MR_VECTOR_CLONES void SubtractLevel(const std::vector<double>& lattice, int channels, double start, double h,
                                    int n, const std::vector<double>& times, const std::vector<char>& present,
                                    bool per_channel, std::vector<double>* residual) {
  std::vector<double> v(channels);
  for (size_t k = 0; k < times.size(); ++k) {
    double u, b[4];
    const int i = Locate(times[k], start, h, n, &u);
    Basis(u, b);
    const double* rows = &lattice[static_cast<size_t>(i) * channels];
    double* r = &(*residual)[k * channels];
    for (int c = 0; c < channels; ++c) {
      const double f = b[0] * rows[c] + b[1] * rows[channels + c] + b[2] * rows[2 * channels + c] +
                       b[3] * rows[3 * channels + c];
      r[c] = (per_channel && !present[k * channels + c]) ? 0.0 : r[c] - f;
    }
  }
}

MR_VECTOR_CLONES std::vector<double> RefineTranspose(const std::vector<double>& fine, int n, int channels) {
  std::vector<double> coarse(static_cast<size_t>(n + 3) * channels, 0.0);
  auto add = [&](int i, int f, double w) {
    double* out = &coarse[static_cast<size_t>(i) * channels];
    const double* in = &fine[static_cast<size_t>(f) * channels];
    for (int c = 0; c < channels; ++c) out[c] += w * in[c];
  };
  for (int i = 0; i <= n + 1; ++i) add(i, 2 * i, 0.5), add(i + 1, 2 * i, 0.5);
  for (int i = 1; i <= n + 1; ++i)
    add(i - 1, 2 * i - 1, 0.125), add(i, 2 * i - 1, 0.75), add(i + 1, 2 * i - 1, 0.125);
  return coarse;
}

// Coarse control point i enters fine points 2i - 3 .. 2i + 1 with weights 1/8, 1/2, 3/4,
// 1/2, 1/8 (RefineInto).
std::vector<double> CoarsenBand(const std::vector<double>& fine, int n) {
  const int mf = 2 * n + 3, mc = n + 3;
  constexpr double kS[5] = {0.125, 0.5, 0.75, 0.5, 0.125};
  auto a = [&](int p, int q) {
    if (p > q) std::swap(p, q);
    return q - p > 3 ? 0.0 : fine[static_cast<size_t>(p) * 4 + (q - p)];
  };
  std::vector<double> coarse(static_cast<size_t>(mc) * 4, 0.0);
  for (int i = 0; i < mc; ++i) {
    for (int d = 0; d <= 3 && i + d < mc; ++d) {
      const int j = i + d;
      double sum = 0.0;
      for (int u = 0; u < 5; ++u) {
        const int p = 2 * i - 3 + u;
        if (p < 0 || p >= mf) continue;
        for (int v = 0; v < 5; ++v) {
          const int q = 2 * j - 3 + v;
          if (q < 0 || q >= mf || std::abs(p - q) > 3) continue;
          sum += kS[u] * a(p, q) * kS[v];
        }
      }
      coarse[static_cast<size_t>(i) * 4 + d] = sum;
    }
  }
  return coarse;
}

// Rows outermost, channels innermost (contiguous: the channel loops vectorise).
MR_VECTOR_CLONES void RefineInto(const std::vector<double>& coarse, int n, int channels,
                                 std::vector<double>* out) {
  std::vector<double>& fine = *out;
  fine.resize(static_cast<size_t>(2 * n + 3) * channels);
  const size_t C = channels;
  for (int i = 0; i <= n + 1; ++i) {
    const double* a = &coarse[i * C];
    const double* b = a + C;
    double* even = &fine[2 * i * C];
    for (size_t c = 0; c < C; ++c) even[c] = 0.5 * (a[c] + b[c]);
    if (i == 0) continue;
    const double* z = a - C;
    double* odd = even - C;
    for (size_t c = 0; c < C; ++c) odd[c] = (z[c] + 6.0 * a[c] + b[c]) * 0.125;
  }
}

MR_VECTOR_CLONES void Axpy(double alpha, const double* x, size_t n, double* y) {
  for (size_t j = 0; j < n; ++j) y[j] += alpha * x[j];
}

}  // namespace motionrecon::internal
