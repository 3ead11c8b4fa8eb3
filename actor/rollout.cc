#include "actor/rollout.h"

#include <cmath>

#include "common/check.h"

namespace tdm::actor {
namespace {

bool IsSimFailure(const StepResult& step) { return step.truncated && step.truncation_reason != "time_limit"; }

common::Episode Assemble(const std::vector<Eigen::VectorXd>& observations, const std::vector<Eigen::VectorXd>& actions,
                         const Eigen::VectorXd& goal, int64_t id) {
  common::Episode episode;
  episode.id = id;
  episode.observations.resize(observations.front().size(), static_cast<Eigen::Index>(observations.size()));
  for (size_t t = 0; t < observations.size(); ++t) episode.observations.col(t) = observations[t];
  episode.actions.resize(actions.empty() ? 0 : actions.front().size(), static_cast<Eigen::Index>(actions.size()));
  for (size_t t = 0; t < actions.size(); ++t) episode.actions.col(t) = actions[t];
  episode.goal = goal;
  return episode;
}

}  // namespace

int NextRolloutTau(int tau, int tau_max) { return tau <= 0 ? tau_max : tau - 1; }

RolloutWorker::RolloutWorker(Env* env, const common::ExplorationConfig& exploration, int tau_max, uint64_t seed,
                             int64_t episode_id_base)
    : env_(env),
      noise_(env->spec().action_dim, exploration),
      tau_max_(tau_max),
      rng_(seed),
      episode_id_base_(episode_id_base) {}

void RolloutWorker::RestoreCounters(const RolloutCounters& counters) {
  TDM_CHECK(!in_episode_, "RestoreCounters during an episode");
  counters_ = counters;
}

Status RolloutWorker::BeginEpisode() {
  TDM_ASSIGN_OR_RETURN(observation_, env_->Reset(rng_.NextSeed()));
  goal_ = env_->SampleGoal(rng_);
  env_->SetGoal(goal_);
  noise_.BeginEpisode();
  tau_ = tau_max_;
  observations_.clear();
  actions_.clear();
  observations_.push_back(observation_);
  in_episode_ = true;
  return OkStatus();
}

Result<StepOutcome> RolloutWorker::Step(common::Controller& policy) {
  if (!in_episode_) TDM_RETURN_IF_ERROR(BeginEpisode());
  const Eigen::VectorXd action = noise_.Apply(policy.Act(observation_, goal_, tau_), rng_);
  if (!action.allFinite()) {
    // a diverged or hostile network must not reach the env (or stop the actor): the episode
    // ends here, truncated, with what was real before it
    ++counters_.non_finite_actions;
    StepResult stop;
    stop.observation = observation_;
    stop.truncated = true;
    stop.truncation_reason = "non_finite_action";
    return EndEpisode(stop);
  }
  Result<StepResult> result = env_->Step(action);
  if (!result.ok()) {
    in_episode_ = false;
    return result.status();
  }
  StepOutcome outcome;
  const StepResult& step = *result;
  if (IsSimFailure(step)) {
    // the simulator reset this step: keep only the real transitions before it
    ++counters_.dropped_steps;
    ++counters_.sim_truncations;
  } else {
    observation_ = step.observation;
    observations_.push_back(observation_);
    actions_.push_back(action);
    ++counters_.env_steps;
  }
  tau_ = NextRolloutTau(tau_, tau_max_);
  if (!(step.terminated || step.truncated)) return outcome;
  return EndEpisode(step);
}

StepOutcome RolloutWorker::EndEpisode(const StepResult& step) {
  StepOutcome outcome;
  in_episode_ = false;
  ++counters_.episodes;
  outcome.episode_done = true;
  outcome.final_distance = common::MetricDistance(env_->spec().goal, env_->GoalOf(observation_), goal_);
  if (actions_.empty()) {
    ++counters_.empty_episodes;
    return outcome;
  }
  common::Episode episode = Assemble(observations_, actions_, goal_, episode_id_base_ + counters_.episodes - 1);
  episode.terminated = step.terminated && !IsSimFailure(step);
  episode.truncated = !episode.terminated;
  episode.truncation_reason = step.truncation_reason;
  outcome.episode = std::move(episode);
  return outcome;
}

Result<EvalResult> Evaluate(Env& env, common::Controller& policy, int episodes, int tau_max, common::Rng& rng,
                            const EvalObserver& observer, bool tau_one_step_lag) {
  EvalResult eval;
  for (int e = 0; e < episodes; ++e) {
    TDM_ASSIGN_OR_RETURN(Eigen::VectorXd observation, env.Reset(rng.NextSeed()));
    const Eigen::VectorXd goal = env.SampleGoal(rng);
    env.SetGoal(goal);
    int tau = tau_max;
    std::vector<double> distances;  // after each step the simulator did not fail
    for (int t = 0;; ++t) {
      const Eigen::VectorXd action = policy.Act(observation, goal, tau);
      TDM_ASSIGN_OR_RETURN(StepResult step, env.Step(action));
      if (!IsSimFailure(step)) {
        if (observer) observer({e, t, tau, &observation, &action, &step.observation, &goal});
        observation = step.observation;
        distances.push_back(common::MetricDistance(env.spec().goal, env.GoalOf(observation), goal));
      }
      if (!(tau_one_step_lag && t == 0)) tau = NextRolloutTau(tau, tau_max);
      if (step.terminated || step.truncated) {
        if (IsSimFailure(step)) eval.truncation_reasons.push_back(step.truncation_reason);
        break;
      }
    }
    eval.final_distances.push_back(common::MetricDistance(env.spec().goal, env.GoalOf(observation), goal));
    // the second half of the steps; an episode whose every step failed in the simulator counts
    // as the state it stayed in
    const size_t half = distances.size() / 2;
    double late = eval.final_distances.back();
    if (!distances.empty()) {
      late = 0;
      for (size_t i = half; i < distances.size(); ++i) late += distances[i];
      late /= static_cast<double>(distances.size() - half);
    }
    eval.late_distance_mean += late;
  }
  if (episodes > 0) eval.late_distance_mean /= episodes;
  double sum = 0, sum_sq = 0;
  for (double d : eval.final_distances) sum += d;
  eval.mean = eval.final_distances.empty() ? 0.0 : sum / eval.final_distances.size();
  for (double d : eval.final_distances) sum_sq += (d - eval.mean) * (d - eval.mean);
  eval.stddev = eval.final_distances.empty() ? 0.0 : std::sqrt(sum_sq / eval.final_distances.size());
  return eval;
}

}  // namespace tdm::actor
