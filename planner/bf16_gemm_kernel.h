#pragma once
// The AVX-512 BF16 kernels behind planner/bf16_gemm.h, in bf16_gemm_avx512.cc, which is
// compiled with -mavx512bf16 whatever the build's baseline ISA and includes nothing but
// <immintrin.h>, <cstdint>, <cstring> and this header (see common/gemm_kernels.h for why).
// Called only when the CPU has avx512bf16.

#include <cstdint>

namespace tdm::planner::bf16_internal {

// out[i] = bf16(in[i]), i < n (round to nearest even), 16 at a time; returns how many it did.
int64_t ToBf16Avx512(const float* in, uint16_t* out, int64_t n);

// out = epilogue(W x + bias) over `panels` 32-row panels of packed weights `w` (pairs k pairs),
// n columns (a multiple of 12), x with leading dim k_pad = 2 * pairs. With out_bf16 set the
// result is bf16 (m_pad rows, leading dim m_pad); else fp32 of the first m rows into out_f32
// with leading dim ldo.
void Bf16ForwardAvx512(const uint16_t* w, int panels, int pairs, int m, const uint16_t* x, int n, const float* bias,
                       bool relu, uint16_t* out_bf16, float* out_f32, int ldo);

}  // namespace tdm::planner::bf16_internal
