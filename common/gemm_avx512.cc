// The AVX-512 GEMM kernel (compiled with -mavx512f -mfma; see gemm_kernels.h for why this
// file includes nothing else): 32-row panels of op(A) packed contiguous, 32 x 12 tiles of C
// in 24 zmm accumulators, op(B) read by broadcast in place, the epilogue fused into the store.
#include <immintrin.h>

#include "common/gemm_kernels.h"

namespace tdm::common::gemm_internal {
namespace {

int Min(int a, int b) { return a < b ? a : b; }
int Clamp16(int v) { return v < 0 ? 0 : v > 16 ? 16 : v; }

constexpr int kRows = 32;  // rows of C per tile: two zmm
constexpr int kCols = 12;  // columns of C per tile: 24 accumulators

// Row masks of a 32-row block with `rows` valid rows: lanes 0-15 and 16-31.
__mmask16 LowMask(int rows) { return rows >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << rows) - 1); }
__mmask16 HighMask(int rows) {
  return rows >= 32 ? __mmask16(0xFFFF) : rows > 16 ? __mmask16((1u << (rows - 16)) - 1) : 0;
}

// In-register transpose of a 16 x 16 block: r[i][j] -> r[j][i].
void Transpose16(__m512 r[16]) {
  __m512 t[16], u[16];
  // interleave pairs of rows within 128-bit lanes
  for (int i = 0; i < 16; i += 2) {
    t[i] = _mm512_unpacklo_ps(r[i], r[i + 1]);
    t[i + 1] = _mm512_unpackhi_ps(r[i], r[i + 1]);
  }
  // 4 x 4 blocks within lanes: u[4q + c] holds columns c, c+4, c+8, c+12 of rows 4q..4q+3
  for (int q = 0; q < 4; ++q) {
    const __m512 lo_a = t[4 * q], hi_a = t[4 * q + 1], lo_b = t[4 * q + 2], hi_b = t[4 * q + 3];
    u[4 * q + 0] = _mm512_shuffle_ps(lo_a, lo_b, _MM_SHUFFLE(1, 0, 1, 0));
    u[4 * q + 1] = _mm512_shuffle_ps(lo_a, lo_b, _MM_SHUFFLE(3, 2, 3, 2));
    u[4 * q + 2] = _mm512_shuffle_ps(hi_a, hi_b, _MM_SHUFFLE(1, 0, 1, 0));
    u[4 * q + 3] = _mm512_shuffle_ps(hi_a, hi_b, _MM_SHUFFLE(3, 2, 3, 2));
  }
  // gather the 128-bit lanes: column c lives in lane (c / 4) of u[4q + c % 4]
  for (int c = 0; c < 4; ++c) {
    const __m512 v0 = _mm512_shuffle_f32x4(u[c], u[4 + c], 0x88);       // cols c, c+8: rows 0-7
    const __m512 v1 = _mm512_shuffle_f32x4(u[c], u[4 + c], 0xdd);       // cols c+4, c+12: rows 0-7
    const __m512 v2 = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0x88);  // cols c, c+8: rows 8-15
    const __m512 v3 = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0xdd);  // cols c+4, c+12: rows 8-15
    r[c] = _mm512_shuffle_f32x4(v0, v2, 0x88);
    r[c + 8] = _mm512_shuffle_f32x4(v0, v2, 0xdd);
    r[c + 4] = _mm512_shuffle_f32x4(v1, v3, 0x88);
    r[c + 12] = _mm512_shuffle_f32x4(v1, v3, 0xdd);
  }
}

// Packs rows [i0, i0 + rows) of op(A) for all k into panel[p * 32 + r], zero-padded to 32.
void PackA(const GemmArgs& g, int i0, int rows, float* panel) {
  if (!g.transpose_a) {
    const __mmask16 m0 = LowMask(rows), m1 = HighMask(rows);
    for (int p = 0; p < g.k; ++p) {
      const float* src = g.a + i0 + static_cast<size_t>(p) * g.lda;
      float* dst = panel + static_cast<size_t>(p) * kRows;
      _mm512_store_ps(dst, _mm512_maskz_loadu_ps(m0, src));
      _mm512_store_ps(dst + 16, _mm512_maskz_loadu_ps(m1, src + 16));
    }
    return;
  }
  // op(A) = A^T: panel row r is stored column i0 + r (contiguous in p); transpose 16 x 16
  // blocks in registers, the k % 16 tail element by element
  const int k16 = g.k / 16 * 16;
  for (int half = 0; half < 2; ++half) {
    const int r0 = 16 * half;
    const int valid = Clamp16(rows - r0);
    const float* col = g.a + static_cast<size_t>(i0 + r0) * g.lda;
    for (int p0 = 0; p0 < k16; p0 += 16) {
      __m512 block[16];
      for (int i = 0; i < 16; ++i) {
        block[i] = i < valid ? _mm512_loadu_ps(col + p0 + static_cast<size_t>(i) * g.lda) : _mm512_setzero_ps();
      }
      Transpose16(block);
      for (int j = 0; j < 16; ++j) _mm512_store_ps(panel + static_cast<size_t>(p0 + j) * kRows + r0, block[j]);
    }
    for (int p = k16; p < g.k; ++p) {
      for (int i = 0; i < 16; ++i) {
        panel[static_cast<size_t>(p) * kRows + r0 + i] = i < valid ? col[p + static_cast<size_t>(i) * g.lda] : 0.0f;
      }
    }
  }
}

