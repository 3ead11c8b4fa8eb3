#include "learner/run/run_learner.h"

#include <fmt/format.h>

#include "learner/run/eval_controller.h"
#include "planner/dynamics_model.h"

namespace tdm::learner {
namespace {

// salts the seed of the input normalisation's goal stream, apart from every other stream of the seed
constexpr uint64_t kNormalizationGoalSalt = 0x6e6f726d676f616cULL;  // "normgoal"

class TdmRunLearner final : public RunLearner {
 public:
  TdmRunLearner(const common::ExperimentConfig& config, TdmLearner* tdm, const actor::Env* goal_env)
      : episodes_(config.optim.input_normalization_episodes), seed_(config.seed), tdm_(tdm), goal_env_(goal_env) {}

  int normalization_episodes() const override { return episodes_; }

  Status Normalize(const NormalizationData& data) override {
    if (goal_env_ == nullptr) {
      return FailedPreconditionError(
          "the input normalisation needs an env to draw its goals from, and the run has none");
    }
    // as many rollout goals as transitions, from their own stream of the seed (rlkit draws
    // num_pretrain_paths x path length of them)
    const int64_t n = data.observations.cols();
    common::Rng goal_rng(common::Rng(seed_ ^ kNormalizationGoalSalt).NextSeed());
    Eigen::MatrixXf goals(goal_env_->spec().goal_dim(), n);
    for (int64_t i = 0; i < n; ++i) goals.col(i) = goal_env_->SampleGoal(goal_rng).cast<float>();
    TDM_ASSIGN_OR_RETURN(InputNormalization normalization,
                         ComputeInputNormalization(data.observations, data.actions, goals));
    return tdm_->SetInputNormalization(normalization);
  }

  const char* normalization_name() const override { return "input"; }
  bool normalized() const override { return episodes_ == 0 || tdm_->has_input_normalization(); }
  bool ready() const override { return true; }

  void Update(const Batch& batch, const std::vector<GoalProvenance>& provenance, int64_t inserted,
              UpdateAverages* averages) override {
    const UpdateStats stats = tdm_->Update(batch);
    averages->Add(stats);
    averages->AddHealth(stats, batch, provenance, inserted);
  }
  int64_t updates() const override { return tdm_->counters().updates; }
  int64_t nonfinite() const override { return tdm_->counters().critic_nonfinite + tdm_->counters().policy_nonfinite; }
  const char* loss_name() const override { return "critic"; }

  Status InstallInto(actor::Policy* policy, planner::Planner* planner) const override {
    if (policy != nullptr) TDM_RETURN_IF_ERROR(policy->SetParams(tdm_->policy().params(), updates()));
    if (planner == nullptr) return OkStatus();
    if (!planner->has_tdm()) return planner->SetTdmNetworks(tdm_->policy(), tdm_->critic(), updates());
    return planner->SetTdmParams(tdm_->policy().params(), tdm_->critic().params(), updates());
  }

  Result<std::vector<WireNetwork>> WireNetworks() const override {
    // the policy first (actors wait for it), then the critic (eq. 8 / eq. 7 planners)
    return std::vector<WireNetwork>{{"policy", tdm_->policy().params()}, {"critic", tdm_->critic().params()}};
  }

 private:
  int episodes_;
  uint64_t seed_;
  TdmLearner* tdm_;
  const actor::Env* goal_env_;
};

class ModelRunLearner final : public RunLearner {
 public:
  ModelRunLearner(const common::ExperimentConfig& config, const common::EnvSpec& spec, DynamicsLearner* dynamics)
      : episodes_(config.optim.dynamics_normalization_episodes), spec_(spec), dynamics_(dynamics) {}

  int normalization_episodes() const override { return episodes_; }

  Status Normalize(const NormalizationData& data) override {
    TDM_ASSIGN_OR_RETURN(DynamicsStats stats,
                         ComputeDynamicsStats(data.observations, data.actions, data.next_observations));
    dynamics_->SetStats(stats);
    return OkStatus();
  }

  const char* normalization_name() const override { return "dynamics model"; }
  bool normalized() const override { return dynamics_->has_stats(); }
  bool ready() const override { return dynamics_->has_stats(); }

  void Update(const Batch& batch, const std::vector<GoalProvenance>&, int64_t, UpdateAverages* averages) override {
    UpdateStats stats;
    stats.critic_loss = dynamics_->Update(batch);  // the model's loss, in the critic's column
    averages->Add(stats);
  }
  int64_t updates() const override { return dynamics_->updates(); }
  int64_t nonfinite() const override { return dynamics_->nonfinite(); }
  const char* loss_name() const override { return "model"; }

  Status InstallInto(actor::Policy*, planner::Planner* planner) const override {
    if (planner == nullptr) return OkStatus();
    TDM_ASSIGN_OR_RETURN(planner::DynamicsModel model, PlannerDynamics(spec_, *dynamics_));
    planner->SetDynamics(std::move(model));
    return OkStatus();
  }

  Result<std::vector<WireNetwork>> WireNetworks() const override {
    if (!ready()) return std::vector<WireNetwork>{};
    // the network and its normalisers in one vector, which the planner service plans through
    TDM_ASSIGN_OR_RETURN(planner::DynamicsModel model, PlannerDynamics(spec_, *dynamics_));
    return std::vector<WireNetwork>{{"dynamics", planner::PackDynamics(model)}};
  }

 private:
  int episodes_;
  common::EnvSpec spec_;
  DynamicsLearner* dynamics_;
};

}  // namespace

std::unique_ptr<RunLearner> MakeTdmRunLearner(const common::ExperimentConfig& config, TdmLearner* tdm,
                                              const actor::Env* goal_env) {
  return std::make_unique<TdmRunLearner>(config, tdm, goal_env);
}

std::unique_ptr<RunLearner> MakeModelRunLearner(const common::ExperimentConfig& config, const common::EnvSpec& spec,
                                                DynamicsLearner* dynamics) {
  return std::make_unique<ModelRunLearner>(config, spec, dynamics);
}

}  // namespace tdm::learner
