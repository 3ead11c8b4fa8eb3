// The elementwise loops (common/elementwise_loops.h) compiled for AVX-512: 16 floats a
// vector. Called only after the CPU was checked (common/elementwise.h).
#include "common/elementwise_loops.h"

namespace tdm::common::elementwise_internal {

const ElementwiseKernels kAvx512Kernels = LoopKernels("avx512");

}  // namespace tdm::common::elementwise_internal
