#pragma once
// The elementwise passes of a learner update, as one table of functions per ISA (the
// dispatch is in common/elementwise.h). Plain data with no library includes but <cstdint>
// (typedefs only), so the files compiled for AVX2 and AVX-512 can include it: see
// common/gemm_kernels.h for why those files must not instantiate library templates.
//
// Every function reads and writes `n` floats (or `rows` x `cols`) through raw pointers the
// caller owns; outputs may alias inputs only where the comment says so. Pure; reentrant.

#include <cstdint>

namespace tdm::common {

// The per-step constants of Adam's update (common/adam.h), precomputed in double.
struct AdamCoefficients {
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float step_size = 1e-3f;                 // lr / (1 - beta1^t)
  float inv_sqrt_bias_correction2 = 1.0f;  // 1 / sqrt(1 - beta2^t)
  float eps = 1e-8f;
};

struct ElementwiseKernels {
  const char* name = "";  // "generic", "avx2", "avx512" (as GemmKernelName)

  // m <- beta1 m + (1 - beta1) g; v <- beta2 v + (1 - beta2) g^2;
  // params <- params - step_size m / (sqrt(v) inv_sqrt_bias_correction2 + eps).
  void (*adam_step)(const AdamCoefficients& c, const float* grad, int64_t n, float* params, float* m,
                    float* v) = nullptr;
  // target <- polyak target + (1 - polyak) source.
  void (*polyak_average)(const float* source, float polyak, int64_t n, float* target) = nullptr;

  // x <- softplus(x) = log(1 + e^x), in place.
  void (*softplus_forward)(float* x, int64_t n) = nullptr;
  // delta <- delta * softplus'(z), given h = softplus(z): softplus'(z) = sigmoid(z) = 1 - e^-h.
  void (*softplus_backward)(const float* h, int64_t n, float* delta) = nullptr;
  // y <- tanh(z); y may be z.
  void (*tanh_forward)(const float* z, int64_t n, float* y) = nullptr;
  // dz <- dy (1 - y^2), given y = tanh(z); dz may be dy.
  void (*tanh_backward)(const float* y, const float* dy, int64_t n, float* dz) = nullptr;

  // The mean Huber loss of d = prediction - target over n elements (0 when n is 0),
  //   mean(|d| <= delta ? d^2 / 2 : delta (|d| - delta / 2)),
  // summed in double; writes its gradient grad = clamp(d, -delta, delta) / n.
  double (*huber_loss)(const float* prediction, const float* target, int64_t n, float delta, float* grad) = nullptr;
  // sums[i] = sum over j of x[i + j rows] (a bias gradient: column-major (rows x cols) summed
  // over the batch), adding the columns in order.
  void (*sum_columns)(const float* x, int64_t rows, int64_t cols, float* sums) = nullptr;
  // Whether every one of the n floats is finite (no NaN, no +-inf); true for n = 0. Reads all
  // of them (no early exit, so it vectorises); a gradient check per update.
  bool (*all_finite)(const float* x, int64_t n) = nullptr;
};

namespace elementwise_internal {

// The same loops (common/elementwise_loops.h) compiled three times: at the build's baseline
// ISA, and for AVX2 + FMA and AVX-512 (only where TDM_GEMM_X86_KERNELS is defined).
extern const ElementwiseKernels kGenericKernels;
extern const ElementwiseKernels kAvx2Kernels;
extern const ElementwiseKernels kAvx512Kernels;

}  // namespace elementwise_internal
}  // namespace tdm::common
