#pragma once
// TdmLearner: the TDM networks, their optimisers and target copies, and the DDPG-style
// update of docs/reference.md §1.3 (the reference implementation's order). The baselines
// (config.algorithm DDPG, DDPG_SPARSE, HER; common/config.h) run the same update with a
// scalar critic Q(s, a, g) = f, their own reward and no horizon:
//   1. policy step: a_pi = pi(s, g, tau); loss = -mean Q(s, a_pi, g, tau) (over batch and
//      goal dims) + w * mean sum max(0, |pre_tanh| - margin)^2; Adam on the policy;
//   2. critic step: y = r + (1 - done) * gamma * Q'(s', pi'(s', g, tau-1), g, tau-1);
//      Huber (or MSE) of Q(s, a, g, tau) - y, mean over every element; Adam on the critic;
//   3. target update: polyak every update, or a hard copy every N updates.
// The robust variant (optim.twin_critics, target_policy_noise, policy_update_period;
// docs/robust_tdm.md) changes three things, as TD3 did for DDPG: a second critic trained on the
// same targets, with the target's Q' the elementwise min of both target critics; clipped Gaussian
// noise on pi'(s', ...) in the target; the policy step and the polyak update only every
// `policy_update_period` updates. Policy steps, evaluation and planners use the first critic.
// The target noise is drawn from a stream seeded by (a seed drawn at Create, the update count),
// so a resumed run draws what the uninterrupted one would.
// Both steps read the parameters as they were before the update, so they are independent:
// with threads = 2 the critic step runs on a second core while the policy step runs on
// the calling thread; the only ordering is that the critic's Adam step waits until the
// policy step has finished reading the critic. Results are bit-identical to threads = 1.
//
// A step whose loss or gradient is not finite is skipped (that network's parameters and
// moments stay unchanged) and counted.
// Not thread-safe: one owner thread calls Update() and the accessors (policy() and critic()
// refresh a cached copy when there is an input normalisation); it owns its worker thread.

#include <atomic>
#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "common/adam.h"
#include "common/config.h"
#include "common/env_spec.h"
#include "common/mlp.h"
#include "common/rng.h"
#include "common/status.h"
#include "common/worker_thread.h"
#include "learner/batch.h"
#include "learner/tdm_targets.h"

