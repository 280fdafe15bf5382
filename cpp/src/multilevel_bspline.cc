// The fit of a multilevel B-spline (Lee, Wolberg & Shin 1997, in one
// dimension): the lattices from the coarsest to the finest, each fitted to what
// the coarser ones leave (weighted least squares with a ridge, or the paper's BA
// rule), folded into one spline on the finest lattice. Evaluation is in
// multilevel_bspline_evaluate.cc, the lattice operations in multilevel_bspline_lattice.cc.
#include "motionrecon/multilevel_bspline.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "motionrecon/status.h"
#include "multilevel_bspline_lattice.h"
#include "simd.h"

namespace motionrecon {
namespace {

using internal::AccumulateRhs;
using internal::Axpy;
using internal::BandCholeskySolve;
using internal::Basis;
using internal::CoarsenBand;
using internal::Locate;
using internal::PolynomialTarget;
using internal::RefineInto;
using internal::RefineTranspose;
using internal::SubtractLevel;

// Values, times, spacings and domains beyond this make the least-squares sums overflow to NaN.
constexpr double kMaxMagnitude = 1e15;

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
      folded.swap(x);
      ++s.levels_;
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
    ++s.levels_;
  }
  s.control_ = std::move(folded);
  s.spacing_ = h0 / (1 << k_levels);
  return s;
}

}  // namespace motionrecon
