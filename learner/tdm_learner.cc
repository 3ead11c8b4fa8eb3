#include "learner/tdm_learner.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include <fmt/format.h>

#include "common/check.h"
#include "common/elementwise.h"
#include "common/tdm_networks.h"
#include "learner/tdm_targets.h"

namespace tdm::learner {

using common::CriticStructure;
using common::MatrixXf;
using common::Mlp;
using common::MlpShape;
using common::OutputActivation;
using common::OutputGradient;

int PolicyInputDim(const common::EnvSpec& spec) { return spec.observation_dim + spec.goal_dim() + 1; }
int CriticInputDim(const common::EnvSpec& spec) { return spec.observation_dim + spec.action_dim + spec.goal_dim() + 1; }

void FillPolicyInput(const MatrixXf& obs, const MatrixXf& goal, const Eigen::VectorXf& tau, float tau_offset,
                     MatrixXf* input) {
  const Eigen::Index o = obs.rows(), g = goal.rows();
  input->resize(o + g + 1, obs.cols());
  input->topRows(o) = obs;
  input->middleRows(o, g) = goal;
  input->row(o + g) = (tau.array() + tau_offset).matrix().transpose();
}

void FillCriticInput(const MatrixXf& obs, const MatrixXf& action, const MatrixXf& goal, const Eigen::VectorXf& tau,
                     float tau_offset, MatrixXf* input) {
  const Eigen::Index o = obs.rows(), a = action.rows(), g = goal.rows();
  input->resize(o + a + g + 1, obs.cols());
  input->topRows(o) = obs;
  input->middleRows(o, a) = action;
  input->middleRows(o + a, g) = goal;
  input->row(o + a + g) = (tau.array() + tau_offset).matrix().transpose();
}

namespace {

Status CheckPart(const char* name, const Eigen::VectorXf& mean, const Eigen::VectorXf& scale, int dim) {
  if (mean.size() != dim || scale.size() != dim) {
    return InvalidArgumentError(fmt::format("input normalisation {}: {} means and {} scales (expected {} each)", name,
                                            mean.size(), scale.size(), dim));
  }
  for (int i = 0; i < dim; ++i) {
    if (!(std::abs(mean[i]) <= kMaxInputMean)) {
      return InvalidArgumentError(fmt::format("input normalisation {}_mean[{}]: {} (expected in [-{:g}, {:g}])", name,
                                              i, mean[i], kMaxInputMean, kMaxInputMean));
    }
    if (!(scale[i] > 0 && scale[i] <= kMaxInputScale)) {
      return InvalidArgumentError(fmt::format("input normalisation {}_scale[{}]: {} (expected in (0, {:g}])", name, i,
                                              scale[i], kMaxInputScale));
    }
  }
  return OkStatus();
}

Status MomentsOf(const char* name, const MatrixXf& x, Eigen::VectorXf* mean, Eigen::VectorXf* scale) {
  if (x.rows() == 0 || x.cols() == 0)
    return InvalidArgumentError(fmt::format("input normalisation {}: no samples (expected at least one)", name));
  if (!x.allFinite()) return InvalidArgumentError(fmt::format("input normalisation {}: a non-finite sample", name));
  const Eigen::MatrixXd xd = x.cast<double>();
  const Eigen::VectorXd m = xd.rowwise().mean();
  const Eigen::VectorXd sd = ((xd.colwise() - m).array().square().rowwise().mean()).sqrt();
  *mean = m.cast<float>();
  *scale = sd.array().max(static_cast<double>(kMinInputDeviation)).inverse().cast<float>().matrix();
  return OkStatus();
}

// x_n = W (x - m) .* c + b  ==  (W diag(c)) x + (b - W (c .* m)): the first layer of `trained`
// rewritten to take raw inputs.
void FoldInto(const Mlp& trained, const Eigen::VectorXf& mean, const Eigen::VectorXf& scale, Mlp* folded) {
  folded->params() = trained.params();
  const Eigen::Map<const MatrixXf> w = trained.weight(0);
  folded->weight(0) = w * scale.asDiagonal();
  folded->bias(0) = trained.bias(0) - w * scale.cwiseProduct(mean);
}

common::AdamConfig AdamFor(const common::OptimConfig& optim, double lr) {
  return common::AdamConfig{lr, optim.adam_beta1, optim.adam_beta2, optim.adam_eps};
}
bool WidthsOk(const std::vector<int>& hidden) {
  for (int w : hidden) {
    if (w <= 0) return false;
  }
  return true;
}

}  // namespace

Result<InputNormalization> ComputeInputNormalization(const MatrixXf& obs, const MatrixXf& actions,
                                                     const MatrixXf& goals) {
  InputNormalization n;
  TDM_RETURN_IF_ERROR(MomentsOf("obs", obs, &n.obs_mean, &n.obs_scale));
  TDM_RETURN_IF_ERROR(MomentsOf("action", actions, &n.action_mean, &n.action_scale));
  TDM_RETURN_IF_ERROR(MomentsOf("goal", goals, &n.goal_mean, &n.goal_scale));
  return n;
}

Status CheckInputNormalization(const InputNormalization& n, const common::EnvSpec& spec) {
  TDM_RETURN_IF_ERROR(CheckPart("obs", n.obs_mean, n.obs_scale, spec.observation_dim));
  TDM_RETURN_IF_ERROR(CheckPart("action", n.action_mean, n.action_scale, spec.action_dim));
  return CheckPart("goal", n.goal_mean, n.goal_scale, spec.goal_dim());
}

TdmLearner::TdmLearner(const common::EnvSpec& spec, const common::ExperimentConfig& config)
    : spec_(spec),
      config_(config),
      policy_(common::TdmPolicyShape(spec, config.policy)),
      critic_(common::CriticShape(spec, config)),
      target_policy_(policy_),
      target_critic_(critic_),
      policy_adam_(policy_.num_params(), AdamFor(config.optim, config.optim.policy_lr)),
      critic_adam_(critic_.num_params(), AdamFor(config.optim, config.optim.critic_lr)),
      twin_(config.optim.twin_critics),
      critic2_(critic_),
      target_critic2_(critic_),
      critic2_adam_(twin_ ? critic_.num_params() : 0, AdamFor(config.optim, config.optim.critic_lr)),
      folded_policy_(policy_),
      folded_critic_(critic_) {
  tdm_ = common::IsTdm(config.algorithm);
  baseline_reward_ = BaselineRewardFor(config);
  goal_weights_.resize(spec.goal_dim());
  for (int i = 0; i < spec.goal_dim(); ++i) goal_weights_[i] = static_cast<float>(spec.goal.weights[i]);
}

Result<std::unique_ptr<TdmLearner>> TdmLearner::Create(const common::EnvSpec& spec,
                                                       const common::ExperimentConfig& config, common::Rng& init_rng) {
  std::string problems;
  if (spec.observation_dim <= 0 || spec.action_dim <= 0 || spec.goal_dim() <= 0) {
    problems += fmt::format(" spec dims obs={} action={} goal={} (expected > 0);", spec.observation_dim,
                            spec.action_dim, spec.goal_dim());
  }
  if (static_cast<int>(spec.goal.weights.size()) != spec.goal_dim()) {
    problems += fmt::format(" goal.weights has {} entries (expected {});", spec.goal.weights.size(), spec.goal_dim());
  }
  for (const std::string& problem : common::ShapedRewardProblems(spec.shaped_reward, spec.goal, spec.observation_dim))
    problems += " " + problem + ";";
  if (config.optim.batch_size <= 0)
    problems += fmt::format(" optim.batch_size {} (expected > 0);", config.optim.batch_size);
  if (!WidthsOk(config.policy.hidden) || !WidthsOk(config.critic.hidden)) problems += " hidden widths (expected > 0);";
  for (const auto& [name, net] :
       {std::pair<const char*, const common::NetworkConfig*>{"critic", &config.critic}, {"policy", &config.policy}}) {
    if (!common::HiddenBiasInitOk(net->hidden_bias_init))
      problems += fmt::format(" {}.hidden_bias_init {} (expected in [-1, 1]);", name, net->hidden_bias_init);
  }
  if (config.run.threads != 1 && config.run.threads != 2) {
    problems += fmt::format(" run.threads {} (expected 1 or 2);", config.run.threads);
  }
  if (!problems.empty()) return InvalidArgumentError("TdmLearner::Create:" + problems);

  std::unique_ptr<TdmLearner> learner(new TdmLearner(spec, config));
  learner->policy_.InitRlkit(init_rng, common::Mlp::kRlkitLastInit, static_cast<float>(config.policy.hidden_bias_init));
  learner->critic_.InitRlkit(init_rng, common::Mlp::kRlkitLastInit, static_cast<float>(config.critic.hidden_bias_init));
  learner->target_policy_ = learner->policy_;
  learner->target_critic_ = learner->critic_;
  // drawn only when used, so a run without them initialises as before
  if (learner->twin_) {
    learner->critic2_.InitRlkit(init_rng, common::Mlp::kRlkitLastInit,
                                static_cast<float>(config.critic.hidden_bias_init));
    learner->target_critic2_ = learner->critic2_;
  }
  if (config.optim.target_policy_noise > 0) learner->target_noise_seed_ = init_rng.NextSeed();
  if (config.run.threads == 2) learner->worker_ = std::make_unique<common::WorkerThread>();
  return learner;
}

TdmLearner::~TdmLearner() = default;

Status TdmLearner::SetInputNormalization(const InputNormalization& normalization) {
  TDM_RETURN_IF_ERROR(CheckInputNormalization(normalization, spec_));
  normalization_ = normalization;
  normalized_ = true;
  const InputNormalization& n = normalization_;
  const Eigen::VectorXf zero = Eigen::VectorXf::Zero(1), one = Eigen::VectorXf::Ones(1);  // tau stays raw
  policy_map_.mean.resize(PolicyInputDim(spec_));
  policy_map_.mean << n.obs_mean, n.goal_mean, zero;
  policy_map_.scale.resize(PolicyInputDim(spec_));
  policy_map_.scale << n.obs_scale, n.goal_scale, one;
  critic_map_.mean.resize(CriticInputDim(spec_));
  critic_map_.mean << n.obs_mean, n.action_mean, n.goal_mean, zero;
  critic_map_.scale.resize(CriticInputDim(spec_));
  critic_map_.scale << n.obs_scale, n.action_scale, n.goal_scale, one;
  folded_stale_ = true;
  return OkStatus();
}

void TdmLearner::Normalize(const InputMap& map, MatrixXf* input) const {
  if (!normalized_) return;
  input->array() = (input->colwise() - map.mean).array().colwise() * map.scale.array();
}

void TdmLearner::RefreshFolded() const {
  if (!folded_stale_) return;
  FoldInto(policy_, policy_map_.mean, policy_map_.scale, &folded_policy_);
  FoldInto(critic_, critic_map_.mean, critic_map_.scale, &folded_critic_);
  folded_stale_ = false;
}

const Mlp& TdmLearner::policy() const {
  if (!normalized_) return policy_;
  RefreshFolded();
  return folded_policy_;
}

const Mlp& TdmLearner::critic() const {
  if (!normalized_) return critic_;
  RefreshFolded();
  return folded_critic_;
}

UpdateStats TdmLearner::Update(const Batch& batch) {
  TDM_CHECK(batch.observation.rows() == spec_.observation_dim && batch.action.rows() == spec_.action_dim &&
                batch.goal.rows() == spec_.goal_dim(),
            "TdmLearner::Update: batch dims {}/{}/{} do not match the spec {}/{}/{}", batch.observation.rows(),
            batch.action.rows(), batch.goal.rows(), spec_.observation_dim, spec_.action_dim, spec_.goal_dim());
  UpdateStats stats;
  critic_reads_done_.store(false, std::memory_order_relaxed);
  if (worker_) {
    // the critic step on the second core; its Adam waits for the policy step's critic reads
    worker_->Run([&] {
      CriticGradients(batch, &stats);
      while (!critic_reads_done_.load(std::memory_order_acquire)) std::this_thread::yield();
      CriticApply(&stats);
    });
    PolicyStep(batch, &stats);
    worker_->Wait();
  } else {
    PolicyStep(batch, &stats);
    CriticGradients(batch, &stats);
    CriticApply(&stats);
  }
  UpdateTargets();
  ++counters_.updates;
  folded_stale_ = true;
  if (stats.policy_skipped) ++counters_.policy_nonfinite;
  if (stats.critic_skipped) ++counters_.critic_nonfinite;
  return stats;
}

bool TdmLearner::PolicyTurn() const {
  // the critic learns alone first (optim.policy_delay_updates), then the policy steps every
  // optim.policy_update_period-th update
  return counters_.updates >= config_.optim.policy_delay_updates &&
         counters_.updates % config_.optim.policy_update_period == 0;
}

void TdmLearner::PolicyStep(const Batch& batch, UpdateStats* stats) {
  if (!PolicyTurn()) {
    critic_reads_done_.store(true, std::memory_order_release);  // the policy stays as it was
    return;
  }
  const int b = batch.size();
  const CriticStructure structure = config_.critic_structure;
  // a_pi = pi(s, g, tau); f = critic(s, a_pi, g, tau)
  FillPolicyInput(batch.observation, batch.goal, batch.tau, 0.0f, &policy_in_);
  Normalize(policy_map_, &policy_in_);
  common::Forward(policy_, policy_in_, &ws_policy_);
  const MatrixXf& a_pi = ws_policy_.output();
  FillCriticInput(batch.observation, a_pi, batch.goal, batch.tau, 0.0f, &critic_in_pi_);
  Normalize(critic_map_, &critic_in_pi_);
  common::Forward(critic_, critic_in_pi_, &ws_critic_pi_);
  const MatrixXf& f = ws_critic_pi_.output();

  // loss = -mean(Q); with Q = -|r|, r = f - g (summed over dims for scalar; r = f for norm)
  // dL/df = sign(r) / N; a baseline's Q is f itself: dL/df = -1 / N
  double loss;
  if (tdm_) {
    TdmQ(f, batch.goal, structure, &q_pi_);
    const float n = static_cast<float>(q_pi_.size());
    loss = -static_cast<double>(q_pi_.mean());
    TdmResidualSign(f, batch.goal, structure, &dloss_df_pi_);
    dloss_df_pi_ /= n;
  } else {
    loss = -static_cast<double>(f.mean());
    dloss_df_pi_.setConstant(f.rows(), f.cols(), -1.0f / static_cast<float>(f.size()));
  }

  // dL/da through the critic; the critic is not read after this point
  common::Backward(critic_, critic_in_pi_, &ws_critic_pi_, dloss_df_pi_, OutputGradient::kPostActivation, nullptr,
                   &dloss_da_, spec_.observation_dim, spec_.action_dim);
  critic_reads_done_.store(true, std::memory_order_release);
  // the critic saw (a - mean) .* scale: dL/da = dL/da_n .* scale
  if (normalized_) dloss_da_.array().colwise() *= normalization_.action_scale.array();

  // through tanh, plus the optional pre-activation penalty w * mean_b sum_j z^2
  dloss_dpre_.resize(dloss_da_.rows(), dloss_da_.cols());
  common::Elementwise().tanh_backward(a_pi.data(), dloss_da_.data(), dloss_dpre_.size(), dloss_dpre_.data());
  if (config_.optim.policy_tanh_inward_straight_through) {
    // a descent step moves a by -dL/da: toward 0 where dL/da has a's sign. There the tanh's
    // derivative is taken as 1, so a saturated output gets the critic's full pull back inside.
    dloss_dpre_ = (dloss_da_.array() * a_pi.array() > 0.0f).select(dloss_da_.array(), dloss_dpre_.array()).matrix();
  }
  // (a hinge past `margin`: w * mean_b sum_j max(0, |z| - margin)^2)
  const double w = config_.optim.policy_pre_activation_weight;
  const float margin = static_cast<float>(config_.optim.policy_pre_activation_margin);
  if (w > 0 && config_.optim.policy_pre_activation_on_batch_mean) {
    // w * sum_j max(0, |mean_b z_j| - margin)^2: only an output stuck the same way across the batch
    const Eigen::ArrayXf zbar = ws_policy_.pre_output().rowwise().mean().array();
    const Eigen::ArrayXf excess = (zbar.abs() - margin).max(0.0f);
    loss += w * static_cast<double>(excess.square().sum());
    const Eigen::VectorXf grad =
        ((2.0f * static_cast<float>(w) / static_cast<float>(b)) * zbar.sign() * excess).matrix();
    dloss_dpre_.colwise() += grad;
  } else if (w > 0 && margin == 0.0f) {
    const MatrixXf& z = ws_policy_.pre_output();
    loss += w * static_cast<double>(z.squaredNorm()) / b;
    dloss_dpre_ += (2.0f * static_cast<float>(w) / static_cast<float>(b)) * z;
  } else if (w > 0) {
    const Eigen::ArrayXXf z = ws_policy_.pre_output().array();
    const Eigen::ArrayXXf excess = (z.abs() - margin).max(0.0f);
    loss += w * static_cast<double>(excess.square().sum()) / b;
    dloss_dpre_.array() += (2.0f * static_cast<float>(w) / static_cast<float>(b)) * z.sign() * excess;
  }
  stats->pre_tanh_saturated = (ws_policy_.pre_output().array().abs() > kSaturatedPreTanh).cast<double>().mean();
  common::Backward(policy_, policy_in_, &ws_policy_, dloss_dpre_, OutputGradient::kPreActivation, &policy_grad_);

  stats->policy_loss = loss;
  stats->policy_grad_norm = static_cast<double>(policy_grad_.norm());
  if (!std::isfinite(loss) || !common::Elementwise().all_finite(policy_grad_.data(), policy_grad_.size())) {
    stats->policy_skipped = true;
    return;
  }
  policy_adam_.Step(&policy_.params(), policy_grad_);
}

void TdmLearner::CriticGradients(const Batch& batch, UpdateStats* stats) {
  const CriticStructure structure = config_.critic_structure;
  // target: y = r + (1 - done) * gamma * Q'(s', pi'(s', g, tau - 1), g, tau - 1); a baseline has
  // no horizon (tau stays 0) and its own reward
  const float next_tau_offset = tdm_ ? -1.0f : 0.0f;
  FillPolicyInput(batch.next_observation, batch.goal, batch.tau, next_tau_offset, &next_policy_in_);
  Normalize(policy_map_, &next_policy_in_);
  common::Forward(target_policy_, next_policy_in_, &ws_target_policy_);
  if (config_.optim.target_policy_noise > 0) {
    noisy_action_ = ws_target_policy_.output();
    AddTargetNoise(&noisy_action_);
  }
  const MatrixXf& next_action = config_.optim.target_policy_noise > 0 ? noisy_action_ : ws_target_policy_.output();
  FillCriticInput(batch.next_observation, next_action, batch.goal, batch.tau, next_tau_offset, &next_critic_in_);
  Normalize(critic_map_, &next_critic_in_);
  common::Forward(target_critic_, next_critic_in_, &ws_target_critic_);
  if (twin_) common::Forward(target_critic2_, next_critic_in_, &ws_target_critic2_);
  if (tdm_) {
    TdmQ(ws_target_critic_.output(), batch.goal, structure, &next_q_);
    if (twin_) TdmQ(ws_target_critic2_.output(), batch.goal, structure, &next_q2_);
    ComputeTdmLabels(batch, goal_weights_, static_cast<float>(config_.optim.reward_scale), structure, &reward_, &done_);
  } else {
    next_q_ = ws_target_critic_.output();
    if (twin_) next_q2_ = ws_target_critic2_.output();
    ComputeBaselineLabels(batch, spec_, baseline_reward_, &reward_, &done_);
  }
  // the twin target: elementwise min, per goal dim for a vectorised critic
  if (twin_) next_q_ = next_q_.cwiseMin(next_q2_);
  TdTargets(reward_, done_, next_q_, static_cast<float>(config_.optim.discount), &target_);

  FillCriticInput(batch.observation, batch.action, batch.goal, batch.tau, 0.0f, &critic_in_);
  Normalize(critic_map_, &critic_in_);
  double loss = 0;
  critic_grad_ok_ = CriticLossGradient(batch, critic_, &ws_critic_, &critic_grad_, &loss);
  stats->critic_loss = loss;
  stats->q_mean = q_.mean();
  stats->q_min = q_.minCoeff();
  stats->target_mean = target_.mean();
  stats->critic_grad_norm = static_cast<double>(critic_grad_.norm());
  if (twin_) {
    double loss2 = 0;
    critic2_grad_ok_ = CriticLossGradient(batch, critic2_, &ws_critic2_, &critic2_grad_, &loss2);
  }
}

bool TdmLearner::CriticLossGradient(const Batch& batch, const Mlp& critic, common::MlpWorkspace* ws,
                                    Eigen::VectorXf* grad, double* loss_out) {
  // prediction Q(s, a, g, tau) and the regression loss against target_
  const CriticStructure structure = config_.critic_structure;
  common::Forward(critic, critic_in_, ws);
  const MatrixXf& f = ws->output();
  if (tdm_) {
    TdmQ(f, batch.goal, structure, &q_);
  } else {
    q_ = f;
  }
  double loss;
  dloss_dq_.resize(q_.rows(), q_.cols());
  if (config_.optim.loss == common::CriticLoss::kHuber) {
    const float delta = static_cast<float>(config_.optim.huber_delta);
    loss = common::Elementwise().huber_loss(q_.data(), target_.data(), q_.size(), delta, dloss_dq_.data());
  } else {
    const float n = static_cast<float>(q_.size());
    const Eigen::ArrayXXf diff = (q_ - target_).array();
    loss = diff.square().cast<double>().sum() / n;
    dloss_dq_ = (2.0f * diff / n).matrix();
  }
  // dQ/df = -sign(r), r = f - g (f for norm); the scalar Q's gradient is shared by every goal
  // dim; a baseline's is 1
  if (!tdm_) {
    dloss_df_ = dloss_dq_;
  } else {
    TdmResidualSign(f, batch.goal, structure, &residual_sign_);
    if (structure != CriticStructure::kScalar) {
      dloss_df_ = -(dloss_dq_.array() * residual_sign_.array()).matrix();
    } else {
      dloss_df_ = -(residual_sign_.array().rowwise() * dloss_dq_.array().row(0)).matrix();
    }
  }
  common::Backward(critic, critic_in_, ws, dloss_df_, OutputGradient::kPostActivation, grad);
  *loss_out = loss;
  return std::isfinite(loss) && common::Elementwise().all_finite(grad->data(), grad->size());
}

void TdmLearner::AddTargetNoise(MatrixXf* action) {
  // a stream per update, so the noise depends only on (seed, update count): resumable
  common::Rng rng(target_noise_seed_ ^ (0x9e3779b97f4a7c15ULL * static_cast<uint64_t>(counters_.updates + 1)));
  const double sigma = config_.optim.target_policy_noise;
  const float clip = static_cast<float>(config_.optim.target_noise_clip);
  for (Eigen::Index i = 0; i < action->size(); ++i) {
    const float noise = std::clamp(static_cast<float>(rng.Normal(0.0, sigma)), -clip, clip);
    action->data()[i] = std::clamp(action->data()[i] + noise, -1.0f, 1.0f);
  }
}

void TdmLearner::CriticApply(UpdateStats* stats) {
  // one skip flag for both critics: either one's non-finite step is counted
  if (!critic_grad_ok_ || (twin_ && !critic2_grad_ok_)) stats->critic_skipped = true;
  if (critic_grad_ok_) critic_adam_.Step(&critic_.params(), critic_grad_);
  if (twin_ && critic2_grad_ok_) critic2_adam_.Step(&critic2_.params(), critic2_grad_);
}

void TdmLearner::UpdateTargets() {
  if (config_.optim.target_update == common::TargetUpdate::kPolyak) {
    // with a policy_update_period, on the updates whose policy step it is (or would be) only
    if (counters_.updates % config_.optim.policy_update_period != 0) return;
    const float polyak = static_cast<float>(config_.optim.polyak);
    common::PolyakAverage(policy_.params(), polyak, &target_policy_.params());
    common::PolyakAverage(critic_.params(), polyak, &target_critic_.params());
    if (twin_) common::PolyakAverage(critic2_.params(), polyak, &target_critic2_.params());
  } else if ((counters_.updates + 1) % config_.optim.hard_update_period == 0) {
    target_policy_.params() = policy_.params();
    target_critic_.params() = critic_.params();
    if (twin_) target_critic2_.params() = critic2_.params();
  }
}

double TdmLearner::FlopsPerUpdate(int batch) const {
  const MlpShape& p = policy_.shape();
  const MlpShape& c = critic_.shape();
  const double pf = static_cast<double>(p.ForwardMacsPerSample());
  const double cf = static_cast<double>(c.ForwardMacsPerSample());
  const double p0 = static_cast<double>(p.in_dim(0)) * p.out_dim(0);
  const double c0 = static_cast<double>(c.in_dim(0)) * c.out_dim(0);
  const double c0_action = static_cast<double>(spec_.action_dim) * c.out_dim(0);
  // policy step: fwd pi, fwd Q, Q backward to the action rows, pi backward with weights
  const double policy_step = pf + cf + (cf - c0 + c0_action) + (pf + pf - p0);
  // critic step: fwd pi', fwd Q', fwd Q, Q backward with weights (no input gradient)
  double critic_step = pf + cf + cf + (cf + cf - c0);
  if (twin_) critic_step += cf + cf + (cf + cf - c0);  // the twin's target and online passes
  // the policy steps every policy_update_period-th update
  return 2.0 * batch * (policy_step / config_.optim.policy_update_period + critic_step);
}

}  // namespace tdm::learner
