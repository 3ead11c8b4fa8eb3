// One TDM learner update at the paper's reacher shapes (obs 17, action 7, goal 17,
// 2 x 300 nets, batch 128 by default), reported as updates/s and effective GFLOP/s for
// 1 and 2 threads. Batches are pre-sampled random data (no replay cost), as in the
// PyTorch peer (torch_tdm_update.py, kept outside this repository; bench/run_update_bench.sh
// finds it through TDM_PEERS) so the two time the same work.
//
//   tdm_update_bench [--batch 128] [--seconds 3] [--repeats 5] [--threads 1,2]
//                    [--kernel auto|generic|avx2|avx512|all]
// The kernel is the GEMM kernel and the elementwise passes together (common/elementwise.h);
// "all" runs every kernel this CPU runs, one after the other in this process. For each kernel
// prints its one-core FMA peak (measured here), then one line per thread count: median
// updates/s over repeats, GFLOP/s and its share of the peak.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_flags.h"
#include "bench_util.h"
#include "common/config.h"
#include "common/elementwise.h"
#include "common/env_spec.h"
#include "common/gemm.h"
#include "common/rng.h"
#include "fma_peak.h"
#include "learner/tdm_learner.h"

namespace {

using tdm::Result;
using tdm::common::EnvSpec;
using tdm::common::GemmKernel;

tdm::learner::Batch RandomBatch(const EnvSpec& spec, int b, tdm::common::Rng& rng) {
  tdm::learner::Batch batch;
  batch.Resize(spec.observation_dim, spec.action_dim, spec.goal_dim(), b);
  auto fill = [&](Eigen::MatrixXf& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.Uniform(-1, 1));
  };
  fill(batch.observation);
  fill(batch.action);
  fill(batch.next_observation);
  fill(batch.goal);
  fill(batch.next_achieved_goal);
  for (int i = 0; i < b; ++i) {
    batch.tau[i] = static_cast<float>(rng.UniformInt(0, 15));
    batch.terminated[i] = 0.0f;
  }
  return batch;
}

// The kernels --kernel names: the active one (auto), every one this CPU runs (all), or one.
Result<std::vector<GemmKernel>> KernelsToRun(const std::string& flag) {
  if (flag == "auto") return std::vector<GemmKernel>{tdm::common::ActiveGemmKernel()};
  if (flag == "all") return tdm::common::RunnableGemmKernels();
  Result<GemmKernel> kernel = tdm::common::ParseGemmKernel(flag);
  if (!kernel.ok()) return kernel.status();
  if (!tdm::common::GemmKernelRuns(*kernel)) {
    return tdm::InvalidArgumentError(std::string("kernel ") + flag + " cannot run on this CPU or build");
  }
  return std::vector<GemmKernel>{*kernel};
}

// The active kernel's lines: its peak, then one line per thread count. False on a setup error.
bool RunKernel(const EnvSpec& spec, int batch_size, double seconds, int repeats, const std::vector<int>& threads) {
  const GemmKernel kernel = tdm::common::ActiveGemmKernel();
  const double peak = tdm::bench::FmaPeakGflops(kernel);
  std::printf("kernel=%s elementwise=%s peak_GFLOP/s=%.1f\n", tdm::common::GemmKernelName(kernel),
              tdm::common::Elementwise().name, peak);
  for (int t : threads) {
    tdm::common::ExperimentConfig config;
    config.optim.batch_size = batch_size;
    config.run.threads = t;
    tdm::common::Rng rng(1);
    auto learner = tdm::learner::TdmLearner::Create(spec, config, rng);
    if (!learner.ok()) {
      std::fprintf(stderr, "%s\n", learner.status().ToString().c_str());
      return false;
    }
    std::vector<tdm::learner::Batch> pool;
    for (int i = 0; i < 16; ++i) pool.push_back(RandomBatch(spec, batch_size, rng));
    // warm up
    for (int i = 0; i < 50; ++i) (*learner)->Update(pool[i % pool.size()]);
    int64_t n = 0;
    const tdm::bench::Rates rates =
        tdm::bench::MeasureRate([&] { (*learner)->Update(pool[n++ % pool.size()]); }, 1.0, seconds, repeats);
    const double median = rates.median;
    const double gflop = (*learner)->FlopsPerUpdate(batch_size) / 1e9;
    std::printf(
        "tdm kernel=%s threads=%d batch=%d updates/s median=%.1f min=%.1f max=%.1f  GFLOP/update=%.3f  "
        "GFLOP/s=%.1f  peak%%=%.0f\n",
        tdm::common::GemmKernelName(kernel), t, batch_size, median, rates.min, rates.max, gflop, median * gflop,
        peak > 0 ? 100 * median * gflop / (t * peak) : 0.0);
    std::fflush(stdout);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed = tdm::bench::BenchFlags::Parse(
      argc, argv, "tdm_update_bench", "TDM learner updates per second at the paper's reacher shapes.",
      {{"--batch", "transitions per update", "128"},
       {"--seconds", "timed burst per repeat [s]", "3"},
       {"--repeats", "repeats (the median is kept)", "5"},
       {"--kernel", "GEMM kernel: auto, all, generic, avx2 or avx512", "auto"},
       {"--threads", "learner threads to measure, comma-separated (1, 2)", "1,2"}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const tdm::bench::BenchFlags& flags = std::get<tdm::bench::BenchFlags>(parsed);
  const int batch_size = static_cast<int>(flags.Int("--batch", 1, 1 << 16));
  const double seconds = flags.Number("--seconds", 1e-3, 3600);
  const int repeats = static_cast<int>(flags.Int("--repeats", 1, 10000));
  const std::string kernel_flag = flags.Text("--kernel");
  const std::vector<int> threads = flags.IntList("--threads", 1, 2);
  Result<std::vector<GemmKernel>> kernels = KernelsToRun(kernel_flag);
  if (!kernels.ok()) {
    std::fprintf(stderr, "--kernel: %s\n", kernels.status().ToString().c_str());
    return 2;
  }
  const EnvSpec spec = tdm::bench::ReacherPlannerSpec();
  for (GemmKernel kernel : *kernels) {
    if (!tdm::common::SetGemmKernel(kernel).ok()) return 1;  // KernelsToRun checked it runs
    if (!RunKernel(spec, batch_size, seconds, repeats, threads)) return 1;
  }
  return 0;
}