namespace tdm::learner {

struct UpdateStats {
  double critic_loss = 0;         // Huber/MSE of Q - y
  double policy_loss = 0;         // -mean Q(s, pi(s, g, tau), g, tau) (+ penalty)
  double q_mean = 0;              // mean Q(s, a, g, tau) over the batch
  double q_min = 0;               // its smallest element
  double target_mean = 0;         // mean y
  double critic_grad_norm = 0;    // L2 norm of the critic's loss gradient (before Adam)
  double policy_grad_norm = 0;    // L2 norm of the policy's loss gradient (before Adam)
  double pre_tanh_saturated = 0;  // share of the policy's pre-tanh outputs with |z| > kSaturatedPreTanh
  bool critic_skipped = false;    // non-finite loss or gradient: no critic step
  bool policy_skipped = false;    // non-finite loss or gradient: no policy step
};

// A pre-tanh output this large has tanh within 0.5% of the bound: its gradient is < 1% of
// the linear one, so a policy stuck there hardly learns (learning health, progress.csv).
inline constexpr float kSaturatedPreTanh = 3.0f;

struct LearnerCounters {
  int64_t updates = 0;
  int64_t critic_nonfinite = 0;
  int64_t policy_nonfinite = 0;
};

// A fixed affine map of the networks' observation, action and goal inputs, x_n = (x - mean) .* scale
// (after rlkit's TdmNormalizer, docs/reference.md §1.1; the tau input stays raw, and Q = -|f - g|
// keeps the raw goal, where rlkit's compares f with the normalised goal). The learner trains its
// networks on normalised inputs; everyone else runs them on raw inputs through copies whose
// first layer has the map folded in (TdmLearner::policy(), critic()).
struct InputNormalization {
  Eigen::VectorXf obs_mean, obs_scale;        // observation_dim each
  Eigen::VectorXf action_mean, action_scale;  // action_dim each
  Eigen::VectorXf goal_mean, goal_scale;      // goal_dim each
};

// The normalisation from sample columns (features x samples): each feature's mean, and
// 1 / max(its standard deviation, kMinInputDeviation), so a feature that hardly varies in the
// samples (a puck the random arm never touched) is centred and scaled by at most 100, not blown
// up. `goals` are rollout goals (rlkit draws them from the task's goal distribution).
// InvalidArgument if a matrix is empty or holds a non-finite value.
inline constexpr float kMinInputDeviation = 0.01f;
Result<InputNormalization> ComputeInputNormalization(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& actions,
                                                     const Eigen::MatrixXf& goals);

// Whether `n` fits `spec` (sizes) and is usable (means within +-kMaxInputMean, scales in
// (0, kMaxInputScale]); InvalidArgument naming the first bad field, index, value and what was
// expected.
inline constexpr float kMaxInputMean = 1e6f;
inline constexpr float kMaxInputScale = 1e4f;
Status CheckInputNormalization(const InputNormalization& n, const common::EnvSpec& spec);

// Network input layouts (rows of the column-per-sample matrices).
int PolicyInputDim(const common::EnvSpec& spec);  // [s; g; tau]
int CriticInputDim(const common::EnvSpec& spec);  // [s; a; g; tau]
void FillPolicyInput(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& goal, const Eigen::VectorXf& tau,
                     float tau_offset, Eigen::MatrixXf* input);
void FillCriticInput(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& action, const Eigen::MatrixXf& goal,
                     const Eigen::VectorXf& tau, float tau_offset, Eigen::MatrixXf* input);

class TdmLearner {
 public:
  // Builds and initialises the networks (rlkit initialisation drawn from `init_rng`).
  // InvalidArgument if the config does not fit the spec (batch or widths not positive,
  // threads not 1 or 2, goal weights of the wrong size).
  static Result<std::unique_ptr<TdmLearner>> Create(const common::EnvSpec& spec, const common::ExperimentConfig& config,
                                                    common::Rng& init_rng);
  ~TdmLearner();
  TdmLearner(const TdmLearner&) = delete;
  TdmLearner& operator=(const TdmLearner&) = delete;

  // One update on `batch` (dims must match the spec; checked). Never throws.
  UpdateStats Update(const Batch& batch);

  // Fixes the input normalisation (CheckInputNormalization first; on error nothing changes).
  // Set it before the first update: the networks' meaning changes with it.
  Status SetInputNormalization(const InputNormalization& normalization);
  bool has_input_normalization() const { return normalized_; }
  const InputNormalization& input_normalization() const { return normalization_; }

  // The networks as actors, planners and evaluation run them, on raw inputs: the trained
  // ones, or with an input normalisation copies of them with it folded into the first layer
  // (made when asked for after a change).
  const common::Mlp& policy() const;
  const common::Mlp& critic() const;
  // The networks as trained (on normalised inputs when there is a normalisation), their
  // targets and optimisers: what a checkpoint keeps.
  const common::Mlp& trained_policy() const { return policy_; }
  const common::Mlp& trained_critic() const { return critic_; }
  const common::Mlp& target_policy() const { return target_policy_; }
  const common::Mlp& target_critic() const { return target_critic_; }
  // optim.twin_critics only: the second critic (nullptr otherwise), its target and optimiser
  const common::Mlp* trained_critic2() const { return twin_ ? &critic2_ : nullptr; }
  const common::Mlp* target_critic2() const { return twin_ ? &target_critic2_ : nullptr; }
  const common::Adam* critic2_optimizer() const { return twin_ ? &critic2_adam_ : nullptr; }
  common::Mlp* mutable_critic2() { return twin_ ? &critic2_ : nullptr; }
  common::Mlp* mutable_target_critic2() { return twin_ ? &target_critic2_ : nullptr; }
  common::Adam* mutable_critic2_optimizer() { return twin_ ? &critic2_adam_ : nullptr; }
  // Writes through these must not outlive the next policy() / critic() call: the folded
  // copies are marked stale here, when the reference is handed out.
  common::Mlp& mutable_policy() {
    folded_stale_ = true;
    return policy_;
  }
  common::Mlp& mutable_critic() {
    folded_stale_ = true;
    return critic_;
  }
  common::Mlp& mutable_target_policy() { return target_policy_; }
  common::Mlp& mutable_target_critic() { return target_critic_; }
  common::Adam& policy_optimizer() { return policy_adam_; }
  common::Adam& critic_optimizer() { return critic_adam_; }
  const common::Adam& policy_optimizer() const { return policy_adam_; }
  const common::Adam& critic_optimizer() const { return critic_adam_; }
  const LearnerCounters& counters() const { return counters_; }
  void set_counters(const LearnerCounters& counters) { counters_ = counters; }
  const common::EnvSpec& spec() const { return spec_; }
  const common::ExperimentConfig& config() const { return config_; }
  // Training FLOPs of one update at batch size B (GEMMs only), for reporting.
  double FlopsPerUpdate(int batch) const;

