#include "motionrecon/multilevel_bspline.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "motionrecon/status.h"
#include "simd.h"
#include "small_solve.h"

namespace motionrecon {
namespace {

// Values, times, spacings and domains beyond this make the least-squares sums overflow to NaN.
constexpr double kMaxMagnitude = 1e15;

// The channel loops below vectorise; MR_VECTOR_CLONES (simd.h) compiles them
// for AVX2 + FMA as well as the baseline.

// Uniform cubic B-spline basis at u in [0, 1] and its derivatives in u.
inline void Basis(double u, double b[4]) {
  constexpr double k6 = 1.0 / 6.0;
  const double v = 1.0 - u, u2 = u * u, u3 = u2 * u;
  b[0] = v * v * v * k6;
  b[1] = (3.0 * u3 - 6.0 * u2 + 4.0) * k6;
  b[2] = (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) * k6;
  b[3] = u3 * k6;
}
inline void Basis1(double u, double b[4]) {
  const double v = 1.0 - u;
  b[0] = -0.5 * v * v;
  b[1] = 1.5 * u * u - 2.0 * u;
  b[2] = -1.5 * u * u + u + 0.5;
  b[3] = 0.5 * u * u;
}
inline void Basis2(double u, double b[4]) {
  b[0] = 1.0 - u;
  b[1] = 3.0 * u - 2.0;
  b[2] = -3.0 * u + 1.0;
  b[3] = u;
}

// Interval index and local parameter of time t on a lattice of n intervals.
inline int Locate(double t, double start, double h, int n, double* u) {
  const double s = (t - start) / h;
  const double f = std::floor(s);
  // Clamped as a double: a time far outside (or a NaN) must not reach the int conversion.
  const int i = f >= n - 1 ? n - 1 : (f >= 0.0 ? static_cast<int>(f) : 0);
  *u = s - i;
  return i;
}

// Solves the symmetric positive definite banded system A x = b in place
// (A: m rows, band[j * 4 + d] = A(j, j + d), d = 0..3; b: m x C row-major,
// column `channel` only when channel >= 0, all columns otherwise).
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

// The ridge: each level's fit is pulled towards what the coarser levels
// give (the coarsest towards the best cubic polynomial) with this weight
// relative to the normal matrix' mean diagonal. It keeps control points that
// samples barely reach (gap edges, levels finer than the samples) at the
// coarse solution instead of letting them overshoot, and costs a well
// sampled level only this fraction of its detail.
constexpr double kRidge = 1e-2;

// Adds the ridge lambda to a band matrix; returns lambda.
double AddRidge(std::vector<double>* band, int m) {
  double mean = 0.0;
  for (int j = 0; j < m; ++j) mean += (*band)[j * 4];
  mean /= m;
  const double ridge = kRidge * (mean > 0.0 ? mean : 1.0);
  for (int j = 0; j < m; ++j) (*band)[j * 4] += ridge;
  return ridge;
}

// Control points (n + 3 x C) of each channel's weighted least-squares
// polynomial of degree <= 3 (lower when there are fewer distinct times) on
// a lattice of n intervals: for a cubic p on uniform knots,
// c_i = p(tau_i) - h^2 p''(tau_i) / 6 at the control point's knot tau_i.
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

// Normal matrix B^T W B of a lattice of n intervals (band[j * 4 + d] =
// A(j, j + d)); with `channel` >= 0 only the samples present in that channel.
std::vector<double> NormalBand(const std::vector<double>& times, const std::vector<double>& weights,
                               double start, double h, int n, const std::vector<char>* present = nullptr,
                               int channels = 0, int channel = -1) {
  std::vector<double> band(static_cast<size_t>(n + 3) * 4, 0.0);
  for (size_t k = 0; k < times.size(); ++k) {
    if (channel >= 0 && !(*present)[k * channels + channel]) continue;
    double u, b[4];
    const int i = Locate(times[k], start, h, n, &u);
    Basis(u, b);
    for (int a = 0; a < 4; ++a) {
      for (int d = 0; a + d < 4; ++d) band[(i + a) * 4 + d] += weights[k] * b[a] * b[a + d];
    }
  }
  return band;
}

// out (n + 3 x C, zeroed by the caller) += B^T W z for the samples z (K x C;
// missing values set to 0 add nothing).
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

// One level's lattice (n + 3 control points) fitted to `residual`.
// `target` (m x C, or nullptr = 0) is what the ridge pulls towards.
MR_VECTOR_CLONES std::vector<double> FitLevel(
    const std::vector<double>& times, const std::vector<double>& residual, const std::vector<double>& weights,
    const std::vector<char>& present, int channels, bool per_channel, double start, double h, int n,
    MultilevelBSpline::Method method, const std::vector<double>* target) {
  const int m = n + 3;
  const size_t k_count = times.size();
  std::vector<double> phi(static_cast<size_t>(m) * channels, 0.0);
  if (method == MultilevelBSpline::Method::kBsplineApproximation) {
    std::vector<double> den(phi.size(), 0.0);
    for (size_t k = 0; k < k_count; ++k) {
      double u, b[4];
      const int i = Locate(times[k], start, h, n, &u);
      Basis(u, b);
      const double s = b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3];
      for (int c = 0; c < channels; ++c) {
        if (!present[k * channels + c]) continue;
        const double z = residual[k * channels + c];
        for (int a = 0; a < 4; ++a) {
          const double w2 = weights[k] * b[a] * b[a];
          phi[(i + a) * channels + c] += w2 * b[a] * z / s;
          den[(i + a) * channels + c] += w2;
        }
      }
    }
    for (size_t j = 0; j < phi.size(); ++j) phi[j] = den[j] > 0.0 ? phi[j] / den[j] : 0.0;
    return phi;
  }
  // Weighted least squares with the ridge: normal equations, banded.
  auto assemble = [&](int channel, std::vector<double>* band) -> double {
    *band = NormalBand(times, weights, start, h, n, &present, channels, channel);
    return AddRidge(band, m);
  };
  auto pull = [&](double lambda, int channel) {  // rhs += lambda * target
    if (!target) return;
    for (int j = 0; j < m; ++j) {
      for (int c = channel >= 0 ? channel : 0; c < (channel >= 0 ? channel + 1 : channels); ++c) {
        phi[static_cast<size_t>(j) * channels + c] +=
            lambda * (*target)[static_cast<size_t>(j) * channels + c];
      }
    }
  };
  AccumulateRhs(times, weights, residual.data(), channels, start, h, n, phi.data());
  std::vector<double> band;
  if (!per_channel) {
    pull(assemble(-1, &band), -1);
    BandCholeskySolve(band, m, phi.data(), channels, -1);
  } else {
    for (int c = 0; c < channels; ++c) {
      pull(assemble(c, &band), c);
      BandCholeskySolve(band, m, phi.data(), channels, c);
    }
  }
  return phi;
}

// residual -= (lattice at every sample); missing entries stay 0.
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

// S^T y for the refinement S of a lattice of n intervals (Refine below): the
// right-hand side B^T W z of the coarse lattice from the fine one's.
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

// S^T A S for the banded symmetric A of a lattice of 2n intervals (band[j *
// 4 + d] = A(j, j + d)) and the refinement S from n intervals: the normal
// matrix of the coarse lattice, in the same band form. Coarse control point
// i enters fine points 2i - 3 .. 2i + 1 with weights 1/8, 1/2, 3/4, 1/2, 1/8
// (RefineInto).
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

// The same spline on a lattice of half the spacing (2n intervals). Rows
// outermost, channels innermost (contiguous: the channel loops vectorise).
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

// y += alpha x.
MR_VECTOR_CLONES void Axpy(double alpha, const double* x, size_t n, double* y) {
  for (size_t j = 0; j < n; ++j) y[j] += alpha * x[j];
}

inline void EvaluateLattice(const std::vector<double>& lattice, int channels, double start, double h, int n,
                            double t, double* value, double* first, double* second, bool accumulate) {
  double u, b[4];
  const int i = Locate(t, start, h, n, &u);
  const double* rows = &lattice[static_cast<size_t>(i) * channels];
  auto combine = [&](const double w[4], double scale, double* out, bool add) {
    for (int c = 0; c < channels; ++c) {
      const double v = w[0] * rows[c] + w[1] * rows[channels + c] + w[2] * rows[2 * channels + c] +
                       w[3] * rows[3 * channels + c];
      out[c] = add ? out[c] + scale * v : scale * v;
    }
  };
  Basis(u, b);
  combine(b, 1.0, value, accumulate);
  if (first) {
    Basis1(u, b);
    combine(b, 1.0 / h, first, false);
  }
  if (second) {
    Basis2(u, b);
    combine(b, 1.0 / (h * h), second, false);
  }
}

}  // namespace

