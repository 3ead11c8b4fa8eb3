#include "apps/run_reader.h"

#include <utility>

#include <fmt/format.h>

#include "actor/policy.h"
#include "actor/rollout.h"
#include "apps/trained_run.h"
#include "common/config.h"
#include "common/proto/config_io.h"
#include "common/rng.h"

namespace tdm::run {
namespace {

class Loaded final : public TrainedPolicy {
 public:
  explicit Loaded(apps::TrainedRun run)
      : run_(std::move(run)),
        policy_(run_.env->spec(), run_.learner->policy()),
        algorithm_(common::AlgorithmName(run_.config.algorithm)) {
    (void)policy_.SetParams(run_.learner->policy().params(), run_.learner->counters().updates);
  }

  const std::string& task() const override { return run_.env->spec().name; }
  const std::string& algorithm() const override { return algorithm_; }
  int observation_dim() const override { return run_.env->spec().observation_dim; }
  int goal_dim() const override { return run_.env->spec().goal_dim(); }
  int action_dim() const override { return run_.env->spec().action_dim; }
  int horizon() const override { return run_.env->spec().horizon; }
  int tau_max() const override { return common::RolloutTauMax(run_.config, run_.config.eval_control); }
  int64_t env_steps() const override { return run_.extras.env_steps; }

  std::vector<float> Act(const std::vector<float>& observation, const std::vector<float>& goal, int tau,
                         std::string* error) override {
    if (static_cast<int>(observation.size()) != observation_dim() || static_cast<int>(goal.size()) != goal_dim()) {
      if (error != nullptr) {
        *error = fmt::format("Act: observation of {} and goal of {} values, expected {} and {} ({})",
                             observation.size(), goal.size(), observation_dim(), goal_dim(), task());
      }
      return {};
    }
    Eigen::VectorXd s(observation_dim()), g(goal_dim());
    for (int i = 0; i < s.size(); ++i) s[i] = observation[i];
    for (int i = 0; i < g.size(); ++i) g[i] = goal[i];
    const Eigen::VectorXd a = policy_.Act(s, g, tau);
    return std::vector<float>(a.data(), a.data() + a.size());
  }

  double RunEpisode(uint64_t seed, std::string* error) override {
    common::Rng rng(seed);
    Result<actor::EvalResult> result = actor::Evaluate(*run_.env, policy_, /*episodes=*/1, tau_max(), rng);
    if (!result.ok()) {
      if (error != nullptr) *error = result.status().ToString();
      return -1;
    }
    return result->mean;
  }

 private:
  apps::TrainedRun run_;
  actor::Policy policy_;
  std::string algorithm_;
};

}  // namespace

std::unique_ptr<TrainedPolicy> TrainedPolicy::Load(const std::string& dir, std::string* error) {
  Result<apps::TrainedRun> run = apps::LoadTrainedRun(dir);
  if (!run.ok()) {
    if (error != nullptr) *error = run.status().ToString();
    return nullptr;
  }
  if (run->dynamics) {
    if (error != nullptr) {
      *error = fmt::format("{}: a model-based run acts through its planner only (tdm-eval --modes model_based)", dir);
    }
    return nullptr;
  }
  return std::make_unique<Loaded>(std::move(run).value());
}

}  // namespace tdm::run
