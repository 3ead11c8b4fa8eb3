#pragma once
// The elementwise passes behind common/elementwise_kernels.h, written once as plain loops over
// floats and compiled once per ISA: elementwise_generic.cc (baseline ISA), elementwise_avx2.cc
// and elementwise_avx512.cc (their ISA's flags). The compiler vectorises each loop at the
// width its file targets, so the three copies differ only in vector width. Everything here has
// internal linkage (the unnamed namespace), so each of those files gets its own copy compiled
// for its ISA and the linker never swaps one for another. Include it from nowhere else.
//
// Only builtins (no <cmath>, no Eigen): the transcendental functions are our own, because
// libm's are scalar calls that stop the loops from vectorising. The three files are compiled
// with -ffp-contract=off and -fno-trapping-math (common/CMakeLists.txt): every copy rounds each
// operation alike, so the three agree bit for bit, and the selects vectorise.
//
// Accuracy against double precision, as bounds the sweeps in tests/common/elementwise_test.cc
// check (their measured maxima in brackets; Exp is internal, checked through the other three):
//   Exp(x)      relative 2e-7 [1.0e-7] where e^x is a normal float; within one denormal step
//               (1.4e-45) below; 0 below e^-104, +inf above FLT_MAX (x > 88.7228).
//   Tanh(x)     relative 2.5e-7 [1.5e-7] for every finite x, denormals included; exactly +-1
//               for |x| >= 9.1 and +-inf; odd, so the sign of zero is kept; NaN stays NaN.
//   Softplus(x) relative 4e-7 [2.5e-7] where the result is a normal float (x >= -87.3); within
//               one denormal step below; +inf -> +inf, -inf -> 0, NaN -> NaN.
//   sigmoid from h = softplus(z), as -expm1(-h): relative 2.5e-7 [0.94e-7] for every h >= 0,
//               with no cancellation as h -> 0.

#include <cstdint>

#include "common/elementwise_kernels.h"

