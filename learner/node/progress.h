#pragma once
// progress.csv: one row per evaluation, written by tdm-train and by the distributed
// learner alike, so runs of either kind plot the same way.

#include <cstdint>
#include <string>

#include "common/status.h"

namespace tdm::learner {

struct EvalRow {
  int64_t env_steps = 0;
  int64_t updates = 0;
  int64_t episodes = 0;
  double final_distance_mean = 0;
  double final_distance_std = 0;
  double critic_loss = 0;   // mean over the updates since the previous row
  double policy_loss = 0;
  double q_mean = 0;
  double updates_per_s = 0;   // since the previous row
  double env_steps_per_s = 0;
  double wall_s = 0;
  int64_t replay_size = 0;
  int64_t nonfinite_updates = 0;
  int64_t sim_truncations = 0;
  int64_t rejected_episodes = 0;
};

// Creates (truncates) `path` with the header line.
Status StartProgressCsv(const std::string& path);
// Appends one row.
Status AppendProgressCsv(const std::string& path, const EvalRow& row);

}  // namespace tdm::learner
