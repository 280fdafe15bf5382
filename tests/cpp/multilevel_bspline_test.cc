#include "motionrecon/multilevel_bspline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "motionrecon/rotation.h"
#include "motionrecon/status.h"
#include "multilevel_bspline_lattice.h"

namespace motionrecon {
namespace {

using Options = MultilevelBSpline::Options;

Options Spacing(double h) {
  Options o;
  o.knot_spacing = h;
  return o;
}

std::vector<double> Range(double a, double b, int n) {
  std::vector<double> t(n);
  for (int i = 0; i < n; ++i) t[i] = a + (b - a) * i / (n - 1);
  return t;
}

double Cubic(double t, int c) { return 1.0 + c + (2.0 - c) * t - 0.05 * t * t + 0.001 * (c + 1) * t * t * t; }

TEST(MultilevelBSpline, ReproducesACubicExactly) {
  const auto t = Range(0.0, 50.0, 51);
  std::vector<double> z;
  for (double ti : t) {
    for (int c = 0; c < 3; ++c) z.push_back(Cubic(ti, c));
  }
  for (double h : {1.0, 4.0, 16.0}) {
    const auto s = MultilevelBSpline::Fit(t.data(), 51, z.data(), 3, nullptr, Spacing(h));
    const auto dense = Range(0.0, 50.0, 501);
    std::vector<double> v(501 * 3), d1(501 * 3), d2(501 * 3);
    s.Evaluate(dense.data(), 501, v.data(), d1.data(), d2.data());
    for (int i = 0; i < 501; ++i) {
      const double x = dense[i];
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(v[i * 3 + c], Cubic(x, c), 1e-7) << "h " << h;
        // Values reach ~220: 1e-7 is ~1e-9 relative (the ridge); derivatives
        // amplify it by 1/h and 1/h^2.
        EXPECT_NEAR(d1[i * 3 + c], (2.0 - c) - 0.1 * x + 0.003 * (c + 1) * x * x, 1e-6) << "h " << h;
        EXPECT_NEAR(d2[i * 3 + c], -0.1 + 0.006 * (c + 1) * x, 1e-5) << "h " << h;
      }
    }
  }
}

TEST(MultilevelBSpline, ReproducesACubicFromNonUniformTimes) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 30.0);
  std::vector<double> t(40);
  for (double& x : t) x = u(rng);
  std::sort(t.begin(), t.end());
  std::vector<double> z;
  for (double x : t) z.push_back(Cubic(x, 0));
  const auto s = MultilevelBSpline::Fit(t.data(), 40, z.data(), 1, nullptr, Spacing(2.0));
  const auto dense = Range(t.front(), t.back(), 200);
  std::vector<double> v(200);
  s.Evaluate(dense.data(), 200, v.data());
  for (int i = 0; i < 200; ++i) EXPECT_NEAR(v[i], Cubic(dense[i], 0), 1e-7);
}

double FitError(double h, double noise, unsigned seed,
                MultilevelBSpline::Method method = MultilevelBSpline::Method::kLeastSquares) {
  const int n = 101;
  const auto t = Range(0.0, 100.0, n);
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  auto f = [](double x) { return std::sin(2.0 * kPi * x / 40.0) + 0.3 * std::cos(2.0 * kPi * x / 13.0); };
  std::vector<double> z(n);
  for (int i = 0; i < n; ++i) z[i] = f(t[i]) + g(rng);
  Options o = Spacing(h);
  o.method = method;
  const auto s = MultilevelBSpline::Fit(t.data(), n, z.data(), 1, nullptr, o);
  const auto dense = Range(0.0, 100.0, 1001);
  std::vector<double> v(1001);
  s.Evaluate(dense.data(), 1001, v.data());
  double e = 0.0;
  for (int i = 0; i < 1001; ++i) e += (v[i] - f(dense[i])) * (v[i] - f(dense[i]));
  return std::sqrt(e / 1001);
}

