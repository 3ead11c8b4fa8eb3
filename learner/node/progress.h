#pragma once
// progress.csv: one row per evaluation, written by tdm-train and by the distributed
// learner alike, so runs of either kind plot the same way.

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "learner/tdm_learner.h"

namespace tdm::learner {

struct EvalRow {
  int64_t env_steps = 0;
  int64_t updates = 0;
  int64_t episodes = 0;
  double final_distance_mean = 0;
  double final_distance_std = 0;
  double critic_loss = 0;  // mean over the updates since the previous row (MODEL_BASED: the dynamics loss)
  double policy_loss = 0;
  double q_mean = 0;
  double updates_per_s = 0;  // since the previous row
  double env_steps_per_s = 0;
  double wall_s = 0;
  int64_t replay_size = 0;
  int64_t nonfinite_updates = 0;
  int64_t sim_truncations = 0;
  int64_t rejected_episodes = 0;
};

// Running means of the update losses between two progress rows.
struct UpdateAverages {
  double critic_loss_sum = 0, policy_loss_sum = 0, q_sum = 0;
  int64_t count = 0;

  void Add(const UpdateStats& stats) {
    critic_loss_sum += stats.critic_loss;
    policy_loss_sum += stats.policy_loss;
    q_sum += stats.q_mean;
    ++count;
  }
  double critic_loss() const { return count > 0 ? critic_loss_sum / count : 0.0; }
  double policy_loss() const { return count > 0 ? policy_loss_sum / count : 0.0; }
  // Writes the means into `row` (left as they are when no update happened) and restarts.
  void MoveInto(EvalRow* row) {
    if (count > 0) {
      row->critic_loss = critic_loss();
      row->policy_loss = policy_loss();
      row->q_mean = q_sum / count;
    }
    *this = UpdateAverages{};
  }
};

// Creates (truncates) `path` with the header line.
Status StartProgressCsv(const std::string& path);
// Appends one row.
Status AppendProgressCsv(const std::string& path, const EvalRow& row);
// Reads a progress.csv written by the two above (for resuming a run). NotFound if missing;
// DataLoss naming the line if the header or a row does not parse.
Result<std::vector<EvalRow>> ReadProgressCsv(const std::string& path);

}  // namespace tdm::learner
