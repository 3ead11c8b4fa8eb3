#pragma once
// Range checks shared by the config pipeline (common/proto/config_validate.cc, which checks
// a whole ExperimentConfig) and components that take one config block directly (the planner
// takes common::PlannerConfig). One home for each block's ranges, so a planner built in code
// is held to what a config file is. Pure; no protobuf.

#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "common/config.h"
#include "common/status.h"

namespace tdm::common {

// Collects "<path>: <value> (expected <what>)" lines.
class ConfigProblems {
 public:
  template <typename T>
  void Expect(bool ok, const std::string& path, const T& value, const std::string& expected) {
    if (!ok) lines_.push_back(fmt::format("{}: {} (expected {})", path, value, expected));
  }
  void Add(std::string line) { lines_.push_back(std::move(line)); }
  std::vector<std::string>& lines() { return lines_; }
  bool empty() const { return lines_.empty(); }

 private:
  std::vector<std::string> lines_;
};

// The planner block's ranges (config.proto's comments), paths under `path`.
void CheckPlannerConfig(const PlannerConfig& config, const std::string& path, ConfigProblems* problems);

// OK, or InvalidArgument "<what>: N problem(s):" with one indented line each.
Status ProblemsToStatus(const std::string& what, const std::vector<std::string>& problems);

}  // namespace tdm::common
