#pragma once
// Rng: the only source of randomness. Seeded explicitly from config and passed by
// reference into every function that draws; no global generator anywhere.
// Not thread-safe: one Rng per thread of use. Its full state can be saved and restored
// (checkpoints), so a resumed run draws the same numbers it would have drawn.

#include <cstdint>
#include <random>
#include <string>

#include "common/status.h"

namespace tdm::common {

class Rng {
 public:
  explicit Rng(uint64_t seed = 0) { Seed(seed); }

  void Seed(uint64_t seed);
  // A new independent seed drawn from this stream (to seed child Rngs deterministically).
  uint64_t NextSeed() { return engine_(); }

  // Uniform in [lo, hi).
  double Uniform(double lo = 0.0, double hi = 1.0) {
    return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(engine_);
  }
  // Uniform integer in [lo, hi] (both inclusive). Requires lo <= hi.
  int64_t UniformInt(int64_t lo, int64_t hi) { return std::uniform_int_distribution<int64_t>(lo, hi)(engine_); }
  double Normal(double mean = 0.0, double stddev = 1.0) { return mean + stddev * normal_(engine_); }
  bool Bernoulli(double p) { return Uniform() < p; }

  std::mt19937_64& engine() { return engine_; }

  // Text form of the full state (engine and the normal distribution's cached value).
  std::string SaveState() const;
  // Restores a state from SaveState(); InvalidArgument if `state` does not parse.
  Status RestoreState(const std::string& state);

 private:
  std::mt19937_64 engine_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace tdm::common