// Stores column `col` of a tile: epilogue, then a masked store of the valid rows.
inline void StoreColumn(const GemmArgs& g, int i0, int col, __mmask16 m0, __mmask16 m1, __m512 bias0, __m512 bias1,
                        __m512 v0, __m512 v1) {
  const __m512 zero = _mm512_setzero_ps();
  switch (g.epilogue) {
    case GemmEpilogue::kNone: break;
    case GemmEpilogue::kBias:
      v0 = _mm512_add_ps(v0, bias0);
      v1 = _mm512_add_ps(v1, bias1);
      break;
    case GemmEpilogue::kBiasRelu:
      v0 = _mm512_max_ps(_mm512_add_ps(v0, bias0), zero);
      v1 = _mm512_max_ps(_mm512_add_ps(v1, bias1), zero);
      break;
    case GemmEpilogue::kReluMask: {
      const float* mask = g.mask + i0 + static_cast<size_t>(col) * g.ldm;
      const __mmask16 k0 = _mm512_cmp_ps_mask(_mm512_maskz_loadu_ps(m0, mask), zero, _CMP_GT_OQ);
      const __mmask16 k1 = _mm512_cmp_ps_mask(_mm512_maskz_loadu_ps(m1, mask + 16), zero, _CMP_GT_OQ);
      v0 = _mm512_maskz_mov_ps(k0, v0);
      v1 = _mm512_maskz_mov_ps(k1, v1);
      break;
    }
  }
  float* c = g.c + i0 + static_cast<size_t>(col) * g.ldc;
  _mm512_mask_storeu_ps(c, m0, v0);
  _mm512_mask_storeu_ps(c + 16, m1, v1);
}

// One 32 x NC tile of C over the full k. op(B)(p, j) is at b[p * sp + j * sj]. The loops over
// j are unrolled so the 2 x NC accumulators live in registers (GCC otherwise mirrors them on
// the stack every iteration).
template <int NC>
void Tile(const GemmArgs& g, const float* panel, int i0, int j0, __mmask16 m0, __mmask16 m1) {
  __m512 acc0[NC], acc1[NC];
#pragma GCC unroll 12
  for (int j = 0; j < NC; ++j) acc0[j] = acc1[j] = _mm512_setzero_ps();
  const size_t sp = g.transpose_b ? static_cast<size_t>(g.ldb) : 1;
  const size_t sj = g.transpose_b ? 1 : static_cast<size_t>(g.ldb);
  const float* bcol[NC];
#pragma GCC unroll 12
  for (int j = 0; j < NC; ++j) bcol[j] = g.b + (j0 + j) * sj;
  const int k = g.k;
  for (int p = 0; p < k; ++p) {
    const __m512 a0 = _mm512_load_ps(panel + static_cast<size_t>(p) * kRows);
    const __m512 a1 = _mm512_load_ps(panel + static_cast<size_t>(p) * kRows + 16);
    const size_t off = p * sp;
#pragma GCC unroll 12
    for (int j = 0; j < NC; ++j) {
      const __m512 bj = _mm512_set1_ps(bcol[j][off]);
      acc0[j] = _mm512_fmadd_ps(a0, bj, acc0[j]);
      acc1[j] = _mm512_fmadd_ps(a1, bj, acc1[j]);
    }
  }
  __m512 bias0 = _mm512_setzero_ps(), bias1 = _mm512_setzero_ps();
  if (g.epilogue == GemmEpilogue::kBias || g.epilogue == GemmEpilogue::kBiasRelu) {
    bias0 = _mm512_maskz_loadu_ps(m0, g.bias + i0);
    bias1 = _mm512_maskz_loadu_ps(m1, g.bias + i0 + 16);
  }
#pragma GCC unroll 12
  for (int j = 0; j < NC; ++j) StoreColumn(g, i0, j0 + j, m0, m1, bias0, bias1, acc0[j], acc1[j]);
}

using TileFn = void (*)(const GemmArgs&, const float*, int, int, __mmask16, __mmask16);
constexpr TileFn kTiles[kCols + 1] = {nullptr,  &Tile<1>, &Tile<2>, &Tile<3>,  &Tile<4>,  &Tile<5>, &Tile<6>,
                                      &Tile<7>, &Tile<8>, &Tile<9>, &Tile<10>, &Tile<11>, &Tile<12>};

}  // namespace

void GemmAvx512(const GemmArgs& g, float* panels) {
  // all of op(A) packed once, one 32-row panel per row block
  const int blocks = (g.m + kRows - 1) / kRows;
  const size_t panel_size = static_cast<size_t>(g.k) * kRows;
  for (int b = 0; b < blocks; ++b) PackA(g, b * kRows, Min(kRows, g.m - b * kRows), panels + b * panel_size);
  // column chunks keep the op(B) columns in use inside L2 when n is large (planner batches)
  constexpr int kChunk = 16 * kCols;
  for (int c0 = 0; c0 < g.n; c0 += kChunk) {
    const int c1 = Min(g.n, c0 + kChunk);
    for (int b = 0; b < blocks; ++b) {
      const int i0 = b * kRows;
      const int rows = Min(kRows, g.m - i0);
      const __mmask16 m0 = LowMask(rows), m1 = HighMask(rows);
      for (int j0 = c0; j0 < c1; j0 += kCols) {
        kTiles[Min(kCols, c1 - j0)](g, panels + b * panel_size, i0, j0, m0, m1);
      }
    }
  }
}

}  // namespace tdm::common::gemm_internal