TEST(MultilevelBSpline, ErrorShrinksWithTheKnotSpacing) {
  const double e8 = FitError(8.0, 0.0, 1), e4 = FitError(4.0, 0.0, 1), e2 = FitError(2.0, 0.0, 1);
  EXPECT_LT(e4, 0.5 * e8);
  EXPECT_LT(e2, 0.5 * e4);
  EXPECT_LT(e2, 1e-3);
}

TEST(MultilevelBSpline, NoiseIsAttenuatedMoreAtSpacingFourThanOne) {
  double e1 = 0.0, e4 = 0.0;
  for (unsigned seed = 0; seed < 10; ++seed) {
    e1 += FitError(1.0, 0.05, seed);
    e4 += FitError(4.0, 0.05, seed);
  }
  EXPECT_LT(e4, 0.7 * e1) << "spacing 1: " << e1 / 10 << " spacing 4: " << e4 / 10;
  // The Lee-Wolberg-Shin local approximation smooths too, and more: it is
  // biased (0.11 RMS at spacing 4 without noise, against 0.008 for least
  // squares), which is why least squares is the default.
  EXPECT_LT(FitError(2.0, 0.05, 3, MultilevelBSpline::Method::kBsplineApproximation), 0.05);
  EXPECT_GT(FitError(4.0, 0.0, 3, MultilevelBSpline::Method::kBsplineApproximation),
            5.0 * FitError(4.0, 0.0, 3));
}

TEST(MultilevelBSpline, RefinementKeepsTheSpline) {
  // The levels are folded into one lattice by exact refinement (a coarse lattice written on
  // one of half its spacing): both must be the same spline everywhere.
  constexpr int kChannels = 2, kIntervals = 7;
  constexpr double kStart = -1.5, kSpacing = 0.8;
  std::mt19937 rng(2);
  std::normal_distribution<double> g;
  std::vector<double> coarse((kIntervals + 3) * kChannels), fine;
  for (double& c : coarse) c = g(rng);
  internal::RefineInto(coarse, kIntervals, kChannels, &fine);
  ASSERT_EQ(fine.size(), static_cast<size_t>(2 * kIntervals + 3) * kChannels);
  auto value = [](const std::vector<double>& lattice, double h, int n, double t, int channel) {
    double u = 0.0, b[4];
    const int i = internal::Locate(t, kStart, h, n, &u);
    internal::Basis(u, b);
    double v = 0.0;
    for (int k = 0; k < 4; ++k) v += b[k] * lattice[(i + k) * kChannels + channel];
    return v;
  };
  for (const double t : Range(kStart, kStart + kIntervals * kSpacing, 301)) {
    for (int c = 0; c < kChannels; ++c) {
      EXPECT_NEAR(value(fine, kSpacing / 2, 2 * kIntervals, t, c), value(coarse, kSpacing, kIntervals, t, c),
                  1e-12)
          << "t " << t << " channel " << c;
    }
  }
}

TEST(MultilevelBSpline, LevelsHalveTheSpacingDownToTheRequestedOne) {
  const auto t = Range(0.0, 37.0, 60);
  std::mt19937 rng(2);
  std::normal_distribution<double> g;
  std::vector<double> z(60 * 2);
  for (double& x : z) x = g(rng);
  for (auto method :
       {MultilevelBSpline::Method::kLeastSquares, MultilevelBSpline::Method::kBsplineApproximation}) {
    Options o = Spacing(1.0);
    o.method = method;
    const auto s = MultilevelBSpline::Fit(t.data(), 60, z.data(), 2, nullptr, o);
    EXPECT_EQ(s.num_levels(), 5);  // 37 / 1 -> 3 x 2^4 = 48 intervals at the finest level
    EXPECT_NEAR(s.knot_spacing(), 37.0 / 48.0, 1e-15);
    EXPECT_EQ(s.num_control_points(), 48 + 3);
  }
}

