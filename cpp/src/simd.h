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
