// The bf16 planner kernels (AVX-512 BF16: vdpbf16ps); see bf16_gemm_kernel.h.
#include <immintrin.h>

#include <cstdint>
#include <cstring>

#include "planner/bf16_gemm_kernel.h"

namespace tdm::planner::bf16_internal {
namespace {

constexpr int kColumns = 12;  // columns per register tile (kBf16Columns)
constexpr int kRows = 32;     // rows per register tile (kBf16Rows)

// One 32 x 12 tile: acc = W[panel] x[:, col0 .. col0 + 11], then bias, ReLU and the store.
template <bool kToBf16>
void Tile(const uint16_t* w_panel, int pairs, int m, const uint16_t* x, int col0, const float* bias, bool relu,
          uint16_t* out_bf16, float* out_f32, int ldo, int row0) {
  __m512 acc[2][kColumns];
  for (int h = 0; h < 2; ++h) {
    for (int j = 0; j < kColumns; ++j) acc[h][j] = _mm512_setzero_ps();
  }
  const int k_pad = 2 * pairs;
  const uint16_t* xcol[kColumns];
  for (int j = 0; j < kColumns; ++j) xcol[j] = x + static_cast<size_t>(col0 + j) * k_pad;
  for (int q = 0; q < pairs; ++q) {
    const __m512bh a0 = (__m512bh)_mm512_loadu_si512(w_panel + q * 64);
    const __m512bh a1 = (__m512bh)_mm512_loadu_si512(w_panel + q * 64 + 32);
#pragma GCC unroll 12
    for (int j = 0; j < kColumns; ++j) {
      int32_t pair;  // (x[2q], x[2q + 1]) of column j; memcpy keeps the aliasing rules
      std::memcpy(&pair, xcol[j] + 2 * q, sizeof(pair));
      const __m512bh b = (__m512bh)_mm512_set1_epi32(pair);
      acc[0][j] = _mm512_dpbf16_ps(acc[0][j], a0, b);
      acc[1][j] = _mm512_dpbf16_ps(acc[1][j], a1, b);
    }
  }
  const __m512 b0 = _mm512_loadu_ps(bias + row0), b1 = _mm512_loadu_ps(bias + row0 + 16);
  const __m512 zero = _mm512_setzero_ps();
  for (int j = 0; j < kColumns; ++j) {
    __m512 v0 = _mm512_add_ps(acc[0][j], b0), v1 = _mm512_add_ps(acc[1][j], b1);
    if (relu) {
      v0 = _mm512_max_ps(v0, zero);
      v1 = _mm512_max_ps(v1, zero);
    }
    const int col = col0 + j;
    if (kToBf16) {
      uint16_t* dst = out_bf16 + static_cast<size_t>(col) * ldo + row0;
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), (__m256i)_mm512_cvtneps_pbh(v0));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + 16), (__m256i)_mm512_cvtneps_pbh(v1));
    } else {
      float* dst = out_f32 + static_cast<size_t>(col) * ldo + row0;
      const int left0 = m - row0, left1 = m - row0 - 16;
      if (left0 > 0) _mm512_mask_storeu_ps(dst, left0 >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << left0) - 1), v0);
      if (left1 > 0) {
        _mm512_mask_storeu_ps(dst + 16, left1 >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << left1) - 1), v1);
      }
    }
  }
}

}  // namespace

int64_t ToBf16Avx512(const float* in, uint16_t* out, int64_t n) {
  int64_t i = 0;
  for (; i + 16 <= n; i += 16) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + i), (__m256i)_mm512_cvtneps_pbh(_mm512_loadu_ps(in + i)));
  }
  return i;
}

void Bf16ForwardAvx512(const uint16_t* w, int panels, int pairs, int m, const uint16_t* x, int n, const float* bias,
                       bool relu, uint16_t* out_bf16, float* out_f32, int ldo) {
  for (int col0 = 0; col0 < n; col0 += kColumns) {
    for (int p = 0; p < panels; ++p) {
      const uint16_t* w_panel = w + static_cast<size_t>(p) * pairs * 64;
      if (out_bf16 != nullptr) {
        Tile<true>(w_panel, pairs, m, x, col0, bias, relu, out_bf16, nullptr, ldo, p * kRows);
      } else {
        Tile<false>(w_panel, pairs, m, x, col0, bias, relu, nullptr, out_f32, ldo, p * kRows);
      }
    }
  }
}

}  // namespace tdm::planner::bf16_internal