MultilevelBSpline MultilevelBSpline::Fit(const double* times, int num_samples, const double* values,
                                         int num_channels, const double* weights, const Options& options) {
  if (num_samples < 1) throw InvalidArgument("MultilevelBSpline::Fit: no samples");
  if (num_channels < 1) throw InvalidArgument("MultilevelBSpline::Fit: num_channels must be >= 1");
  if (!(options.knot_spacing >= 1e-9) || !(options.knot_spacing <= kMaxMagnitude)) {
    throw InvalidArgument("MultilevelBSpline::Fit: knot_spacing must be a number in [1e-9, 1e15], got " +
                          std::to_string(options.knot_spacing));
  }
  for (int k = 0; k < num_samples; ++k) {
    if (!std::isfinite(times[k]))
      throw InvalidArgument("MultilevelBSpline::Fit: times[" + std::to_string(k) + "] is not finite");
    if (k > 0 && times[k] < times[k - 1]) {
      throw InvalidArgument("MultilevelBSpline::Fit: times must be sorted; times[" + std::to_string(k) +
                            "] = " + std::to_string(times[k]) + " < times[" + std::to_string(k - 1) + "]");
    }
    if (weights &&
        (!(weights[k] >= 0.0) || !std::isfinite(weights[k]))) {  // (scaled inside: any size will do)
      throw InvalidArgument("MultilevelBSpline::Fit: weights[" + std::to_string(k) +
                            "] must be finite and >= 0");
    }
    if (std::abs(times[k]) > kMaxMagnitude) {
      throw InvalidArgument("MultilevelBSpline::Fit: times[" + std::to_string(k) + "] is beyond 1e15");
    }
  }
  MultilevelBSpline s;
  s.channels_ = num_channels;
  s.spacing_ = options.knot_spacing;
  s.start_ = std::isnan(options.start) ? times[0] : options.start;
  s.end_ = std::isnan(options.end) ? times[num_samples - 1] : options.end;
  if (!(std::abs(s.start_) <= kMaxMagnitude) || !(std::abs(s.end_) <= kMaxMagnitude) || s.end_ < s.start_ ||
      times[0] < s.start_ || times[num_samples - 1] > s.end_) {
    throw InvalidArgument(
        "MultilevelBSpline::Fit: the domain [start, end] must lie within 1e15 and contain every "
        "sample");
  }
  // Samples, with NaN values as missing entries.
  std::vector<double> t(times, times + num_samples);
  std::vector<double> w(num_samples, 1.0);
  if (weights) {
    // Only ratios of weights matter: scale the largest to 1 (no overflow).
    const double top = *std::max_element(weights, weights + num_samples);
    for (int k = 0; k < num_samples; ++k) w[k] = top > 0.0 ? weights[k] / top : 0.0;
  }
  std::vector<double> residual(values, values + static_cast<size_t>(num_samples) * num_channels);
  std::vector<char> present(residual.size());
  bool per_channel = false;
  for (int k = 0; k < num_samples; ++k) {
    const bool used = w[k] > 0.0;
    double* row = &residual[static_cast<size_t>(k) * num_channels];
    char* mark = &present[static_cast<size_t>(k) * num_channels];
    for (int c = 0; c < num_channels; ++c) {
      if (std::isfinite(row[c]) && std::abs(row[c]) <= kMaxMagnitude) {
        mark[c] = used;
        continue;
      }
      if (!std::isnan(row[c])) {
        throw InvalidArgument("MultilevelBSpline::Fit: values[" + std::to_string(k) + ", " +
                              std::to_string(c) + "] is infinite or beyond 1e15 (NaN marks a missing value)");
      }
      mark[c] = 0;
      per_channel = true;
      row[c] = 0.0;
    }
  }
  std::vector<char> any(num_channels, 0);
  for (int k = 0; k < num_samples; ++k) {
    const char* mark = &present[static_cast<size_t>(k) * num_channels];
    for (int c = 0; c < num_channels; ++c) any[c] |= mark[c];
  }
  for (int c = 0; c < num_channels; ++c) {
    if (!any[c]) {
      throw InvalidArgument("MultilevelBSpline::Fit: channel " + std::to_string(c) +
                            " has no sample (all NaN or zero weight)");
    }
  }
  // Levels: the coarsest spans the domain with one interval.
  const double length = std::max(s.end_ - s.start_, options.knot_spacing);
  // Levels: n0 * 2^L intervals, L = 0..k, with the coarsest n0 in 1..4
  // intervals over the whole domain and the finest spacing in
  // [2/3, 1] x knot_spacing (exactly knot_spacing when it divides evenly).
  const double target = length / options.knot_spacing;  // finest interval count wanted
  if (target > (1 << 20)) {
    throw InvalidArgument("MultilevelBSpline::Fit: knot_spacing " + std::to_string(options.knot_spacing) +
                          " is too small for the domain (more than 2^20 intervals)");
  }
  const int k_levels =
      target <= 3.0 ? 0 : std::max(0, static_cast<int>(std::floor(std::log2(target / 2.0) + 1e-12)));
  const int n0 = std::max(1, static_cast<int>(std::ceil(target / std::ldexp(1.0, k_levels) - 1e-9)));
  // The coarsest interval is the domain itself, so every lattice ends at the
  // domain's end; the finest spacing is length / 2^k <= knot_spacing.
  const double h0 = length / n0;  // the coarsest spacing
  std::vector<double> folded;
  int level = 0;
  if (options.method == Method::kLeastSquares && !per_channel) {
    // Least squares without per-channel gaps, in a form that needs no
    // residuals: with psi the coarser levels refined onto level L's lattice
    // and lambda the ridge, the residual fit phi = (A + lambda)^-1 (b - A psi)
    // gives psi + phi = (A + lambda)^-1 (b + lambda psi): a ridge towards the
    // coarser levels instead of towards zero. b_L = S^T b_(L+1) follows from
    // the right-hand side B^T W z of the finest such level. This is used while
    // a level has no more control points than samples. Beyond that A is
    // singular and cond(A + lambda) grows with the control points per sample
    // (about 3e3 at 2 per sample, doubling per level), and this form solves
    // for the whole values, not the detail, so its error would grow with the
    // values' size (measured: 1e-6 against 5e-10 for an offset of 1e6); the
    // remaining (finest) levels fit explicit residuals instead.
    int used_samples = 0;
    for (int k = 0; k < num_samples; ++k) used_samples += w[k] > 0.0;
    int top = -1;
    while (top < k_levels && (n0 << (top + 1)) + 3 <= used_samples) ++top;
    std::vector<std::vector<double>> rhs(top + 1);
    if (top >= 0) {
      const int n = n0 << top;
      const double h = h0 / (1 << top);
      rhs[top].assign(static_cast<size_t>(n + 3) * num_channels, 0.0);
      AccumulateRhs(t, w, residual.data(), num_channels, s.start_, h, n, rhs[top].data());
      for (int l = top - 1; l >= 0; --l) rhs[l] = RefineTranspose(rhs[l + 1], n0 << l, num_channels);
    }
    // Likewise A_L = S^T A_(L+1) S (B_L = B_(L+1) S): one pass over the
    // samples for the finest normal matrix, the coarser ones from it.
    std::vector<std::vector<double>> bands(top + 1);
    if (top >= 0) {
      bands[top] = NormalBand(t, w, s.start_, h0 / (1 << top), n0 << top);
      for (int l = top - 1; l >= 0; --l) bands[l] = CoarsenBand(bands[l + 1], n0 << l);
    }
    std::vector<double> scratch;
    for (; level <= top; ++level) {
      const int n = n0 << level;
      const double h = h0 / (1 << level);
      std::vector<double>& band = bands[level];
      const double lambda = AddRidge(&band, n + 3);
      std::vector<double>& x = rhs[level];
      if (level > 0) {
        RefineInto(folded, n / 2, num_channels, &scratch);  // psi
      } else {
        scratch =
            PolynomialTarget(t, w, residual, present, per_channel, num_channels, s.start_, length, h, n);
      }
      Axpy(lambda, scratch.data(), x.size(), x.data());
      BandCholeskySolve(band, n + 3, x.data(), num_channels, -1);
      if (options.keep_levels) {
        std::vector<double> phi = x;
        if (level > 0) {
          for (size_t j = 0; j < phi.size(); ++j) phi[j] -= scratch[j];
        }
        s.levels_.push_back(std::move(phi));
      }
      folded.swap(x);
      s.level_spacing_.push_back(h);
    }
    if (level > 0 && level <= k_levels) {
      SubtractLevel(folded, num_channels, s.start_, h0 / (1 << (level - 1)), n0 << (level - 1), t, present,
                    per_channel, &residual);
    }
  }
  for (; level <= k_levels; ++level) {
    const int n = n0 << level;
    const double h = h0 / (1 << level);
    std::vector<double> target;
    if (folded.empty() && options.method == Method::kLeastSquares) {
      target = PolynomialTarget(t, w, residual, present, per_channel, num_channels, s.start_, length, h, n);
    }
    std::vector<double> phi = FitLevel(t, residual, w, present, num_channels, per_channel, s.start_, h, n,
                                       options.method, target.empty() ? nullptr : &target);
    if (level < k_levels)
      SubtractLevel(phi, num_channels, s.start_, h, n, t, present, per_channel, &residual);
    if (folded.empty()) {
      folded = phi;
    } else {
      std::vector<double> refined;
      RefineInto(folded, n / 2, num_channels, &refined);
      for (size_t j = 0; j < refined.size(); ++j) refined[j] += phi[j];
      folded.swap(refined);
    }
    s.level_spacing_.push_back(h);
    if (options.keep_levels) s.levels_.push_back(std::move(phi));
  }
  s.control_ = std::move(folded);
  s.spacing_ = h0 / (1 << k_levels);
  return s;
}

