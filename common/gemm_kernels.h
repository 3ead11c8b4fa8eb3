#pragma once
// The ISA-specific GEMM kernels behind common/gemm.h, each in its own translation unit
// compiled for its ISA (gemm_avx2.cc: -mavx2 -mfma; gemm_avx512.cc: -mavx512f -mfma) and
// called only after the CPU was checked. Those files include no library headers but
// <immintrin.h> and this one: an inline template instantiated there (std::vector, Eigen)
// could be emitted with AVX-512 instructions and picked by the linker for every other caller.
//
// `panels` is caller-owned scratch, 64-byte aligned, of at least (m rounded up to 32) x k floats
// (all of op(A) packed in 32-row panels: enough for either kernel).

#include "common/gemm_args.h"

namespace tdm::common::gemm_internal {

void GemmAvx512(const GemmArgs& g, float* panels);
void GemmAvx2(const GemmArgs& g, float* panels);

}  // namespace tdm::common::gemm_internal
