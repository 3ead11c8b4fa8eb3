#pragma once
// The single-core fp32 FMA peak of this machine, measured: independent chains of FMAs (more
// than the FMA latency x ports, so the pipes stay full), per ISA. Each kernel is compiled for
// its ISA with a target attribute and run only when the CPU has it.

#include <chrono>
#include <cstdint>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "common/gemm.h"

namespace tdm::bench {

#if defined(__x86_64__)
// 2 x 8 x 12 flops per iteration of 12 independent ymm chains.
__attribute__((target("avx2,fma"))) inline float FmaChainsAvx2(int64_t iterations) {
  __m256 acc[12];
  for (int i = 0; i < 12; ++i) acc[i] = _mm256_set1_ps(0.001f * i);
  const __m256 a = _mm256_set1_ps(0.999999f), b = _mm256_set1_ps(1e-7f);
  for (int64_t it = 0; it < iterations; ++it) {
    for (int i = 0; i < 12; ++i) acc[i] = _mm256_fmadd_ps(acc[i], a, b);
  }
  __m256 sum = acc[0];
  for (int i = 1; i < 12; ++i) sum = _mm256_add_ps(sum, acc[i]);
  float out[8];
  _mm256_storeu_ps(out, sum);
  return out[0];
}

// 2 x 16 x 16 flops per iteration of 16 independent zmm chains.
__attribute__((target("avx512f,fma"))) inline float FmaChainsAvx512(int64_t iterations) {
  __m512 acc[16];
  for (int i = 0; i < 16; ++i) acc[i] = _mm512_set1_ps(0.001f * i);
  const __m512 a = _mm512_set1_ps(0.999999f), b = _mm512_set1_ps(1e-7f);
  for (int64_t it = 0; it < iterations; ++it) {
    for (int i = 0; i < 16; ++i) acc[i] = _mm512_fmadd_ps(acc[i], a, b);
  }
  __m512 sum = acc[0];
  for (int i = 1; i < 16; ++i) sum = _mm512_add_ps(sum, acc[i]);
  float out[16];
  _mm512_storeu_ps(out, sum);
  return out[0];
}

// 2 x 32 x 12 flops per iteration of 12 independent vdpbf16ps chains.
__attribute__((target("avx512f,avx512bf16"))) inline float Bf16DotChains(int64_t iterations) {
  __m512 acc[12];
  for (int i = 0; i < 12; ++i) acc[i] = _mm512_set1_ps(0.001f * i);
  __m512bh x = (__m512bh)_mm512_set1_epi16(0x3f80), y = (__m512bh)_mm512_set1_epi16(0x3a00);
  for (int64_t it = 0; it < iterations; ++it) {
    for (int i = 0; i < 12; ++i) acc[i] = _mm512_dpbf16_ps(acc[i], x, y);
    asm volatile("" : "+v"(x));
  }
  __m512 sum = acc[0];
  for (int i = 1; i < 12; ++i) sum = _mm512_add_ps(sum, acc[i]);
  float out[16];
  _mm512_storeu_ps(out, sum);
  return out[0];
}
#endif

// GFLOP/s of one core's bf16 dot products (vdpbf16ps), best of 5; 0 without AVX-512 BF16.
inline double Bf16DotPeakGflops() {
#if defined(__x86_64__)
  if (!__builtin_cpu_supports("avx512f") || !__builtin_cpu_supports("avx512bf16")) return 0;
  const int64_t iterations = 20'000'000;
  double best = 0;
  volatile float sink = 0;
  for (int r = 0; r < 5; ++r) {
    const auto start = std::chrono::steady_clock::now();
    sink = sink + Bf16DotChains(iterations);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double rate = 2.0 * 32 * 12 * static_cast<double>(iterations) / s / 1e9;
    if (rate > best) best = rate;
  }
  return best;
#else
  return 0;
#endif
}

// GFLOP/s of one core's fp32 FMAs at `kernel`'s width (best of 5 x ~0.2 s); 0 when this CPU
// has no such FMAs (the generic kernel: reported as 0, no peak to compare with).
inline double FmaPeakGflops(common::GemmKernel kernel) {
#if defined(__x86_64__)
  if (kernel == common::GemmKernel::kGeneric || !common::GemmKernelRuns(kernel)) return 0;
  const bool wide = kernel == common::GemmKernel::kAvx512;
  const double flops_per_iteration = wide ? 2.0 * 16 * 16 : 2.0 * 8 * 12;
  const int64_t iterations = 50'000'000;
  double best = 0;
  volatile float sink = 0;
  for (int r = 0; r < 5; ++r) {
    const auto start = std::chrono::steady_clock::now();
    sink = sink + (wide ? FmaChainsAvx512(iterations) : FmaChainsAvx2(iterations));
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double rate = flops_per_iteration * static_cast<double>(iterations) / s / 1e9;
    if (rate > best) best = rate;
  }
  return best;
#else
  (void)kernel;
  return 0;
#endif
}

}  // namespace tdm::bench
