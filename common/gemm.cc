#include "common/gemm.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <spdlog/spdlog.h>

#include "common/check.h"
#include "common/gemm_kernels.h"
#include "common/log.h"

namespace tdm::common {
namespace {

// the reference path: Eigen products plus a separate elementwise pass
void GemmEigen(const GemmArgs& g) {
  using Map = Eigen::Map<const Eigen::MatrixXf, 0, Eigen::OuterStride<>>;
  Eigen::Map<Eigen::MatrixXf, 0, Eigen::OuterStride<>> c(g.c, g.m, g.n, Eigen::OuterStride<>(g.ldc));
  const Map a(g.a, g.transpose_a ? g.k : g.m, g.transpose_a ? g.m : g.k, Eigen::OuterStride<>(g.lda));
  const Map b(g.b, g.transpose_b ? g.n : g.k, g.transpose_b ? g.k : g.n, Eigen::OuterStride<>(g.ldb));
  if (g.transpose_a && g.transpose_b)
    c.noalias() = a.transpose() * b.transpose();
  else if (g.transpose_a)
    c.noalias() = a.transpose() * b;
  else if (g.transpose_b)
    c.noalias() = a * b.transpose();
  else
    c.noalias() = a * b;
  // the epilogue chosen once, outside the loops, so that each column loop vectorises
  switch (g.epilogue) {
    case GemmEpilogue::kNone: break;
    case GemmEpilogue::kBias:
      for (int j = 0; j < g.n; ++j) {
        float* column = &c(0, j);
        for (int i = 0; i < g.m; ++i) column[i] += g.bias[i];
      }
      break;
    case GemmEpilogue::kBiasRelu:
      for (int j = 0; j < g.n; ++j) {
        float* column = &c(0, j);
        for (int i = 0; i < g.m; ++i) column[i] = std::max(column[i] + g.bias[i], 0.0f);
      }
      break;
    case GemmEpilogue::kReluMask:
      for (int j = 0; j < g.n; ++j) {
        float* column = &c(0, j);
        const float* mask = g.mask + static_cast<size_t>(j) * g.ldm;
        for (int i = 0; i < g.m; ++i) column[i] = mask[i] > 0.0f ? column[i] : 0.0f;
      }
      break;
  }
}

// One kernel per ISA, compiled only where the compiler can target it (TDM_GEMM_X86_KERNELS).
bool Compiled(GemmKernel kernel) {
  switch (kernel) {
    case GemmKernel::kGeneric: return true;
#if defined(TDM_GEMM_X86_KERNELS)
    case GemmKernel::kAvx2:
    case GemmKernel::kAvx512: return true;
#else
    case GemmKernel::kAvx2:
    case GemmKernel::kAvx512: return false;
#endif
  }
  return false;
}

bool CpuHas(GemmKernel kernel) {
#if defined(__x86_64__) || defined(__i386__)
  switch (kernel) {
    case GemmKernel::kGeneric: return true;
    case GemmKernel::kAvx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case GemmKernel::kAvx512: return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma");
  }
  return false;
#else
  return kernel == GemmKernel::kGeneric;
#endif
}

// -1 = not chosen yet
std::atomic<int> active_kernel{-1};
std::once_flag choose_once;

void ChooseKernel() {
  GemmKernel best = GemmKernel::kGeneric;
  for (GemmKernel k : {GemmKernel::kAvx2, GemmKernel::kAvx512}) {
    if (GemmKernelRuns(k)) best = k;
  }
  GemmKernel chosen = best;
  std::string why = "the best this CPU runs";
  const char* forced = std::getenv("TDM_GEMM_KERNEL");
  if (forced != nullptr && *forced != '\0' && std::string(forced) != "auto") {
    Result<GemmKernel> parsed = ParseGemmKernel(forced);
    if (!parsed.ok()) {
      why = fmt::format("TDM_GEMM_KERNEL={} is not a kernel (expected auto, generic, avx2 or avx512), so the best",
                        forced);
    } else if (!GemmKernelRuns(*parsed)) {
      why = fmt::format("TDM_GEMM_KERNEL={} cannot run here ({}), so the best", forced,
                        Compiled(*parsed) ? "the CPU lacks it" : "not compiled in");
    } else {
      chosen = *parsed;
      why = "forced by TDM_GEMM_KERNEL";
    }
  }
  active_kernel.store(static_cast<int>(chosen));
  Logger("gemm")->info("gemm kernel: {} (elementwise passes too; {}; this CPU runs: {})", GemmKernelName(chosen), why,
                       [] {
                         std::string runs;
                         for (GemmKernel k : RunnableGemmKernels())
                           runs += (runs.empty() ? "" : ", ") + std::string(GemmKernelName(k));
                         return runs;
                       }());
}

// This thread's packing buffer of at least `floats` floats, 64-byte aligned (the kernels'
// aligned panel loads; Eigen's allocator aligns only to what the baseline ISA needs).
float* PanelScratch(size_t floats) {
  struct Buffer {
    float* data = nullptr;
    size_t size = 0;
    ~Buffer() { std::free(data); }
  };
  thread_local Buffer buffer;
  if (buffer.size < floats) {
    std::free(buffer.data);
    const size_t bytes = (floats * sizeof(float) + 63) / 64 * 64;
    buffer.data = static_cast<float*>(std::aligned_alloc(64, bytes));
    TDM_CHECK(buffer.data != nullptr, "Gemm: cannot allocate {} bytes of packing buffer", bytes);
    buffer.size = floats;
  }
  return buffer.data;
}

void Dispatch(GemmKernel kernel, const GemmArgs& g) {
#if defined(TDM_GEMM_X86_KERNELS)
  // a few columns (one-sample inference) are matrix-vector products: packing the weights
  // would cost more than the product, and Eigen's GEMV reads them in place
  if (kernel != GemmKernel::kGeneric && g.k > 0 && g.n > 4) {
    const size_t need = static_cast<size_t>((g.m + 31) / 32 * 32) * static_cast<size_t>(g.k);
    float* panels = PanelScratch(need);
    if (kernel == GemmKernel::kAvx512)
      gemm_internal::GemmAvx512(g, panels);
    else
      gemm_internal::GemmAvx2(g, panels);
    return;
  }
#else
  (void)kernel;
#endif
  GemmEigen(g);
}

}  // namespace

const char* GemmKernelName(GemmKernel kernel) {
  switch (kernel) {
    case GemmKernel::kGeneric: return "generic";
    case GemmKernel::kAvx2: return "avx2";
    case GemmKernel::kAvx512: return "avx512";
  }
  return "?";
}

Result<GemmKernel> ParseGemmKernel(const std::string& name) {
  for (GemmKernel k : {GemmKernel::kGeneric, GemmKernel::kAvx2, GemmKernel::kAvx512}) {
    if (name == GemmKernelName(k)) return k;
  }
  return InvalidArgumentError(fmt::format("gemm kernel '{}' (expected generic, avx2 or avx512)", name));
}

bool GemmKernelRuns(GemmKernel kernel) { return Compiled(kernel) && CpuHas(kernel); }

std::vector<GemmKernel> RunnableGemmKernels() {
  std::vector<GemmKernel> out;
  for (GemmKernel k : {GemmKernel::kGeneric, GemmKernel::kAvx2, GemmKernel::kAvx512}) {
    if (GemmKernelRuns(k)) out.push_back(k);
  }
  return out;
}

GemmKernel ActiveGemmKernel() {
  std::call_once(choose_once, ChooseKernel);
  return static_cast<GemmKernel>(active_kernel.load());
}

Status SetGemmKernel(GemmKernel kernel) {
  std::call_once(choose_once, ChooseKernel);
  if (!GemmKernelRuns(kernel)) {
    return InvalidArgumentError(fmt::format("gemm kernel {}: {}", GemmKernelName(kernel),
                                            Compiled(kernel) ? "this CPU lacks it" : "not compiled into this build"));
  }
  if (static_cast<int>(kernel) != active_kernel.load()) {
    active_kernel.store(static_cast<int>(kernel));
    Logger("gemm")->info("gemm kernel: {} (elementwise passes too; set)", GemmKernelName(kernel));
  }
  return OkStatus();
}

void Gemm(const GemmArgs& args) {
  if (args.m <= 0 || args.n <= 0) return;
  Dispatch(ActiveGemmKernel(), args);
}

void GemmWith(GemmKernel kernel, const GemmArgs& args) {
  if (args.m <= 0 || args.n <= 0) return;
  TDM_CHECK(GemmKernelRuns(kernel), "GemmWith: kernel {} cannot run here", GemmKernelName(kernel));
  Dispatch(kernel, args);
}

}  // namespace tdm::common
