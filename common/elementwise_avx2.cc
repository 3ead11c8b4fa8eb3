// The elementwise loops (common/elementwise_loops.h) compiled with -mavx2 -mfma: 8 floats a
// vector. Called only after the CPU was checked (common/elementwise.h).
#include "common/elementwise_loops.h"

namespace tdm::common::elementwise_internal {

const ElementwiseKernels kAvx2Kernels = LoopKernels("avx2");

}  // namespace tdm::common::elementwise_internal
