#pragma once
// Timing helper shared by the bench binaries: median rate over repeats of a timed loop.

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <vector>

#include "common/env_spec.h"
#include "common/percentile.h"

namespace tdm::bench {

// The value at quantile p in [0, 1] of `v` (0 when empty): the nodes' own (common/percentile.h).
using common::Percentile;

// reacher7dof's spec (actor/mujoco/tasks.h) without MuJoCo, for the learner and planner
// benches: obs 17, action 7, goal = the full state, free goal dims 0..13 (box roughly the
// task's), metric on xyz.
inline common::EnvSpec ReacherPlannerSpec() {
  common::EnvSpec spec;
  spec.name = "reacher7dof";
  spec.observation_dim = 17;
  spec.action_dim = 7;
  spec.horizon = 100;
  for (int i = 0; i < 17; ++i) {
    spec.goal.indices.push_back(i);
    spec.goal.weights.push_back(1.0);
  }
  for (int i = 0; i < 14; ++i) {
    spec.goal.free_dims.push_back(i);
    spec.goal.free_low.push_back(i < 7 ? -1.5 : -1.0);
    spec.goal.free_high.push_back(i < 7 ? 1.5 : 1.0);
  }
  spec.goal.metric_dims = {14, 15, 16};
  return spec;
}

struct Rates {
  double median = 0, min = 0, max = 0;
};

// Calls `f` in bursts of 10 until `seconds` pass, `repeats` times; rate = work_per_call *
// calls / elapsed. Returns the median, min and max over repeats.
template <typename F>
Rates MeasureRate(F&& f, double work_per_call, double seconds, int repeats) {
  std::vector<double> rates;
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    int64_t n = 0;
    double elapsed = 0;
    while (elapsed < seconds) {
      for (int i = 0; i < 10; ++i, ++n) f();
      elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    rates.push_back(work_per_call * static_cast<double>(n) / elapsed);
  }
  std::sort(rates.begin(), rates.end());
  return Rates{rates[rates.size() / 2], rates.front(), rates.back()};
}

}  // namespace tdm::bench