 private:
  TdmLearner(const common::EnvSpec& spec, const common::ExperimentConfig& config);
  void PolicyStep(const Batch& batch, UpdateStats* stats);
  void CriticGradients(const Batch& batch, UpdateStats* stats);
  // Q(s, a, g, tau) of `critic` against target_, its loss and gradient; false if not finite
  bool CriticLossGradient(const Batch& batch, const common::Mlp& critic, common::MlpWorkspace* ws,
                          Eigen::VectorXf* grad, double* loss);
  void CriticApply(UpdateStats* stats);
  // pi'(s', g, tau - 1) plus the clipped target noise of this update (optim.target_policy_noise)
  void AddTargetNoise(Eigen::MatrixXf* action);
  bool PolicyTurn() const;
  void UpdateTargets();
  // x_n = (x - mean) .* scale per input row (tau's row: 0 and 1)
  struct InputMap {
    Eigen::VectorXf mean, scale;
  };
  // `input` (one network's input rows) through `map` when there is a normalisation
  void Normalize(const InputMap& map, Eigen::MatrixXf* input) const;
  void RefreshFolded() const;

  common::EnvSpec spec_;
  common::ExperimentConfig config_;
  Eigen::VectorXf goal_weights_;
  bool tdm_ = true;  // false: a baseline (scalar Q, its own reward, no horizon)
  BaselineReward baseline_reward_;
  common::Mlp policy_, critic_, target_policy_, target_critic_;
  common::Adam policy_adam_, critic_adam_;
  bool twin_ = false;                     // optim.twin_critics
  common::Mlp critic2_, target_critic2_;  // twin_ only (else empty copies)
  common::Adam critic2_adam_;
  uint64_t target_noise_seed_ = 0;  // optim.target_policy_noise > 0 only
  Eigen::MatrixXf noisy_action_, next_q2_;
  LearnerCounters counters_;
  bool normalized_ = false;
  InputNormalization normalization_;
  InputMap policy_map_, critic_map_;                   // the normalisation laid out per network input row
  mutable common::Mlp folded_policy_, folded_critic_;  // raw-input copies (normalized_ only)
  mutable bool folded_stale_ = true;
  std::unique_ptr<common::WorkerThread> worker_;  // only with threads == 2
  std::atomic<bool> critic_reads_done_{false};

  // policy-step scratch (calling thread)
  Eigen::MatrixXf policy_in_, critic_in_pi_, dloss_df_pi_, dloss_da_, dloss_dpre_, q_pi_;
  Eigen::VectorXf policy_grad_;
  common::MlpWorkspace ws_policy_, ws_critic_pi_;
  // critic-step scratch (worker thread when threads == 2)
  Eigen::MatrixXf next_policy_in_, next_critic_in_, critic_in_, next_q_, reward_, target_, q_, dloss_dq_, dloss_df_,
      residual_sign_;
  Eigen::VectorXf done_, critic_grad_, critic2_grad_;
  bool critic_grad_ok_ = false, critic2_grad_ok_ = false;
  common::MlpWorkspace ws_target_policy_, ws_target_critic_, ws_critic_, ws_target_critic2_, ws_critic2_;
};

}  // namespace tdm::learner
