#include "planner/bf16_gemm.h"

#include <algorithm>
#include <cstring>

#include "common/check.h"

#if defined(__AVX512BF16__) && defined(__AVX512F__)
#include <immintrin.h>
#define TDM_HAVE_BF16 1
#endif

namespace tdm::planner {

bool Bf16GemmAvailable() {
#ifdef TDM_HAVE_BF16
  // compiled in, and this CPU has it (a binary may be copied to an older machine)
  return __builtin_cpu_supports("avx512bf16");
#else
  return false;
#endif
}

uint16_t ToBf16(float value) {
  uint32_t bits;
  std::memcpy(&bits, &value, 4);
  if ((bits & 0x7F800000u) == 0x7F800000u && (bits & 0x007FFFFFu) != 0) return static_cast<uint16_t>((bits >> 16) | 0x40);
  bits += 0x7FFFu + ((bits >> 16) & 1u);
  return static_cast<uint16_t>(bits >> 16);
}

void ToBf16(const float* in, uint16_t* out, int64_t n) {
  int64_t i = 0;
#ifdef TDM_HAVE_BF16
  for (; i + 16 <= n; i += 16) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + i), (__m256i)_mm512_cvtneps_pbh(_mm512_loadu_ps(in + i)));
  }
#endif
  for (; i < n; ++i) out[i] = ToBf16(in[i]);
}

float FromBf16(uint16_t value) {
  const uint32_t bits = static_cast<uint32_t>(value) << 16;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

Bf16Layer PackBf16(const float* a, int lda, int m, int k, int min_k_pad) {
  Bf16Layer layer;
  layer.m = m;
  layer.k = k;
  layer.m_pad = (m + kBf16Rows - 1) / kBf16Rows * kBf16Rows;
  layer.k_pad = (std::max(k, min_k_pad) + 1) / 2 * 2;
  const int panels = layer.m_pad / kBf16Rows, pairs = layer.k_pad / 2;
  layer.w.assign(static_cast<size_t>(panels) * pairs * 64, 0);
  for (int p = 0; p < panels; ++p) {
    for (int q = 0; q < pairs; ++q) {
      uint16_t* dst = layer.w.data() + (static_cast<size_t>(p) * pairs + q) * 64;
      for (int h = 0; h < 2; ++h) {
        for (int lane = 0; lane < 16; ++lane) {
          const int row = p * kBf16Rows + h * 16 + lane;
          for (int j = 0; j < 2; ++j) {
            const int col = 2 * q + j;
            const float v = (row < m && col < k) ? a[static_cast<size_t>(col) * lda + row] : 0.0f;
            dst[h * 32 + lane * 2 + j] = ToBf16(v);
          }
        }
      }
    }
  }
  return layer;
}

#ifdef TDM_HAVE_BF16
namespace {

// One 32 x 12 tile: acc = W[panel] x[:, col0 .. col0 + 11].
template <typename Store>
inline void Tile(const Bf16Layer& layer, int panel, const uint16_t* x, int col0, const float* bias,
                 Bf16Epilogue epilogue, Store store) {
  __m512 acc[2][kBf16Columns];
  for (int h = 0; h < 2; ++h) {
    for (int j = 0; j < kBf16Columns; ++j) acc[h][j] = _mm512_setzero_ps();
  }
  const int pairs = layer.k_pad / 2;
  const uint16_t* w = layer.w.data() + static_cast<size_t>(panel) * pairs * 64;
  const uint16_t* xcol[kBf16Columns];
  for (int j = 0; j < kBf16Columns; ++j) xcol[j] = x + static_cast<size_t>(col0 + j) * layer.k_pad;
  for (int q = 0; q < pairs; ++q) {
    const __m512bh a0 = (__m512bh)_mm512_loadu_si512(w + q * 64);
    const __m512bh a1 = (__m512bh)_mm512_loadu_si512(w + q * 64 + 32);
#pragma GCC unroll 12
    for (int j = 0; j < kBf16Columns; ++j) {
      int32_t pair;  // (x[2q], x[2q + 1]) of column j; memcpy keeps the aliasing rules
      std::memcpy(&pair, xcol[j] + 2 * q, sizeof(pair));
      const __m512bh b = (__m512bh)_mm512_set1_epi32(pair);
      acc[0][j] = _mm512_dpbf16_ps(acc[0][j], a0, b);
      acc[1][j] = _mm512_dpbf16_ps(acc[1][j], a1, b);
    }
  }
  const __m512 b0 = _mm512_loadu_ps(bias + panel * kBf16Rows), b1 = _mm512_loadu_ps(bias + panel * kBf16Rows + 16);
  const __m512 zero = _mm512_setzero_ps();
  for (int j = 0; j < kBf16Columns; ++j) {
    __m512 v0 = _mm512_add_ps(acc[0][j], b0), v1 = _mm512_add_ps(acc[1][j], b1);
    if (epilogue == Bf16Epilogue::kBiasRelu) {
      v0 = _mm512_max_ps(v0, zero);
      v1 = _mm512_max_ps(v1, zero);
    }
    store(col0 + j, panel * kBf16Rows, v0, v1);
  }
}

}  // namespace
#endif

void Bf16Forward(const Bf16Layer& layer, const uint16_t* x, int n, const float* bias, Bf16Epilogue epilogue,
                 uint16_t* out) {
  TDM_CHECK(n % kBf16Columns == 0, "Bf16Forward: n = {} is not a multiple of {}", n, kBf16Columns);
#ifdef TDM_HAVE_BF16
  const int ldo = layer.m_pad;
  auto store = [out, ldo](int col, int row, __m512 v0, __m512 v1) {
    uint16_t* dst = out + static_cast<size_t>(col) * ldo + row;
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), (__m256i)_mm512_cvtneps_pbh(v0));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + 16), (__m256i)_mm512_cvtneps_pbh(v1));
  };
  const int panels = layer.m_pad / kBf16Rows;
  for (int col0 = 0; col0 < n; col0 += kBf16Columns) {
    for (int p = 0; p < panels; ++p) Tile(layer, p, x, col0, bias, epilogue, store);
  }
#else
  (void)layer, (void)x, (void)bias, (void)epilogue, (void)out;
  TDM_CHECK(false, "Bf16Forward: built without AVX-512 BF16");
#endif
}

void Bf16ForwardF32(const Bf16Layer& layer, const uint16_t* x, int n, const float* bias, Bf16Epilogue epilogue,
                    float* out, int ldo) {
  TDM_CHECK(n % kBf16Columns == 0, "Bf16ForwardF32: n = {} is not a multiple of {}", n, kBf16Columns);
#ifdef TDM_HAVE_BF16
  const int m = layer.m;
  auto store = [out, ldo, m](int col, int row, __m512 v0, __m512 v1) {
    float* dst = out + static_cast<size_t>(col) * ldo + row;
    const int left0 = m - row, left1 = m - row - 16;
    if (left0 > 0) _mm512_mask_storeu_ps(dst, left0 >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << left0) - 1), v0);
    if (left1 > 0) {
      _mm512_mask_storeu_ps(dst + 16, left1 >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << left1) - 1), v1);
    }
  };
  const int panels = layer.m_pad / kBf16Rows;
  for (int col0 = 0; col0 < n; col0 += kBf16Columns) {
    for (int p = 0; p < panels; ++p) Tile(layer, p, x, col0, bias, epilogue, store);
  }
#else
  (void)layer, (void)x, (void)bias, (void)epilogue, (void)out, (void)ldo;
  TDM_CHECK(false, "Bf16ForwardF32: built without AVX-512 BF16");
#endif
}

}  // namespace tdm::planner
