// softplus and its derivative over one 300 x 256 activation block (a planner block of a 2x300
// softplus critic), in the same process:
//   eigen_log1p   Eigen's log1p form, max(u, 0) + log1p(exp(-|u|));
//   eigen_series  the form the update used before the passes were dispatched per ISA: Eigen's
//                 exp, then log1p(t) as the odd atanh series (Eigen's backward: 1 - exp(-h));
//   kernel=K      our softplus (common/elementwise.h) under every kernel this CPU runs.
// Each is compiled where it lives: the Eigen forms here at the build's baseline ISA, the
// kernels at theirs. Prints ns per value and the ratio to eigen_series.
//   tdm_softplus_bench [--repeats 2000]

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <Eigen/Core>

#include "bench_flags.h"
#include "common/elementwise.h"

namespace {

// The pre-dispatch forward: t = e^-|u| by Eigen, then max(u, 0) + 2 atanh(t / (2 + t)).
void EigenSeriesSoftplus(float* data, int64_t n) {
  constexpr int64_t kChunk = 1024;
  alignas(64) float t[kChunk];
  for (int64_t begin = 0; begin < n; begin += kChunk) {
    const int64_t len = n - begin < kChunk ? n - begin : kChunk;
    float* u = data + begin;
    Eigen::Map<Eigen::ArrayXf>(t, len) = (-Eigen::Map<const Eigen::ArrayXf>(u, len).abs()).exp();
    for (int64_t i = 0; i < len; ++i) {
      const float z = t[i] / (2.0f + t[i]);
      const float z2 = z * z;
      float p = 1.0f / 15;
      p = p * z2 + 1.0f / 13;
      p = p * z2 + 1.0f / 11;
      p = p * z2 + 1.0f / 9;
      p = p * z2 + 1.0f / 7;
      p = p * z2 + 1.0f / 5;
      p = p * z2 + 1.0f / 3;
      p = p * z2 + 1.0f;
      const float x = u[i];
      u[i] = (x > 0.0f ? x : 0.0f) + 2.0f * z * p;
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed = tdm::bench::BenchFlags::Parse(
      argc, argv, "tdm_softplus_bench", "Softplus forward and backward per kernel, against the pre-dispatch path.",
      {{"--repeats", "timed passes over a 300 x 256 block", "2000"}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const int repeats = static_cast<int>(std::get<tdm::bench::BenchFlags>(parsed).Int("--repeats", 1, 10000000));
  const Eigen::MatrixXf u = Eigen::MatrixXf::Random(300, 256) * 8.0f;
  const Eigen::MatrixXf h = u.array().max(0.0f) + (-u.array().abs()).exp().log1p();
  const Eigen::MatrixXf delta = Eigen::MatrixXf::Random(300, 256);
  Eigen::MatrixXf out(300, 256);
  auto time_ns = [&](auto&& f) {
    const auto start = std::chrono::steady_clock::now();
    for (int r = 0; r < repeats; ++r) f();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return s / repeats / static_cast<double>(u.size()) * 1e9;
  };
  const double log1p = time_ns([&] { out = u.array().max(0.0f) + (-u.array().abs()).exp().log1p(); });
  std::printf("softplus 300x256: eigen_log1p %.2f ns/value, sum %.3f\n", log1p, out.sum());
  const double series = time_ns([&] {
    out = u;
    EigenSeriesSoftplus(out.data(), out.size());
  });
  std::printf("softplus 300x256: eigen_series %.2f ns/value (incl. a copy), sum %.3f\n", series, out.sum());
  const double series_back = time_ns([&] {
    out = delta;
    out.array() *= 1.0f - (-h.array()).exp();
  });
  std::printf("softplus' 300x256: eigen_series %.2f ns/value (incl. a copy), sum %.3f\n", series_back, out.sum());
  for (tdm::common::GemmKernel kernel : tdm::common::RunnableGemmKernels()) {
    const tdm::common::ElementwiseKernels& k = tdm::common::ElementwiseWith(kernel);
    const double ours = time_ns([&] {
      out = u;
      k.softplus_forward(out.data(), out.size());
    });
    std::printf("softplus 300x256: kernel=%s %.2f ns/value (incl. a copy), %.2fx eigen_series, sum %.3f\n", k.name,
                ours, series / ours, out.sum());
    const double back = time_ns([&] {
      out = delta;
      k.softplus_backward(h.data(), h.size(), out.data());
    });
    std::printf("softplus' 300x256: kernel=%s %.2f ns/value (incl. a copy), %.2fx eigen_series, sum %.3f\n", k.name,
                back, series_back / back, out.sum());
  }
  return 0;
}
