#pragma once
// The wire names of the plan modes (common::PlanMode, common/config.h): one table for the
// planner, the actors that ask it and the codec that checks requests. Pure.

#include <optional>
#include <string_view>

#include "common/config.h"

namespace tdm::common {

struct PlanModeEntry {
  PlanMode mode;
  const char* name;
};
inline constexpr PlanModeEntry kPlanModes[] = {{PlanMode::kDirect, "direct"},
                                               {PlanMode::kGoalSampling, "goal_sampling"},
                                               {PlanMode::kMultiStep, "multi_step"},
                                               {PlanMode::kModelBased, "model_based"},
                                               {PlanMode::kPusherStages, "pusher_stages"}};
// For error messages: the names above, comma separated.
inline constexpr const char* kPlanModeNames = "direct, goal_sampling, multi_step, model_based, pusher_stages";

inline const char* PlanModeName(PlanMode mode) {
  for (const auto& m : kPlanModes) {
    if (m.mode == mode) return m.name;
  }
  return "unknown";
}

// The modes a NORM critic (Q = -|f|, no predicted state) can act in: they plan through the
// policy alone, never through the critic's f.
inline bool ActsWithoutPredictedState(PlanMode mode) {
  return mode == PlanMode::kDirect || mode == PlanMode::kPusherStages;
}

inline std::optional<PlanMode> PlanModeFromName(std::string_view name) {
  for (const auto& m : kPlanModes) {
    if (name == m.name) return m.mode;
  }
  return std::nullopt;
}

}  // namespace tdm::common
