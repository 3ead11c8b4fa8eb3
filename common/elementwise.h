#pragma once
// The elementwise passes of a learner update (Adam, polyak averaging, softplus and tanh and
// their derivatives, the Huber loss, bias gradients), each compiled per ISA like the GEMM
// kernels and chosen with them: the kernel ActiveGemmKernel() names (TDM_GEMM_KERNEL=generic|
// avx2|avx512 or SetGemmKernel) picks the elementwise table of the same name, so forcing one
// forces both, and the one log line of the choice covers both. The functions, their accuracy
// and the special values are described in common/elementwise_kernels.h and
// common/elementwise_loops.h.
//
//   Elementwise().softplus_forward(h.data(), h.size());
//
// The tables are immutable; their functions are pure and reentrant.

#include "common/elementwise_kernels.h"
#include "common/gemm.h"

namespace tdm::common {

// The table of the active kernel (chosen on first use, as Gemm's).
const ElementwiseKernels& Elementwise();
// The table of `kernel`, whatever is active (tests and benchmarks). The kernel must run here.
const ElementwiseKernels& ElementwiseWith(GemmKernel kernel);

}  // namespace tdm::common
