#pragma once
// Single-threaded float32 GEMM for the MLP's shapes (m, k ~ 300, n = batch 64..10,000),
// with the elementwise work that follows each product fused into its store:
//   C = op(A) * op(B)  [+ bias per row]  [ReLU | ReLU-mask]
// All matrices are column-major with leading dimensions (Eigen's default layout).
//
// With AVX-512 (built with -march=native on these machines) it runs a register-blocked
// kernel: 32-row panels of op(A) packed contiguous, 32 x 12 tiles of C in 24 zmm
// accumulators, op(B) read by broadcast in place. Otherwise it falls back to Eigen.
// Reentrant; each thread uses its own packing buffer.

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

void Gemm(const GemmArgs& args);

// True when the AVX-512 kernel is compiled in (else Gemm uses Eigen).
bool GemmHasAvx512Kernel();

}  // namespace tdm::common