namespace tdm::common::elementwise_internal {
namespace {

inline int32_t BitsOf(float x) { return __builtin_bit_cast(int32_t, x); }

// 2^k for k in [-126, 127], built from its exponent bits. Unsigned arithmetic: k may be any
// value when the caller's input was NaN (the result is then discarded by a NaN product).
inline float PowerOfTwo(int32_t k) { return __builtin_bit_cast(float, (static_cast<uint32_t>(k) + 127u) << 23); }

// e^x for float x. Range reduction e^x = 2^n e^r with n = round(x / ln 2), |r| <= ln 2 / 2,
// r computed with ln 2 split in two (the high part has 16 significant bits, so n * high is
// exact for |n| <= 256); e^r as its Taylor series through r^7 (truncation < 7e-9 relative).
inline float Exp(float x) {
  // past these ends e^x is 0 (below half the smallest denormal) or +inf; NaN compares false
  // and passes through both
  x = x < -104.0f ? -104.0f : x;
  x = x > 88.8f ? 88.8f : x;
  // adding 1.5 * 2^23 rounds x / ln 2 to the nearest integer n and leaves n in the low bits
  constexpr float kRoundShift = 12582912.0f;
  constexpr float kLog2e = 1.44269504088896341f;
  constexpr float kLn2High = 0.693145751953125f;      // 45426 / 2^16
  constexpr float kLn2Low = 1.42860682028622680e-6f;  // ln 2 - kLn2High
  const float shifted = x * kLog2e + kRoundShift;
  const float n = shifted - kRoundShift;
  const int32_t n_bits = BitsOf(shifted) - BitsOf(kRoundShift);
  const float r = (x - n * kLn2High) - n * kLn2Low;
  float p = 1.0f / 5040;
  p = p * r + 1.0f / 720;
  p = p * r + 1.0f / 120;
  p = p * r + 1.0f / 24;
  p = p * r + 1.0f / 6;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  // 2^n in two normal halves (n is in [-150, 128]): a denormal result is rounded only once,
  // by the last product, and 2^128 overflows to +inf there as it should
  const int32_t half = n_bits / 2;
  return p * PowerOfTwo(half) * PowerOfTwo(n_bits - half);
}

// e^x - 1 without the cancellation of Exp(x) - 1 near 0: below |x| = 1/2 the Taylor series
// through x^8 (truncation < 1.3e-8 relative); above, the subtraction loses under one bit.
inline float Expm1(float x) {
  float p = 1.0f / 40320;
  p = p * x + 1.0f / 5040;
  p = p * x + 1.0f / 720;
  p = p * x + 1.0f / 120;
  p = p * x + 1.0f / 24;
  p = p * x + 1.0f / 6;
  p = p * x + 0.5f;
  const float series = x + x * (x * p);
  const float through_exp = Exp(x) - 1.0f;
  return __builtin_fabsf(x) < 0.5f ? series : through_exp;
}

// log(1 + t) for t in [0, 1]: log1p(t) = 2 atanh(z) with z = t / (2 + t) <= 1/3, as the odd
// series 2 (z + z^3/3 + ... + z^15/15) (truncation < 2e-8). Written around 2z = t (2 / (2 + t))
// so that a denormal t comes back exact (t / 2 would drop its last bit).
inline float Log1pUnit(float t) {
  const float two_z = t * (2.0f / (2.0f + t));
  const float z2 = 0.25f * two_z * two_z;
  float p = 1.0f / 15;
  p = p * z2 + 1.0f / 13;
  p = p * z2 + 1.0f / 11;
  p = p * z2 + 1.0f / 9;
  p = p * z2 + 1.0f / 7;
  p = p * z2 + 1.0f / 5;
  p = p * z2 + 1.0f / 3;
  p = p * z2 + 1.0f;
  return two_z * p;
}

// softplus(x) = max(x, 0) + log1p(e^-|x|): no overflow for large x, and for very negative x
// the result is e^x itself (log1p(t) = t to float precision there).
inline float Softplus(float x) {
  const float positive_part = x > 0.0f ? x : 0.0f;
  return positive_part + Log1pUnit(Exp(-__builtin_fabsf(x)));
}

// tanh(x) = sign(x) tanh(|x|). Below |x| = 1/2 the Taylor series through x^15 (truncation
// < 9e-9 relative); above, (1 - e^-2|x|) / (1 + e^-2|x|), where 1 - e^-2|x| >= 0.63 loses
// under one bit to cancellation.
inline float Tanh(float x) {
  const float a = __builtin_fabsf(x);
  const float a2 = a * a;
  float p = -929569.0f / 638512875;
  p = p * a2 + 21844.0f / 6081075;
  p = p * a2 - 1382.0f / 155925;
  p = p * a2 + 62.0f / 2835;
  p = p * a2 - 17.0f / 315;
  p = p * a2 + 2.0f / 15;
  p = p * a2 - 1.0f / 3;
  const float series = a + a * (a2 * p);
  const float e = Exp(-2.0f * a);
  const float through_exp = (1.0f - e) / (1.0f + e);
  return __builtin_copysignf(a < 0.5f ? series : through_exp, x);
}

void AdamStep(const AdamCoefficients& c, const float* grad, int64_t n, float* params, float* m, float* v) {
  const float b1 = c.beta1, b2 = c.beta2, step = c.step_size, scale = c.inv_sqrt_bias_correction2, eps = c.eps;
  for (int64_t i = 0; i < n; ++i) {
    const float g = grad[i];
    const float mi = b1 * m[i] + (1.0f - b1) * g;
    const float vi = b2 * v[i] + (1.0f - b2) * g * g;
    m[i] = mi;
    v[i] = vi;
    params[i] -= step * mi / (__builtin_sqrtf(vi) * scale + eps);
  }
}

void PolyakAverage(const float* source, float polyak, int64_t n, float* target) {
  for (int64_t i = 0; i < n; ++i) target[i] = polyak * target[i] + (1.0f - polyak) * source[i];
}

void SoftplusForward(float* x, int64_t n) {
  for (int64_t i = 0; i < n; ++i) x[i] = Softplus(x[i]);
}

void SoftplusBackward(const float* h, int64_t n, float* delta) {
  // sigmoid(z) = 1 - e^-h = -expm1(-h): accurate as h -> 0, where 1 - e^-h would cancel
  for (int64_t i = 0; i < n; ++i) delta[i] *= -Expm1(-h[i]);
}

void TanhForward(const float* z, int64_t n, float* y) {
  for (int64_t i = 0; i < n; ++i) y[i] = Tanh(z[i]);
}

void TanhBackward(const float* y, const float* dy, int64_t n, float* dz) {
  for (int64_t i = 0; i < n; ++i) dz[i] = dy[i] * (1.0f - y[i] * y[i]);
}

double HuberLoss(const float* prediction, const float* target, int64_t n, float delta, float* grad) {
  if (n == 0) return 0.0;  // the mean of nothing, rather than 0 / 0
  const float count = static_cast<float>(n);
  for (int64_t i = 0; i < n; ++i) {
    const float d = prediction[i] - target[i];
    const float clamped = d < -delta ? -delta : (d > delta ? delta : d);
    grad[i] = clamped / count;
  }
  // the loss in double, in a fixed number of interleaved partial sums: vectorisable without
  // reassociation, and the same order (so the same sum) at every vector width
  constexpr int kLanes = 16;
  double lanes[kLanes] = {};
  const int64_t full = n / kLanes * kLanes;
  for (int64_t i0 = 0; i0 < full; i0 += kLanes) {
    for (int j = 0; j < kLanes; ++j) {
      const float d = prediction[i0 + j] - target[i0 + j];
      const float a = __builtin_fabsf(d);
      lanes[j] += static_cast<double>(a <= delta ? 0.5f * d * d : delta * (a - 0.5f * delta));
    }
  }
  for (int64_t i = full; i < n; ++i) {
    const float d = prediction[i] - target[i];
    const float a = __builtin_fabsf(d);
    lanes[i - full] += static_cast<double>(a <= delta ? 0.5f * d * d : delta * (a - 0.5f * delta));
  }
  double sum = 0;
  for (double lane : lanes) sum += lane;
  return sum / static_cast<double>(n);
}

void SumColumns(const float* x, int64_t rows, int64_t cols, float* sums) {
  for (int64_t i = 0; i < rows; ++i) sums[i] = 0.0f;
  for (int64_t j = 0; j < cols; ++j) {
    const float* column = x + j * rows;
    for (int64_t i = 0; i < rows; ++i) sums[i] += column[i];
  }
}

bool AllFinite(const float* x, int64_t n) {
  // a float is NaN or +-inf exactly when its exponent bits are all ones; OR the verdicts in an
  // integer (Eigen's allFinite stops at the first bad value, which keeps it scalar)
  constexpr uint32_t kExponent = 0x7f800000u;
  uint32_t bad = 0;
  for (int64_t i = 0; i < n; ++i) bad |= (__builtin_bit_cast(uint32_t, x[i]) & kExponent) == kExponent ? 1u : 0u;
  return bad == 0;
}

// The table of this translation unit's copies.
constexpr ElementwiseKernels LoopKernels(const char* name) {
  ElementwiseKernels k;
  k.name = name;
  k.adam_step = &AdamStep;
  k.polyak_average = &PolyakAverage;
  k.softplus_forward = &SoftplusForward;
  k.softplus_backward = &SoftplusBackward;
  k.tanh_forward = &TanhForward;
  k.tanh_backward = &TanhBackward;
  k.huber_loss = &HuberLoss;
  k.sum_columns = &SumColumns;
  k.all_finite = &AllFinite;
  return k;
}

}  // namespace
}  // namespace tdm::common::elementwise_internal
