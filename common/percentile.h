#pragma once
// Percentile: the nearest-rank quantile of a sample, for the latency figures nodes publish
// in their stats and the benches print. Pure.

#include <algorithm>
#include <cstddef>
#include <vector>

namespace tdm::common {

// The value at quantile p in [0, 1] of `v`: v sorted, index floor(p * n) clamped to n - 1
// (so p = 1 is the maximum). 0 when `v` is empty.
inline double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())))];
}

}  // namespace tdm::common
