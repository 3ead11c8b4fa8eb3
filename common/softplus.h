#pragma once
// softplus(u) = log(1 + e^u) = max(u, 0) + log1p(e^-|u|), in place over n floats, for the
// networks' softplus layers. Eigen's float log1p costs ~2 ns per value here (most of a
// softplus critic's elementwise time); this form takes ~0.6 ns: Eigen's vectorised exp, then
// log1p(t) = 2 atanh(t / (2 + t)) as its odd series in z = t / (2 + t) <= 1/3 through z^15
// (truncation < 2e-8), a loop the compiler vectorises. Max relative error 3e-7 over
// |u| <= 8 against double precision (Eigen's log1p path: 2e-7).
// Pure; thread-safe.

#include <cstdint>

#include <Eigen/Core>

namespace tdm::common {

inline void SoftplusInPlace(float* data, int64_t n) {
  // per chunk: t = e^-|u| into a stack buffer, then u <- max(u, 0) + log1p(t); NaN stays NaN,
  // +inf stays +inf, -inf gives 0
  constexpr int64_t kChunk = 1024;
  alignas(64) float t[kChunk];
  for (int64_t begin = 0; begin < n; begin += kChunk) {
    const int64_t len = n - begin < kChunk ? n - begin : kChunk;
    float* u = data + begin;
    Eigen::Map<Eigen::ArrayXf>(t, len) = (-Eigen::Map<const Eigen::ArrayXf>(u, len).abs()).exp();
    for (int64_t i = 0; i < len; ++i) {
      const float z = t[i] / (2.0f + t[i]);
      const float z2 = z * z;
      float p = 1.0f / 15;
      p = p * z2 + 1.0f / 13;
      p = p * z2 + 1.0f / 11;
      p = p * z2 + 1.0f / 9;
      p = p * z2 + 1.0f / 7;
      p = p * z2 + 1.0f / 5;
      p = p * z2 + 1.0f / 3;
      p = p * z2 + 1.0f;
      const float x = u[i];
      u[i] = (x > 0.0f ? x : 0.0f) + 2.0f * z * p;
    }
  }
}

}  // namespace tdm::common
