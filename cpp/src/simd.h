// Private: function multi-versioning for the core's dense loops.
#pragma once

// Loops marked MR_VECTOR_CLONES are compiled twice with GCC: for x86-64-v3
// (AVX2 + FMA) and for the baseline; the loader picks one per process from
// the CPU, so the build needs no -march flag and runs anywhere. Results on a
// given machine are the same in every run and for every thread count; an
// AVX2 machine and a baseline one may differ in the last bits (FMA rounding).
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define MR_VECTOR_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define MR_VECTOR_CLONES
#endif

namespace motionrecon::internal {

// Dot product of a[0..len) and b[0..len); vectorised in a fixed order
// (deterministic for a given machine).
inline double SimdDot(const double* a, const double* b, int len) {
  double sum = 0.0;
#pragma omp simd reduction(+ : sum)
  for (int k = 0; k < len; ++k) sum += a[k] * b[k];
  return sum;
}

}  // namespace motionrecon::internal
