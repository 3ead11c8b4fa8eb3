#include "common/gemm.h"

#include <algorithm>
#include <vector>

#include <Eigen/Core>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace tdm::common {
namespace {

// the reference path: Eigen products plus a separate elementwise pass
void GemmEigen(const GemmArgs& g) {
  using Map = Eigen::Map<const Eigen::MatrixXf, 0, Eigen::OuterStride<>>;
  Eigen::Map<Eigen::MatrixXf, 0, Eigen::OuterStride<>> c(g.c, g.m, g.n, Eigen::OuterStride<>(g.ldc));
  const Map a(g.a, g.transpose_a ? g.k : g.m, g.transpose_a ? g.m : g.k, Eigen::OuterStride<>(g.lda));
  const Map b(g.b, g.transpose_b ? g.n : g.k, g.transpose_b ? g.k : g.n, Eigen::OuterStride<>(g.ldb));
  if (g.transpose_a && g.transpose_b) c.noalias() = a.transpose() * b.transpose();
  else if (g.transpose_a) c.noalias() = a.transpose() * b;
  else if (g.transpose_b) c.noalias() = a * b.transpose();
  else c.noalias() = a * b;
  for (int j = 0; j < g.n; ++j) {
    for (int i = 0; i < g.m; ++i) {
      float& v = c(i, j);
      switch (g.epilogue) {
        case GemmEpilogue::kNone: break;
        case GemmEpilogue::kBias: v += g.bias[i]; break;
        case GemmEpilogue::kBiasRelu: v = std::max(v + g.bias[i], 0.0f); break;
        case GemmEpilogue::kReluMask: v = g.mask[i + static_cast<size_t>(j) * g.ldm] > 0.0f ? v : 0.0f; break;
      }
    }
  }
}

#if defined(__AVX512F__)

constexpr int kRows = 32;  // rows of C per tile: two zmm
constexpr int kCols = 12;  // columns of C per tile: 24 accumulators

// Packs rows [i0, i0 + rows) of op(A) for all k into panel[p * 32 + r] (zero-padded).
void PackA(const GemmArgs& g, int i0, int rows, float* panel) {
  if (!g.transpose_a) {
    for (int p = 0; p < g.k; ++p) {
      float* dst = panel + static_cast<size_t>(p) * kRows;
      const float* src = g.a + i0 + static_cast<size_t>(p) * g.lda;
      for (int r = 0; r < rows; ++r) dst[r] = src[r];
      for (int r = rows; r < kRows; ++r) dst[r] = 0.0f;
    }
    return;
  }
  // op(A) = A^T: row r of the panel is column i0 + r of A, contiguous in memory; read it
  // in order and write with stride 32 into the (L1-resident) panel
  for (int r = 0; r < kRows; ++r) {
    float* dst = panel + r;
    if (r < rows) {
      const float* src = g.a + static_cast<size_t>(i0 + r) * g.lda;
      for (int p = 0; p < g.k; ++p) dst[static_cast<size_t>(p) * kRows] = src[p];
    } else {
      for (int p = 0; p < g.k; ++p) dst[static_cast<size_t>(p) * kRows] = 0.0f;
    }
  }
}

// One 32 x NC tile of C over the full k. op(B)(p, j) is at b[p * sp + j * sj].
template <int NC>
void Tile(const GemmArgs& g, const float* panel, int i0, int j0, __mmask16 m0, __mmask16 m1) {
  __m512 acc0[NC], acc1[NC];
  for (int j = 0; j < NC; ++j) acc0[j] = acc1[j] = _mm512_setzero_ps();
  const size_t sp = g.transpose_b ? static_cast<size_t>(g.ldb) : 1;
  const size_t sj = g.transpose_b ? 1 : static_cast<size_t>(g.ldb);
  const float* b = g.b + j0 * sj;
  for (int p = 0; p < g.k; ++p) {
    const __m512 a0 = _mm512_load_ps(panel + static_cast<size_t>(p) * kRows);
    const __m512 a1 = _mm512_load_ps(panel + static_cast<size_t>(p) * kRows + 16);
    const float* bp = b + p * sp;
    for (int j = 0; j < NC; ++j) {
      const __m512 bj = _mm512_set1_ps(bp[j * sj]);
      acc0[j] = _mm512_fmadd_ps(a0, bj, acc0[j]);
      acc1[j] = _mm512_fmadd_ps(a1, bj, acc1[j]);
    }
  }
  // epilogue and store
  __m512 bias0 = _mm512_setzero_ps(), bias1 = _mm512_setzero_ps();
  if (g.epilogue == GemmEpilogue::kBias || g.epilogue == GemmEpilogue::kBiasRelu) {
    bias0 = _mm512_maskz_loadu_ps(m0, g.bias + i0);
    bias1 = _mm512_maskz_loadu_ps(m1, g.bias + i0 + 16);
  }
  const __m512 zero = _mm512_setzero_ps();
  for (int j = 0; j < NC; ++j) {
    __m512 v0 = acc0[j], v1 = acc1[j];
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
        const float* mask = g.mask + i0 + static_cast<size_t>(j0 + j) * g.ldm;
        const __mmask16 k0 = _mm512_cmp_ps_mask(_mm512_maskz_loadu_ps(m0, mask), zero, _CMP_GT_OQ);
        const __mmask16 k1 = _mm512_cmp_ps_mask(_mm512_maskz_loadu_ps(m1, mask + 16), zero, _CMP_GT_OQ);
        v0 = _mm512_maskz_mov_ps(k0, v0);
        v1 = _mm512_maskz_mov_ps(k1, v1);
        break;
      }
    }
    float* c = g.c + i0 + static_cast<size_t>(j0 + j) * g.ldc;
    _mm512_mask_storeu_ps(c, m0, v0);
    _mm512_mask_storeu_ps(c + 16, m1, v1);
  }
}

