#pragma once
// Single-threaded float32 GEMM for the MLP's shapes (m, k ~ 300, n = batch 64..10,000),
// with the elementwise work that follows each product fused into its store (GemmArgs in
// common/gemm_args.h):
//   C = op(A) * op(B)  [+ bias per row]  [ReLU | ReLU-mask]
//
// Kernels, chosen once at the first call from what the CPU reports (and logged once):
//   avx512   32 x 12 register tiles in 24 zmm accumulators, op(A) packed in 32-row panels;
//   avx2     AVX2 + FMA, 16 x 6 tiles in 12 ymm accumulators, 16-row panels;
//   generic  Eigen's product plus a separate elementwise pass (any CPU, ARM64 included).
// The x86 kernels are compiled for their ISA in their own files whatever the build's baseline
// ISA, so one portable binary runs the best kernel on every x86-64 CPU. TDM_GEMM_KERNEL=
// generic|avx2|avx512|auto in the environment forces one (a kernel this CPU cannot run falls
// back to the best, with a warning in the log); SetGemmKernel does the same from code.
// The same choice selects the elementwise passes of the update (common/elementwise.h), so
// forcing a kernel forces both. Products with n <= 4 columns (one-sample inference) always go
// to Eigen's GEMV.
// Reentrant; each thread uses its own packing buffer.

#include <string>
#include <vector>

#include "common/gemm_args.h"
#include "common/status.h"

namespace tdm::common {

enum class GemmKernel { kGeneric = 0, kAvx2 = 1, kAvx512 = 2 };

const char* GemmKernelName(GemmKernel kernel);  // "generic", "avx2", "avx512"
// InvalidArgument naming the expected names for anything else.
Result<GemmKernel> ParseGemmKernel(const std::string& name);
// Compiled into this build and supported by this CPU (and its OS).
bool GemmKernelRuns(GemmKernel kernel);
std::vector<GemmKernel> RunnableGemmKernels();  // in order generic, avx2, avx512
// The kernel Gemm uses (chosen on first use).
GemmKernel ActiveGemmKernel();
// Makes Gemm use `kernel` from now on, process-wide. InvalidArgument if it cannot run here.
Status SetGemmKernel(GemmKernel kernel);

void Gemm(const GemmArgs& args);
// Gemm with a given kernel, whatever is active (tests and benchmarks). The kernel must run here.
void GemmWith(GemmKernel kernel, const GemmArgs& args);

}  // namespace tdm::common
