#pragma once
// progress.csv: one row per evaluation, written by tdm-train and by the distributed
// learner alike, so runs of either kind plot the same way.

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "common/status.h"
#include "learner/batch.h"
#include "learner/relabel.h"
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
  // The learner's health over the updates since the previous row (NaN where not measured: a
  // model-based run, a row without updates, or a row of an older progress.csv).
  static constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  double q_min = kNone;               // the smallest Q of any batch
  double target_mean = kNone;         // mean TD target y
  double critic_grad_norm = kNone;    // mean L2 norm of the critic's gradient
  double policy_grad_norm = kNone;    // mean L2 norm of the policy's gradient
  double pre_tanh_saturated = kNone;  // share of the policy's pre-tanh outputs with |z| > 3
  double actions_at_bound = kNone;    // share of the sampled (executed) actions within 0.001 of +-1
  double replay_age_mean = kNone;     // mean age of the sampled transitions [transitions inserted since]
  double rollout_goal_share = kNone;  // share of sampled rows that kept their rollout goal
  double tau_mean = kNone;            // mean sampled tau
  // The evaluation's distance over the second half of each episode's steps (the state after
  // each), then over the episodes: near the final distance for a policy that arrives and holds
  // its goal, far above it for one that only passes through it at the last step, where the
  // final distance is one moment (docs/learning_health.md §9). NaN without an evaluation, and in
  // a row of an older progress.csv.
  double late_distance_mean = kNone;
};

// Running means of the update losses and the learner's health between two progress rows.
struct UpdateAverages {
  double critic_loss_sum = 0, policy_loss_sum = 0, q_sum = 0;
  int64_t count = 0;
  // health (TDM learner updates only)
  double q_min = EvalRow::kNone, target_sum = 0, critic_grad_sum = 0, policy_grad_sum = 0, saturated_sum = 0;
  double at_bound_sum = 0, age_sum = 0, rollout_sum = 0, tau_sum = 0;
  int64_t health_count = 0;

  void Add(const UpdateStats& stats) {
    critic_loss_sum += stats.critic_loss;
    policy_loss_sum += stats.policy_loss;
    q_sum += stats.q_mean;
    ++count;
  }
  // The health of one TDM (or baseline) update on `batch`, sampled with `provenance` from a
  // replay that had `inserted` transitions inserted.
  void AddHealth(const UpdateStats& stats, const Batch& batch, const std::vector<GoalProvenance>& provenance,
                 int64_t inserted);
  double critic_loss() const { return count > 0 ? critic_loss_sum / count : 0.0; }
  double policy_loss() const { return count > 0 ? policy_loss_sum / count : 0.0; }
  // Writes the means into `row` (left as they are when no update happened) and restarts.
  void MoveInto(EvalRow* row);
};

// Creates (truncates) `path` with the header line.
Status StartProgressCsv(const std::string& path);
// Appends one row.
Status AppendProgressCsv(const std::string& path, const EvalRow& row);
// The header and `rows`, replacing the file atomically (atomic_file.h): a kill at any moment
// leaves the old file or the new one, whole (a resume rewrites the curve up to its checkpoint).
Status WriteProgressCsv(const std::string& path, const std::vector<EvalRow>& rows);
// Reads a progress.csv written by the two above (for resuming a run). NotFound if missing;
// DataLoss naming the line if the header or a row does not parse.
Result<std::vector<EvalRow>> ReadProgressCsv(const std::string& path);

}  // namespace tdm::learner
