#include "common/rng.h"

#include <sstream>

namespace tdm::common {

void Rng::Seed(uint64_t seed) {
  // spread small consecutive seeds over the whole state
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32), 0x7d3au};
  engine_.seed(seq);
  normal_.reset();
}

std::string Rng::SaveState() const {
  std::ostringstream out;
  out << engine_ << ' ' << normal_;
  return out.str();
}

Status Rng::RestoreState(const std::string& state) {
  std::istringstream in(state);
  std::mt19937_64 engine;
  std::normal_distribution<double> normal;
  in >> engine >> normal;
  if (in.fail())
    return InvalidArgumentError("Rng::RestoreState: state string does not parse (" + std::to_string(state.size()) +
                                " bytes)");
  engine_ = engine;
  normal_ = normal;
  return OkStatus();
}

}  // namespace tdm::common
