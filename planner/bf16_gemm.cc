#include "planner/bf16_gemm.h"

#include <algorithm>
#include <cstring>

#include "common/check.h"
#include "planner/bf16_gemm_kernel.h"

namespace tdm::planner {

bool Bf16GemmAvailable() {
#ifdef TDM_BF16_KERNEL
  // compiled in (any x86-64 build), and this CPU has it
  static const bool available = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bf16");
  return available;
#else
  return false;
#endif
}

uint16_t ToBf16(float value) {
  uint32_t bits;
  std::memcpy(&bits, &value, 4);
  if ((bits & 0x7F800000u) == 0x7F800000u && (bits & 0x007FFFFFu) != 0)
    return static_cast<uint16_t>((bits >> 16) | 0x40);
  bits += 0x7FFFu + ((bits >> 16) & 1u);
  return static_cast<uint16_t>(bits >> 16);
}

void ToBf16(const float* in, uint16_t* out, int64_t n) {
  int64_t i = 0;
#ifdef TDM_BF16_KERNEL
  if (Bf16GemmAvailable()) i = bf16_internal::ToBf16Avx512(in, out, n);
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

void Bf16Forward(const Bf16Layer& layer, const uint16_t* x, int n, const float* bias, Bf16Epilogue epilogue,
                 uint16_t* out) {
  TDM_CHECK(n % kBf16Columns == 0, "Bf16Forward: n = {} is not a multiple of {}", n, kBf16Columns);
  TDM_CHECK(Bf16GemmAvailable(), "Bf16Forward: this CPU (or build) has no AVX-512 BF16");
#ifdef TDM_BF16_KERNEL
  bf16_internal::Bf16ForwardAvx512(layer.w.data(), layer.m_pad / kBf16Rows, layer.k_pad / 2, layer.m, x, n, bias,
                                   epilogue == Bf16Epilogue::kBiasRelu, out, nullptr, layer.m_pad);
#else
  (void)layer, (void)x, (void)bias, (void)epilogue, (void)out;
#endif
}

void Bf16ForwardF32(const Bf16Layer& layer, const uint16_t* x, int n, const float* bias, Bf16Epilogue epilogue,
                    float* out, int ldo) {
  TDM_CHECK(n % kBf16Columns == 0, "Bf16ForwardF32: n = {} is not a multiple of {}", n, kBf16Columns);
  TDM_CHECK(Bf16GemmAvailable(), "Bf16ForwardF32: this CPU (or build) has no AVX-512 BF16");
#ifdef TDM_BF16_KERNEL
  bf16_internal::Bf16ForwardAvx512(layer.w.data(), layer.m_pad / kBf16Rows, layer.k_pad / 2, layer.m, x, n, bias,
                                   epilogue == Bf16Epilogue::kBiasRelu, nullptr, out, ldo);
#else
  (void)layer, (void)x, (void)bias, (void)epilogue, (void)out, (void)ldo;
#endif
}

}  // namespace tdm::planner