TEST(MultilevelBSpline, WeightsAndMissingSamples) {
  const auto t = Range(0.0, 20.0, 21);
  std::vector<double> z(21 * 2);
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  for (double& x : z) x = g(rng);
  // A zero weight is the same as leaving the sample out.
  std::vector<double> w(21, 1.0);
  w[7] = 0.0;
  const auto with_zero = MultilevelBSpline::Fit(t.data(), 21, z.data(), 2, w.data(), Spacing(2.0));
  std::vector<double> t2 = t, z2 = z;
  t2.erase(t2.begin() + 7);
  z2.erase(z2.begin() + 14, z2.begin() + 16);
  Options domain = Spacing(2.0);
  domain.start = 0.0;
  domain.end = 20.0;
  const auto without = MultilevelBSpline::Fit(t2.data(), 20, z2.data(), 2, nullptr, domain);
  const auto dense = Range(0.0, 20.0, 81);
  std::vector<double> a(81 * 2), b(81 * 2);
  with_zero.Evaluate(dense.data(), 81, a.data());
  without.Evaluate(dense.data(), 81, b.data());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-12);
  // NaN drops one channel's value only: channel 1 unchanged from the full fit.
  std::vector<double> zn = z;
  zn[7 * 2] = NAN;
  const auto nan_fit = MultilevelBSpline::Fit(t.data(), 21, zn.data(), 2, nullptr, Spacing(2.0));
  const auto full = MultilevelBSpline::Fit(t.data(), 21, z.data(), 2, nullptr, Spacing(2.0));
  nan_fit.Evaluate(dense.data(), 81, a.data());
  full.Evaluate(dense.data(), 81, b.data());
  for (int i = 0; i < 81; ++i) {
    EXPECT_NEAR(a[i * 2 + 1], b[i * 2 + 1], 1e-12);
  }
  with_zero.Evaluate(dense.data(), 81, b.data());
  for (int i = 0; i < 81; ++i)
    EXPECT_NEAR(a[i * 2], b[i * 2], 1e-12);  // channel 0 as if sample 7 were dropped
  // A heavy sample pulls the fit towards itself.
  std::vector<double> heavy(21, 1.0);
  heavy[10] = 100.0;
  const auto pulled = MultilevelBSpline::Fit(t.data(), 21, z.data(), 2, heavy.data(), Spacing(4.0));
  const auto plain = MultilevelBSpline::Fit(t.data(), 21, z.data(), 2, nullptr, Spacing(4.0));
  double at10[2], plain10[2];
  pulled.Evaluate(&t[10], 1, at10);
  plain.Evaluate(&t[10], 1, plain10);
  EXPECT_LT(std::abs(at10[0] - z[20]), std::abs(plain10[0] - z[20]));
}

TEST(MultilevelBSpline, GapsAreBridgedByCoarseLevels) {
  // A linear function with no samples in (10, 30): the fit stays the line.
  std::vector<double> t, z;
  for (int i = 0; i <= 40; ++i) {
    if (i > 10 && i < 30) continue;
    t.push_back(i);
    z.push_back(0.5 * i - 3.0);
  }
  const auto s =
      MultilevelBSpline::Fit(t.data(), static_cast<int>(t.size()), z.data(), 1, nullptr, Spacing(1.0));
  double v;
  const double mid = 20.0;
  s.Evaluate(&mid, 1, &v);
  EXPECT_NEAR(v, 7.0, 1e-6);
}