void MultilevelBSpline::CheckTimes(const double* times, int n) const {
  const double tol = 1e-9 * std::max(1.0, end_ - start_);
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(times[i]) || times[i] < start_ - tol || times[i] > end_ + tol) {
      throw InvalidArgument("MultilevelBSpline::Evaluate: times[" + std::to_string(i) +
                            "] = " + std::to_string(times[i]) + " is outside the domain [" +
                            std::to_string(start_) + ", " + std::to_string(end_) + "]");
    }
  }
}

namespace {
MR_VECTOR_CLONES void EvaluateMany(const std::vector<double>& lattice, int channels, double start, double h,
                                   int intervals, const double* times, int n, double* values, double* first,
                                   double* second) {
  if (!first && !second) {  // the common case, as one tight loop
    for (int i = 0; i < n; ++i) {
      double u, b[4];
      const int k = Locate(times[i], start, h, intervals, &u);
      Basis(u, b);
      const double* r0 = &lattice[static_cast<size_t>(k) * channels];
      const double* r1 = r0 + channels;
      const double* r2 = r1 + channels;
      const double* r3 = r2 + channels;
      double* out = values + static_cast<size_t>(i) * channels;
      for (int c = 0; c < channels; ++c) out[c] = b[0] * r0[c] + b[1] * r1[c] + b[2] * r2[c] + b[3] * r3[c];
    }
    return;
  }
  for (int i = 0; i < n; ++i) {
    EvaluateLattice(lattice, channels, start, h, intervals, times[i],
                    values + static_cast<size_t>(i) * channels,
                    first ? first + static_cast<size_t>(i) * channels : nullptr,
                    second ? second + static_cast<size_t>(i) * channels : nullptr, false);
  }
}
}  // namespace

void MultilevelBSpline::Evaluate(const double* times, int n, double* values, double* first,
                                 double* second) const {
  CheckTimes(times, n);
  EvaluateMany(control_, channels_, start_, spacing_, num_control_points() - 3, times, n, values, first,
               second);
}

void MultilevelBSpline::EvaluateLevels(const double* times, int n, double* values) const {
  if (levels_.empty())
    throw InvalidArgument("MultilevelBSpline::EvaluateLevels: fit with keep_levels = true");
  CheckTimes(times, n);
  std::fill(values, values + static_cast<size_t>(n) * channels_, 0.0);
  for (size_t l = 0; l < levels_.size(); ++l) {
    const int intervals = static_cast<int>(levels_[l].size()) / channels_ - 3;
    for (int i = 0; i < n; ++i) {
      EvaluateLattice(levels_[l], channels_, start_, level_spacing_[l], intervals, times[i],
                      values + i * channels_, nullptr, nullptr, true);
    }
  }
}

}  // namespace motionrecon
