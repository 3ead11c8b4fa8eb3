// The AVX2 + FMA GEMM kernel (compiled with -mavx2 -mfma; see gemm_kernels.h for why this file
// includes nothing else). Register tiles sized for 16 ymm registers: 16 rows of C (two ymm) by
// 6 columns, 12 accumulators, two A loads and one broadcast of op(B). op(A) is packed once into
// 16-row panels (zero-padded), op(B) is read by broadcast in place, and the epilogue (bias,
// ReLU, ReLU mask) is fused into the store, as in the AVX-512 kernel.
#include <immintrin.h>

#include "common/gemm_kernels.h"

namespace tdm::common::gemm_internal {
namespace {

constexpr int kRows = 16;  // rows of C per tile: two ymm
constexpr int kCols = 6;   // columns of C per tile: 12 accumulators

int Min(int a, int b) { return a < b ? a : b; }
int Clamp8(int v) { return v < 0 ? 0 : v > 8 ? 8 : v; }

// Lane masks for the first `rows` of 8 lanes (all ones = load/store the lane).
__m256i LaneMask(int rows) {
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(rows), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}

// In-register transpose of an 8 x 8 block: r[i][j] -> r[j][i].
void Transpose8(__m256 r[8]) {
  __m256 t[8], u[8];
  for (int i = 0; i < 8; i += 2) {
    t[i] = _mm256_unpacklo_ps(r[i], r[i + 1]);
    t[i + 1] = _mm256_unpackhi_ps(r[i], r[i + 1]);
  }
  for (int q = 0; q < 2; ++q) {
    const __m256 lo_a = t[4 * q], hi_a = t[4 * q + 1], lo_b = t[4 * q + 2], hi_b = t[4 * q + 3];
    u[4 * q + 0] = _mm256_shuffle_ps(lo_a, lo_b, _MM_SHUFFLE(1, 0, 1, 0));
    u[4 * q + 1] = _mm256_shuffle_ps(lo_a, lo_b, _MM_SHUFFLE(3, 2, 3, 2));
    u[4 * q + 2] = _mm256_shuffle_ps(hi_a, hi_b, _MM_SHUFFLE(1, 0, 1, 0));
    u[4 * q + 3] = _mm256_shuffle_ps(hi_a, hi_b, _MM_SHUFFLE(3, 2, 3, 2));
  }
  // u[c] holds columns c (low lane) and c + 4 (high lane) of rows 0-3; u[4 + c] of rows 4-7
  for (int c = 0; c < 4; ++c) {
    r[c] = _mm256_permute2f128_ps(u[c], u[4 + c], 0x20);
    r[c + 4] = _mm256_permute2f128_ps(u[c], u[4 + c], 0x31);
  }
}

// Packs rows [i0, i0 + rows) of op(A) for all k into panel[p * 16 + r], zero-padded to 16.
void PackA(const GemmArgs& g, int i0, int rows, float* panel) {
  if (!g.transpose_a) {
    const __m256i m0 = LaneMask(rows), m1 = LaneMask(rows - 8);
    const bool full = rows >= kRows;
    for (int p = 0; p < g.k; ++p) {
      const float* src = g.a + i0 + static_cast<size_t>(p) * g.lda;
      float* dst = panel + static_cast<size_t>(p) * kRows;
      if (full) {
        _mm256_store_ps(dst, _mm256_loadu_ps(src));
        _mm256_store_ps(dst + 8, _mm256_loadu_ps(src + 8));
      } else {
        _mm256_store_ps(dst, _mm256_maskload_ps(src, m0));
        _mm256_store_ps(dst + 8, _mm256_maskload_ps(src + 8, m1));
      }
    }
    return;
  }
  // op(A) = A^T: panel row r is stored column i0 + r (contiguous in p); transpose 8 x 8
  // blocks in registers, the k % 8 tail element by element
  const int k8 = g.k / 8 * 8;
  for (int half = 0; half < 2; ++half) {
    const int r0 = 8 * half;
    const int valid = Clamp8(rows - r0);
    const float* col = g.a + static_cast<size_t>(i0 + r0) * g.lda;
    for (int p0 = 0; p0 < k8; p0 += 8) {
      __m256 block[8];
      for (int i = 0; i < 8; ++i) {
        block[i] = i < valid ? _mm256_loadu_ps(col + p0 + static_cast<size_t>(i) * g.lda) : _mm256_setzero_ps();
      }
      Transpose8(block);
      for (int j = 0; j < 8; ++j) _mm256_store_ps(panel + static_cast<size_t>(p0 + j) * kRows + r0, block[j]);
    }
    for (int p = k8; p < g.k; ++p) {
      for (int i = 0; i < 8; ++i) {
        panel[static_cast<size_t>(p) * kRows + r0 + i] = i < valid ? col[p + static_cast<size_t>(i) * g.lda] : 0.0f;
      }
    }
  }
}

// Stores the 16 x 1 column `j` of a tile: epilogue, then a full or masked store.
inline void StoreColumn(const GemmArgs& g, int i0, int col, bool full, __m256i m0, __m256i m1, __m256 bias0,
                        __m256 bias1, __m256 v0, __m256 v1) {
  const __m256 zero = _mm256_setzero_ps();
  switch (g.epilogue) {
    case GemmEpilogue::kNone: break;
    case GemmEpilogue::kBias:
      v0 = _mm256_add_ps(v0, bias0);
      v1 = _mm256_add_ps(v1, bias1);
      break;
    case GemmEpilogue::kBiasRelu:
      v0 = _mm256_max_ps(_mm256_add_ps(v0, bias0), zero);
      v1 = _mm256_max_ps(_mm256_add_ps(v1, bias1), zero);
      break;
    case GemmEpilogue::kReluMask: {
      const float* mask = g.mask + i0 + static_cast<size_t>(col) * g.ldm;
      v0 = _mm256_and_ps(v0, _mm256_cmp_ps(_mm256_maskload_ps(mask, m0), zero, _CMP_GT_OQ));
      v1 = _mm256_and_ps(v1, _mm256_cmp_ps(_mm256_maskload_ps(mask + 8, m1), zero, _CMP_GT_OQ));
      break;
    }
  }
  float* c = g.c + i0 + static_cast<size_t>(col) * g.ldc;
  if (full) {
    _mm256_storeu_ps(c, v0);
    _mm256_storeu_ps(c + 8, v1);
  } else {
    _mm256_maskstore_ps(c, m0, v0);
    _mm256_maskstore_ps(c + 8, m1, v1);
  }
}

// One 16 x NC tile of C over the full k. op(B)(p, j) is at b[p * sp + j * sj]. The loops over
// j are unrolled so the 2 x NC accumulators live in registers (GCC otherwise mirrors them on
// the stack every iteration).
template <int NC>
void Tile(const GemmArgs& g, const float* panel, int i0, int j0, int rows) {
  __m256 acc0[NC], acc1[NC];
#pragma GCC unroll 6
  for (int j = 0; j < NC; ++j) acc0[j] = acc1[j] = _mm256_setzero_ps();
  const size_t sp = g.transpose_b ? static_cast<size_t>(g.ldb) : 1;
  const size_t sj = g.transpose_b ? 1 : static_cast<size_t>(g.ldb);
  const float* bcol[NC];
#pragma GCC unroll 6
  for (int j = 0; j < NC; ++j) bcol[j] = g.b + (j0 + j) * sj;
  const int k = g.k;
  for (int p = 0; p < k; ++p) {
    const __m256 a0 = _mm256_load_ps(panel + static_cast<size_t>(p) * kRows);
    const __m256 a1 = _mm256_load_ps(panel + static_cast<size_t>(p) * kRows + 8);
    const size_t off = p * sp;
#pragma GCC unroll 6
    for (int j = 0; j < NC; ++j) {
      const __m256 bj = _mm256_broadcast_ss(bcol[j] + off);
      acc0[j] = _mm256_fmadd_ps(a0, bj, acc0[j]);
      acc1[j] = _mm256_fmadd_ps(a1, bj, acc1[j]);
    }
  }
  const bool full = rows >= kRows;
  const __m256i m0 = LaneMask(rows), m1 = LaneMask(rows - 8);
  __m256 bias0 = _mm256_setzero_ps(), bias1 = _mm256_setzero_ps();
  if (g.epilogue == GemmEpilogue::kBias || g.epilogue == GemmEpilogue::kBiasRelu) {
    bias0 = _mm256_maskload_ps(g.bias + i0, m0);
    bias1 = _mm256_maskload_ps(g.bias + i0 + 8, m1);
  }
#pragma GCC unroll 6
  for (int j = 0; j < NC; ++j) StoreColumn(g, i0, j0 + j, full, m0, m1, bias0, bias1, acc0[j], acc1[j]);
}

using TileFn = void (*)(const GemmArgs&, const float*, int, int, int);
constexpr TileFn kTiles[kCols + 1] = {nullptr, &Tile<1>, &Tile<2>, &Tile<3>, &Tile<4>, &Tile<5>, &Tile<6>};

}  // namespace

void GemmAvx2(const GemmArgs& g, float* panels) {
  const int blocks = (g.m + kRows - 1) / kRows;
  const size_t panel_size = static_cast<size_t>(g.k) * kRows;
  for (int b = 0; b < blocks; ++b) PackA(g, b * kRows, Min(kRows, g.m - b * kRows), panels + b * panel_size);
  // column chunks keep the op(B) columns in use inside L2 when n is large (planner batches)
  constexpr int kChunk = 32 * kCols;
  for (int c0 = 0; c0 < g.n; c0 += kChunk) {
    const int c1 = Min(g.n, c0 + kChunk);
    for (int b = 0; b < blocks; ++b) {
      const int i0 = b * kRows;
      const int rows = Min(kRows, g.m - i0);
      for (int j0 = c0; j0 < c1; j0 += kCols) kTiles[Min(kCols, c1 - j0)](g, panels + b * panel_size, i0, j0, rows);
    }
  }
}

}  // namespace tdm::common::gemm_internal
