#include "common/elementwise.h"

#include "common/check.h"

namespace tdm::common {
namespace {

const ElementwiseKernels& TableOf(GemmKernel kernel) {
  switch (kernel) {
    case GemmKernel::kGeneric: break;
#if defined(TDM_GEMM_X86_KERNELS)
    case GemmKernel::kAvx2: return elementwise_internal::kAvx2Kernels;
    case GemmKernel::kAvx512: return elementwise_internal::kAvx512Kernels;
#else
    case GemmKernel::kAvx2:
    case GemmKernel::kAvx512: break;
#endif
  }
  return elementwise_internal::kGenericKernels;
}

}  // namespace

// no check: ActiveGemmKernel() only ever names a kernel that runs here
const ElementwiseKernels& Elementwise() { return TableOf(ActiveGemmKernel()); }

const ElementwiseKernels& ElementwiseWith(GemmKernel kernel) {
  TDM_CHECK(GemmKernelRuns(kernel), "ElementwiseWith: kernel {} cannot run here", GemmKernelName(kernel));
  return TableOf(kernel);
}

}  // namespace tdm::common
