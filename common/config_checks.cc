#include "common/config_checks.h"

#include <cmath>

namespace tdm::common {

void CheckPlannerConfig(const PlannerConfig& pl, const std::string& path, ConfigProblems* p) {
  p->Expect(pl.threads == 1 || pl.threads == 2, path + ".threads", pl.threads, "1 or 2");
  p->Expect(pl.precision == PlannerPrecision::kFp32 || pl.precision == PlannerPrecision::kBf16, path + ".precision",
            static_cast<int>(pl.precision), "FP32 or BF16");
  p->Expect(pl.num_candidates >= 1 && pl.num_candidates <= 1000000, path + ".num_candidates", pl.num_candidates,
            "in [1, 1000000]");
  p->Expect(pl.cem_iterations >= 0 && pl.cem_iterations <= 100, path + ".cem_iterations", pl.cem_iterations,
            "in [0, 100]");
  p->Expect(pl.cem_population >= 2 && pl.cem_population <= 1000000, path + ".cem_population", pl.cem_population,
            "in [2, 1000000]");
  p->Expect(pl.cem_elite_fraction > 0 && pl.cem_elite_fraction <= 1, path + ".cem_elite_fraction",
            pl.cem_elite_fraction, "in (0, 1]");
  p->Expect(pl.segment_steps >= 1, path + ".segment_steps", pl.segment_steps, ">= 1");
  p->Expect(pl.intermediate_margin >= 0 && std::isfinite(pl.intermediate_margin), path + ".intermediate_margin",
            pl.intermediate_margin, ">= 0, finite");
  p->Expect(pl.constraint_weight >= 0 && std::isfinite(pl.constraint_weight), path + ".constraint_weight",
            pl.constraint_weight, ">= 0, finite");
  p->Expect(pl.model_sequences >= 1 && pl.model_sequences <= 1000000, path + ".model_sequences", pl.model_sequences,
            "in [1, 1000000]");
  p->Expect(pl.model_horizon >= 1 && pl.model_horizon <= 1000, path + ".model_horizon", pl.model_horizon,
            "in [1, 1000]");
  p->Expect(pl.stage_hand_lead >= 0 && pl.stage_hand_lead <= 1, path + ".stage_hand_lead", pl.stage_hand_lead,
            "in [0, 1]");
}

Status ProblemsToStatus(const std::string& what, const std::vector<std::string>& problems) {
  if (problems.empty()) return OkStatus();
  std::string message = fmt::format("{}: {} problem{}:", what, problems.size(), problems.size() == 1 ? "" : "s");
  for (const std::string& line : problems) message += "\n  " + line;
  return InvalidArgumentError(std::move(message));
}

}  // namespace tdm::common
