// Multilevel B-spline fit + evaluation (paper 5.4): 40 channels (a 40-DOF
// displacement map) sampled at 24 Hz, evaluated at 120 Hz; 51 and 3000
// samples; finest knot spacing 1 and 4 samples. Run through
// benchmarks/run_mba_benchmarks.py, which puts scipy next to it.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "motionrecon/multilevel_bspline.h"

namespace {

using motionrecon::MultilevelBSpline;

struct Data {
  std::vector<double> times, values, dense;
};

Data MakeData(int samples, int channels) {
  Data d;
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int k = 0; k < samples; ++k) {
    const double t = k / 24.0;
    d.times.push_back(t);
    for (int c = 0; c < channels; ++c)
      d.values.push_back(0.3 * std::sin(2.0 * t + c) + 0.1 * std::cos(5.0 * t * (1 + c % 3)) + noise(rng));
  }
  const int n = (samples - 1) * 5 + 1;  // 120 Hz over the same span
  for (int i = 0; i < n; ++i) d.dense.push_back(std::min(i / 120.0, d.times.back()));
  return d;
}

// Args: samples, spacing in samples.
// 51 and 3000 samples, knot spacing 1 and 4 samples at 24 Hz, for every benchmark here.
void Cases(benchmark::internal::Benchmark* b) {
  b->ArgNames({"samples", "spacing"})
      ->Args({51, 1})
      ->Args({51, 4})
      ->Args({3000, 1})
      ->Args({3000, 4})
      ->Unit(benchmark::kMicrosecond);
}

void BM_FitEvaluate(benchmark::State& state) {
  const int samples = static_cast<int>(state.range(0));
  const Data d = MakeData(samples, 40);
  MultilevelBSpline::Options o;
  o.knot_spacing = state.range(1) / 24.0;
  std::vector<double> out(d.dense.size() * 40);
  for (auto _ : state) {
    const auto s = MultilevelBSpline::Fit(d.times.data(), samples, d.values.data(), 40, nullptr, o);
    s.Evaluate(d.dense.data(), static_cast<int>(d.dense.size()), out.data());
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_FitEvaluate)->Apply(Cases);

void BM_FitOnly(benchmark::State& state) {
  const int samples = static_cast<int>(state.range(0));
  const Data d = MakeData(samples, 40);
  MultilevelBSpline::Options o;
  o.knot_spacing = state.range(1) / 24.0;
  for (auto _ : state) {
    auto s = MultilevelBSpline::Fit(d.times.data(), samples, d.values.data(), 40, nullptr, o);
    benchmark::DoNotOptimize(s.control_points().data());
  }
}
BENCHMARK(BM_FitOnly)->Apply(Cases);

}  // namespace

BENCHMARK_MAIN();