using TileFn = void (*)(const GemmArgs&, const float*, int, int, __mmask16, __mmask16);
constexpr TileFn kTiles[kCols + 1] = {nullptr,  &Tile<1>, &Tile<2>, &Tile<3>,  &Tile<4>,  &Tile<5>, &Tile<6>,
                                      &Tile<7>, &Tile<8>, &Tile<9>, &Tile<10>, &Tile<11>, &Tile<12>};

void GemmAvx512(const GemmArgs& g) {
  // all of op(A) packed once (one 32-row panel per row block), into a per-thread buffer
  // grown on demand, 64-byte aligned
  const int blocks = (g.m + kRows - 1) / kRows;
  const size_t panel_size = static_cast<size_t>(g.k) * kRows;
  thread_local std::vector<float, Eigen::aligned_allocator<float>> panels;
  if (panels.size() < panel_size * blocks) panels.resize(panel_size * blocks);
  for (int b = 0; b < blocks; ++b) {
    PackA(g, b * kRows, std::min(kRows, g.m - b * kRows), panels.data() + b * panel_size);
  }
  // column chunks keep the op(B) columns in use inside L2 when n is large (planner batches)
  constexpr int kChunk = 16 * kCols;
  for (int c0 = 0; c0 < g.n; c0 += kChunk) {
    const int c1 = std::min(g.n, c0 + kChunk);
    for (int b = 0; b < blocks; ++b) {
      const int i0 = b * kRows;
      const int rows = std::min(kRows, g.m - i0);
      const __mmask16 m0 = rows >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << rows) - 1);
      const __mmask16 m1 = rows >= 32 ? __mmask16(0xFFFF) : rows > 16 ? __mmask16((1u << (rows - 16)) - 1) : 0;
      for (int j0 = c0; j0 < c1; j0 += kCols) {
        kTiles[std::min(kCols, c1 - j0)](g, panels.data() + b * panel_size, i0, j0, m0, m1);
      }
    }
  }
}

#endif  // __AVX512F__

}  // namespace

bool GemmHasAvx512Kernel() {
#if defined(__AVX512F__)
  return true;
#else
  return false;
#endif
}

void Gemm(const GemmArgs& args) {
  if (args.m <= 0 || args.n <= 0) return;
#if defined(__AVX512F__)
  if (args.k > 0) {
    GemmAvx512(args);
    return;
  }
#endif
  GemmEigen(args);
}

}  // namespace tdm::common
