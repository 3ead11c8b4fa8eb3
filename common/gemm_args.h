#pragma once
// The arguments of one GEMM (common/gemm.h). Plain data with no library includes, so the
// ISA-specific kernels (common/gemm_kernels.h) can include it.
//   C = op(A) * op(B)  [+ bias per row]  [ReLU | ReLU-mask]
// All matrices are column-major with leading dimensions (Eigen's default layout).

namespace tdm::common {

enum class GemmEpilogue {
  kNone,      // C = AB
  kBias,      // C = AB + bias (bias has m entries)
  kBiasRelu,  // C = max(AB + bias, 0)
  kReluMask,  // C = (mask > 0) ? AB : 0, mask laid out like C with leading dim ldm
};

struct GemmArgs {
  int m = 0, n = 0, k = 0;
  const float* a = nullptr;
  int lda = 0;
  bool transpose_a = false;  // op(A) = A^T: A is stored (k x m)
  const float* b = nullptr;
  int ldb = 0;
  bool transpose_b = false;  // op(B) = B^T: B is stored (n x k)
  float* c = nullptr;
  int ldc = 0;
  GemmEpilogue epilogue = GemmEpilogue::kNone;
  const float* bias = nullptr;  // kBias, kBiasRelu
  const float* mask = nullptr;  // kReluMask
  int ldm = 0;
};

}  // namespace tdm::common
