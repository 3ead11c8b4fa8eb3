#pragma once
// A bf16 inference GEMM for the planner's layers (AVX-512 BF16: vdpbf16ps, two bf16 products
// per fp32 lane per instruction, so about twice the fp32 FMA rate; bench/RESULTS.md section 6
// has the measured rates). Weights are packed once per weights version; activations travel between layers
// as bf16 (8-bit mantissa, ~0.4% relative error per value), accumulation is fp32.
//   out = epilogue(W x + bias)
// x is column-major bf16 with an even number of rows (pairs along k are what one lane
// multiplies), columns are candidates; n must be a multiple of kBf16Columns.
// Pure functions over caller-owned buffers; reentrant.

#include <cstdint>
#include <vector>

namespace tdm::planner {

inline constexpr int kBf16Columns = 12;  // columns per register tile
inline constexpr int kBf16Rows = 32;     // rows per register tile

// True when the kernel is compiled in (every x86-64 build, whatever its baseline ISA) and the
// CPU running it has AVX-512 BF16 (then the kernels below run; otherwise do not call them).
bool Bf16GemmAvailable();

// Rounds fp32 to bf16 (round to nearest even; NaN stays NaN).
uint16_t ToBf16(float value);
float FromBf16(uint16_t value);
// out[i] = ToBf16(in[i]) for n values (vectorised when the kernel is compiled in).
void ToBf16(const float* in, uint16_t* out, int64_t n);

// One layer's weights, packed: rows padded to a multiple of 32, k to a multiple of 2.
struct Bf16Layer {
  int m = 0, k = 0;          // real rows (outputs) and columns (inputs)
  int m_pad = 0, k_pad = 0;  // padded
  std::vector<uint16_t> w;   // [panel][k pair][half][16 lanes][2]
};

// Packs the (m x k) column-major fp32 matrix at `a` with leading dimension `lda`; k_pad is
// at least `min_k_pad` (columns past k are zero), so the layer can read an input whose rows
// were padded by the layer before it.
Bf16Layer PackBf16(const float* a, int lda, int m, int k, int min_k_pad = 0);

enum class Bf16Epilogue { kBias, kBiasRelu };

// out_bf16 (m_pad x n, leading dim m_pad; padded rows hold epilogue(0 + bias_pad) = 0 when
// bias is zero-padded) = epilogue(W x + bias). `bias` has m_pad entries. x: (k_pad x n), ld k_pad.
void Bf16Forward(const Bf16Layer& layer, const uint16_t* x, int n, const float* bias, Bf16Epilogue epilogue,
                 uint16_t* out_bf16);
// The same with an fp32 result of the real rows only: out (m x n), leading dim ldo.
void Bf16ForwardF32(const Bf16Layer& layer, const uint16_t* x, int n, const float* bias, Bf16Epilogue epilogue,
                    float* out, int ldo);

}  // namespace tdm::planner
