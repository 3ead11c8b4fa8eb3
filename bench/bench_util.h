#pragma once
// Timing helper shared by the bench binaries: median rate over repeats of a timed loop.

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <vector>

namespace tdm::bench {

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
