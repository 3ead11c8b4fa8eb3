#pragma once
// SampleRng: a small, fast generator for the planner's bulk draws (10,000 candidates x 14
// dims per plan), where std::uniform_real_distribution over mt19937_64 would cost more than
// the networks' first layer. xoshiro128+ (Blackman & Vigna) on 32-bit floats; seeded from a
// common::Rng so plans stay deterministic under the run's seed.
// Not thread-safe: one owner thread.

#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "common/status.h"

namespace tdm::planner {

class SampleRng {
 public:
  explicit SampleRng(uint64_t seed) { Seed(seed); }

  void Seed(uint64_t seed) {
    // splitmix64 expands the seed into the four state words (never all zero)
    for (uint32_t& word : s_) {
      seed += 0x9E3779B97F4A7C15ull;
      uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      word = static_cast<uint32_t>((z ^ (z >> 31)) >> 16);
    }
    if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0) s_[0] = 1;
  }

  uint32_t NextU32() {
    const uint32_t result = s_[0] + s_[3];
    const uint32_t t = s_[1] << 9;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = (s_[3] << 11) | (s_[3] >> 21);
    return result;
  }

  // Uniform in [0, 1): the top 24 bits as a float mantissa.
  float Uniform01() { return static_cast<float>(NextU32() >> 8) * (1.0f / 16777216.0f); }
  float Uniform(float lo, float hi) { return lo + (hi - lo) * Uniform01(); }

  // Standard normal (Box-Muller; the second value is cached).
  float Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const float u1 = 1.0f - Uniform01();  // (0, 1]
    const float u2 = Uniform01();
    const float r = std::sqrt(-2.0f * std::log(u1));
    spare_ = r * std::sin(6.2831853f * u2);
    has_spare_ = true;
    return r * std::cos(6.2831853f * u2);
  }

  // The whole state as text (the four words, the cached normal), for checkpoints.
  std::string SaveState() const {
    uint32_t spare_bits = 0;
    std::memcpy(&spare_bits, &spare_, sizeof(spare_bits));
    char text[96];
    std::snprintf(text, sizeof(text), "%08" PRIx32 " %08" PRIx32 " %08" PRIx32 " %08" PRIx32 " %d %08" PRIx32, s_[0],
                  s_[1], s_[2], s_[3], has_spare_ ? 1 : 0, spare_bits);
    return text;
  }
  // Restores a SaveState() string; InvalidArgument (and no change) if it does not parse.
  Status RestoreState(const std::string& state) {
    uint32_t words[4], spare_bits = 0;
    int has_spare = 0, used = 0;
    if (std::sscanf(state.c_str(), "%" SCNx32 " %" SCNx32 " %" SCNx32 " %" SCNx32 " %d %" SCNx32 "%n", &words[0],
                    &words[1], &words[2], &words[3], &has_spare, &spare_bits, &used) != 6 ||
        static_cast<size_t>(used) != state.size() || (has_spare != 0 && has_spare != 1) ||
        (words[0] | words[1] | words[2] | words[3]) == 0) {
      return InvalidArgumentError("SampleRng::RestoreState: '" + state +
                                  "' is not a state (expected 4 hex words, 0 or 1, a hex word; not all words 0)");
    }
    std::memcpy(s_, words, sizeof(s_));
    has_spare_ = has_spare == 1;
    std::memcpy(&spare_, &spare_bits, sizeof(spare_));
    return OkStatus();
  }

 private:
  uint32_t s_[4];
  bool has_spare_ = false;
  float spare_ = 0.0f;
};

}  // namespace tdm::planner