TEST(MultilevelBSpline, AnOffsetShiftsTheFitExactlyEvenBelowTheSampleSpacing) {
  // Levels finer than the samples (spacing 0.01 on 30 samples over [0, 1]):
  // fitting z + 1e6 must give fit(z) + 1e6 to round-off of the offset, which
  // a fit of whole values instead of residuals on those levels misses by ~1e-6.
  const auto t = Range(0.0, 1.0, 30);
  std::vector<double> z, shifted;
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.1);
  for (double ti : t) {
    const double v = std::sin(6.0 * ti) + noise(rng);
    z.push_back(v);
    shifted.push_back(v + 1e6);
  }
  const auto a = MultilevelBSpline::Fit(t.data(), 30, z.data(), 1, nullptr, Spacing(0.01));
  const auto b = MultilevelBSpline::Fit(t.data(), 30, shifted.data(), 1, nullptr, Spacing(0.01));
  const auto dense = Range(0.0, 1.0, 301);
  std::vector<double> va(301), vb(301);
  a.Evaluate(dense.data(), 301, va.data());
  b.Evaluate(dense.data(), 301, vb.data());
  for (int i = 0; i < 301; ++i) EXPECT_NEAR(vb[i] - 1e6, va[i], 5e-9) << dense[i];
}

TEST(MultilevelBSpline, ConstantAndSingleSample) {
  const double t = 3.0, z = 1.5;
  const auto s = MultilevelBSpline::Fit(&t, 1, &z, 1, nullptr, Spacing(1.0));
  double v;
  s.Evaluate(&t, 1, &v);
  EXPECT_NEAR(v, 1.5, 1e-9);
  const std::vector<double> zeros(10 * 4, 0.0);
  const auto times = Range(0.0, 1.0, 10);
  const auto zero = MultilevelBSpline::Fit(times.data(), 10, zeros.data(), 4, nullptr, Spacing(0.1));
  for (double c : zero.control_points()) EXPECT_EQ(c, 0.0);
}

TEST(MultilevelBSpline, BadInputIsRejected) {
  const std::vector<double> t = {0.0, 2.0, 1.0}, z = {1.0, 2.0, 3.0};
  auto says = [](auto&& f, const std::string& text) {
    try {
      f();
      ADD_FAILURE() << text << ": accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  says([&] { MultilevelBSpline::Fit(t.data(), 3, z.data(), 1, nullptr, Spacing(1.0)); },
       "times must be sorted");
  const std::vector<double> ts = {0.0, 1.0, 2.0};
  says([&] { MultilevelBSpline::Fit(ts.data(), 0, z.data(), 1, nullptr, Spacing(1.0)); }, "no samples");
  says([&] { MultilevelBSpline::Fit(ts.data(), 3, z.data(), 1, nullptr, Spacing(0.0)); }, "knot_spacing");
  says([&] { MultilevelBSpline::Fit(ts.data(), 3, z.data(), 1, nullptr, Spacing(-1.0)); }, "knot_spacing");
  const std::vector<double> tn = {0.0, NAN, 2.0};
  says([&] { MultilevelBSpline::Fit(tn.data(), 3, z.data(), 1, nullptr, Spacing(1.0)); },
       "times[1] is not finite");
  const std::vector<double> zi = {1.0, INFINITY, 3.0};
  says([&] { MultilevelBSpline::Fit(ts.data(), 3, zi.data(), 1, nullptr, Spacing(1.0)); }, "infinite");
  const std::vector<double> wn = {1.0, -1.0, 1.0};
  says([&] { MultilevelBSpline::Fit(ts.data(), 3, z.data(), 1, wn.data(), Spacing(1.0)); }, "weights[1]");
  const std::vector<double> allnan = {NAN, NAN, NAN};
  says([&] { MultilevelBSpline::Fit(ts.data(), 3, allnan.data(), 1, nullptr, Spacing(1.0)); },
       "channel 0 has no sample");
  const auto s = MultilevelBSpline::Fit(ts.data(), 3, z.data(), 1, nullptr, Spacing(1.0));
  double v;
  const double outside = 2.5;
  says([&] { s.Evaluate(&outside, 1, &v); }, "outside the domain");
  Options bad_domain = Spacing(1.0);
  bad_domain.start = 0.5;
  says([&] { MultilevelBSpline::Fit(ts.data(), 3, z.data(), 1, nullptr, bad_domain); }, "domain");
}

}  // namespace
}  // namespace motionrecon
