// Plan latency of the eq. 8 planner (goal_sampling, 10,000 candidates by default) at the
// reacher7dof shapes (obs 17, action 7, goal 17 with 14 free dims, 2 x 300 nets), for 1 and 2
// threads, beside two yardsticks measured in the same process:
//   roofline  = the plan's GEMM FLOPs / this machine's peak, measured here by an FMA loop (fp32)
//               or a vdpbf16ps loop (--precision bf16) on as many threads as the plan uses;
//   gemm-only = the same layer GEMMs, block by block, with nothing else.
// The PyTorch peer runs the same batched forward (bench/run_planner_bench.sh).
//
//   tdm_planner_bench [--candidates 10000] [--repeats 60] [--threads 1,2] [--activation relu|softplus]
//                     [--block 256] [--precision fp32|bf16]

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "bench_flags.h"
#include "bench_util.h"
#include "common/gemm.h"
#include "common/rng.h"
#include "common/tdm_networks.h"
#include "fma_peak.h"
#include "planner/planner.h"

namespace {

using Clock = std::chrono::steady_clock;
using tdm::common::EnvSpec;

// Peak GFLOP/s of `threads` threads running independent chains at once: fp32 FMA at the width
// of the active GEMM kernel (bench/fma_peak.h), or with `bf16` the bf16 dot product
// (vdpbf16ps: 32 multiply-adds per instruction). 0 when this CPU has neither.
double MeasurePeakGflops(int threads, bool bf16 = false) {
  const tdm::common::GemmKernel kernel = tdm::common::ActiveGemmKernel();
  std::vector<double> rates(threads);
  std::atomic<int> ready{0};
  auto run = [&](int t) {
    ready.fetch_add(1);
    while (ready.load() < threads) {
    }
    rates[t] = bf16 ? tdm::bench::Bf16DotPeakGflops() : tdm::bench::FmaPeakGflops(kernel);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run, t);
  run(0);
  for (auto& th : pool) th.join();
  double total = 0;
  for (double r : rates) total += r;
  return total;
}

// The layer GEMMs of one plan (folded first layers, as TdmEvaluator runs them), block by block.
void GemmOnly(const tdm::common::Mlp& policy, const tdm::common::Mlp& critic, const EnvSpec& spec, int candidates,
              int block, std::vector<Eigen::MatrixXf>* bufs) {
  const int o = spec.observation_dim, a = spec.action_dim, g = spec.goal_dim();
  const int blocks = (candidates + block - 1) / block;
  for (int b = 0; b < blocks; ++b) {
    for (const auto* net : {&policy, &critic}) {
      const auto& shape = net->shape();
      int k = net == &policy ? g : a + g;
      const float* in = (*bufs)[0].data();
      for (int l = 0; l < shape.num_layers(); ++l) {
        tdm::common::GemmArgs args;
        args.m = shape.out_dim(l);
        args.n = block;
        args.k = k;
        args.a = net->weight(l).data() + (l == 0 ? static_cast<int64_t>(o) * args.m : 0);
        args.lda = args.m;
        args.b = in;
        args.ldb = k;
        args.c = (*bufs)[1 + l].data();
        args.ldc = args.m;
        args.epilogue = tdm::common::GemmEpilogue::kBias;
        args.bias = net->bias(l).data();
        tdm::common::Gemm(args);
        in = (*bufs)[1 + l].data();
        k = args.m;
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed = tdm::bench::BenchFlags::Parse(
      argc, argv, "tdm_planner_bench", "Eq. 8 plans per second over N goal candidates, against the roofline.",
      {{"--candidates", "goal candidates per plan (eq. 8's N)", "10000"},
       {"--repeats", "timed plans (the median is kept)", "60"},
       {"--block", "candidates per block", "256"},
       {"--precision", "fp32 or bf16", "fp32"},
       {"--activation", "the critic's hidden activation: relu or softplus", "relu"},
       {"--threads", "planner threads to measure, comma-separated (1, 2)", "1,2"}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const tdm::bench::BenchFlags& flags = std::get<tdm::bench::BenchFlags>(parsed);
  const int candidates = static_cast<int>(flags.Int("--candidates", 1, 1000000));
  const int repeats = static_cast<int>(flags.Int("--repeats", 1, 100000));
  const int block = static_cast<int>(flags.Int("--block", 1, 1 << 16));
  const std::string precision = flags.Choice("--precision", {"fp32", "bf16"});
  const std::string activation = flags.Choice("--activation", {"relu", "softplus"});
  const std::vector<int> thread_counts = flags.IntList("--threads", 1, 2);
  const EnvSpec spec = tdm::bench::ReacherPlannerSpec();
  tdm::common::NetworkConfig net;
  net.hidden = {300, 300};
  net.activation = activation == "softplus" ? tdm::common::Activation::kSoftplus : tdm::common::Activation::kRelu;
  tdm::common::Mlp policy(tdm::common::TdmPolicyShape(spec, net)), critic(tdm::common::TdmCriticShape(spec, net));
  tdm::common::Rng rng(0);
  policy.InitRlkit(rng);
  critic.InitRlkit(rng);
  const double macs = static_cast<double>(
      tdm::planner::TdmEvaluator::MacsPerCandidate(policy.shape(), critic.shape(), spec, /*shared_state=*/true));
  const double unfolded_macs = static_cast<double>(
      tdm::planner::TdmEvaluator::MacsPerCandidate(policy.shape(), critic.shape(), spec, /*shared_state=*/false));
  const double gflop = 2.0 * macs * candidates / 1e9;

  for (int threads : thread_counts) {
    tdm::planner::PlannerOptions options;
    options.config.threads = threads;
    options.block = block;
    options.config.num_candidates = candidates;
    options.config.precision =
        precision == "bf16" ? tdm::common::PlannerPrecision::kBf16 : tdm::common::PlannerPrecision::kFp32;
    auto planner = tdm::planner::Planner::Create(spec, tdm::planner::CriticScaling{}, options);
    if (!planner.ok() || !(*planner)->SetTdmNetworks(policy, critic, 1).ok()) {
      std::fprintf(stderr, "planner setup failed\n");
      return 1;
    }
    tdm::planner::PlanRequest request;
    request.mode = tdm::planner::PlanMode::kGoalSampling;
    request.state = Eigen::VectorXd::Random(17) * 0.5;
    request.goal = Eigen::VectorXd::Random(17) * 0.5;
    request.horizon = 16;
    std::vector<double> ms;
    for (int r = 0; r < repeats + 3; ++r) {
      const auto start = Clock::now();
      auto plan = (*planner)->Plan(request);
      const double elapsed = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
      if (!plan.ok()) {
        std::fprintf(stderr, "plan failed: %s\n", plan.status().ToString().c_str());
        return 1;
      }
      if (r >= 3) ms.push_back(elapsed);
    }
    // gemm-only on the same threads: each thread runs its share of the blocks
    std::vector<std::vector<Eigen::MatrixXf>> bufs(threads);
    for (auto& b : bufs) {
      b.push_back(Eigen::MatrixXf::Random(spec.action_dim + spec.goal_dim(), block));
      for (int w : {300, 300, 17}) b.push_back(Eigen::MatrixXf(w, block));
    }
    std::vector<double> gemm_ms;
    for (int r = 0; r < 20; ++r) {
      const auto start = Clock::now();
      std::vector<std::thread> pool;
      for (int t = 1; t < threads; ++t) {
        pool.emplace_back([&, t] { GemmOnly(policy, critic, spec, candidates / threads, block, &bufs[t]); });
      }
      GemmOnly(policy, critic, spec, candidates / threads, block, &bufs[0]);
      for (auto& th : pool) th.join();
      gemm_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    }
    const double peak = MeasurePeakGflops(threads, precision == "bf16");
    const double roofline_ms = peak > 0 ? gflop / peak * 1e3 : 0;
    const double p50 = tdm::bench::Percentile(ms, 0.5), p99 = tdm::bench::Percentile(ms, 0.99);
    std::printf(
        "planner threads=%d candidates=%d activation=%s precision=%s block=%d p50_ms=%.2f p99_ms=%.2f  GFLOP/plan=%.3f "
        "(unfolded %.3f)  peak_GFLOP/s=%.0f roofline_ms=%.2f gemm_only_ms=%.2f  p50/roofline=%.2f  GFLOP/s=%.0f\n",
        threads, candidates, activation.c_str(), precision.c_str(), block, p50, p99, gflop,
        2.0 * unfolded_macs * candidates / 1e9, peak, roofline_ms, tdm::bench::Percentile(gemm_ms, 0.5),
        roofline_ms > 0 ? p50 / roofline_ms : 0, gflop / p50 * 1e3);
  }
  return 0;
}
