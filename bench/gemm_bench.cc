// GEMM at the MLP's shapes: every kernel this CPU runs (common/gemm.h: generic = Eigen plus
// the elementwise pass, avx2, avx512) beside Eigen's bare product in the same binary, GFLOP/s
// median of repeats, and each x86 kernel's share of the one-core FMA peak of its ISA,
// measured first (bench/fma_peak.h). Ratios matter; the machine is shared.
//   tdm_gemm_bench [--seconds 0.5] [--repeats 5]

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bench_flags.h"
#include "bench_util.h"
#include "common/gemm.h"
#include "fma_peak.h"

int main(int argc, char** argv) {
  auto parsed = tdm::bench::BenchFlags::Parse(
      argc, argv, "tdm_gemm_bench", "GEMM kernels at the learner's and planner's shapes, against the FMA peak.",
      {{"--seconds", "timed burst per repeat [s]", "0.5"},
       {"--repeats", "repeats per case (the median is kept)", "5"}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const tdm::bench::BenchFlags& flags = std::get<tdm::bench::BenchFlags>(parsed);
  const double seconds = flags.Number("--seconds", 1e-3, 3600);
  const int repeats = static_cast<int>(flags.Int("--repeats", 1, 10000));
  struct Case {
    const char* name;
    int m, n, k;
    bool ta, tb;
  };
  const Case cases[] = {
      {"fwd  W(300x300)*H(300x128)", 300, 128, 300, false, false},
      {"bwd  W^T*D (300x300)x(300x128)", 300, 128, 300, true, false},
      {"grad D*H^T (300x128)x(128x300)", 300, 300, 128, false, true},
      {"fwd  W(300x42)*X(42x128)", 300, 128, 42, false, false},
      {"fwd  W(17x300)*H(300x128)", 17, 128, 300, false, false},
      {"plan W(300x300)*H(300x10000)", 300, 10000, 300, false, false},
  };
  using tdm::common::GemmKernel;
  const std::vector<GemmKernel> kernels = tdm::common::RunnableGemmKernels();
  std::vector<double> peaks;
  std::printf("one-core fp32 FMA peak (independent chains):");
  for (GemmKernel k : kernels) {
    peaks.push_back(tdm::bench::FmaPeakGflops(k));
    if (peaks.back() > 0) std::printf("  %s %.1f GFLOP/s", tdm::common::GemmKernelName(k), peaks.back());
  }
  std::printf("\n%-34s %12s", "shape", "eigen GF/s");
  for (GemmKernel k : kernels) std::printf(" %9s GF/s (%%peak)", tdm::common::GemmKernelName(k));
  std::printf("\n");
  for (const Case& c : cases) {
    Eigen::MatrixXf a = Eigen::MatrixXf::Random(c.ta ? c.k : c.m, c.ta ? c.m : c.k);
    Eigen::MatrixXf b = Eigen::MatrixXf::Random(c.tb ? c.n : c.k, c.tb ? c.k : c.n);
    Eigen::MatrixXf out(c.m, c.n);
    const double flops = 2.0 * c.m * c.n * c.k;
    tdm::common::GemmArgs g;
    g.m = c.m;
    g.n = c.n;
    g.k = c.k;
    g.a = a.data();
    g.lda = static_cast<int>(a.rows());
    g.transpose_a = c.ta;
    g.b = b.data();
    g.ldb = static_cast<int>(b.rows());
    g.transpose_b = c.tb;
    g.c = out.data();
    g.ldc = c.m;
    const double sec = c.n >= 10000 ? seconds * 2 : seconds;
    const double eigen = tdm::bench::MeasureRate(
                             [&] {
                               if (c.ta)
                                 out.noalias() = a.transpose() * b;
                               else if (c.tb)
                                 out.noalias() = a * b.transpose();
                               else
                                 out.noalias() = a * b;
                             },
                             flops / 1e9, sec, repeats)
                             .median;
    std::printf("%-34s %12.1f", c.name, eigen);
    for (size_t i = 0; i < kernels.size(); ++i) {
      const double rate =
          tdm::bench::MeasureRate([&] { tdm::common::GemmWith(kernels[i], g); }, flops / 1e9, sec, repeats).median;
      if (peaks[i] > 0)
        std::printf(" %14.1f (%3.0f%%)", rate, 100 * rate / peaks[i]);
      else
        std::printf(" %14.1f       ", rate);
    }
    std::printf("\n");
  }
  return 0;
}
