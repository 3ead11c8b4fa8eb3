// softplus over one 300 x 256 activation block (a planner block of a 2x300 softplus critic):
// Eigen's log1p form, which the code used before, beside our softplus (common/elementwise.h)
// under every kernel this CPU runs, in the same process. Prints ns per value for each and its
// ratio to Eigen's.
//   tdm_softplus_bench [--repeats 2000]

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <Eigen/Core>

#include "common/elementwise.h"

int main(int argc, char** argv) {
  int repeats = 2000;
  if (argc == 3 && std::string(argv[1]) == "--repeats") repeats = std::atoi(argv[2]);
  const Eigen::MatrixXf u = Eigen::MatrixXf::Random(300, 256) * 8.0f;
  Eigen::MatrixXf out(300, 256);
  auto time_ns = [&](auto&& f) {
    const auto start = std::chrono::steady_clock::now();
    for (int r = 0; r < repeats; ++r) f();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return s / repeats / static_cast<double>(u.size()) * 1e9;
  };
  const double eigen = time_ns([&] { out = u.array().max(0.0f) + (-u.array().abs()).exp().log1p(); });
  std::printf("softplus 300x256: eigen_log1p %.2f ns/value, sum %.3f\n", eigen, out.sum());
  for (tdm::common::GemmKernel kernel : tdm::common::RunnableGemmKernels()) {
    const tdm::common::ElementwiseKernels& k = tdm::common::ElementwiseWith(kernel);
    const double ours = time_ns([&] {
      out = u;
      k.softplus_forward(out.data(), out.size());
    });
    std::printf("softplus 300x256: kernel=%s %.2f ns/value (incl. a copy), %.2fx eigen, sum %.3f\n", k.name, ours,
                eigen / ours, out.sum());
  }
  return 0;
}
