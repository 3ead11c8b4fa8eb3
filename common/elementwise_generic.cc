// The elementwise loops (common/elementwise_loops.h) at the build's baseline ISA: the
// generic kernel, for any CPU.
#include "common/elementwise_loops.h"

namespace tdm::common::elementwise_internal {

const ElementwiseKernels kGenericKernels = LoopKernels("generic");

}  // namespace tdm::common::elementwise_internal
