#include "planner/planner.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "common/config_checks.h"
#include "common/plan_mode.h"

namespace tdm::planner {

using Eigen::MatrixXf;
using Eigen::VectorXf;

namespace {

constexpr int kMaxSegments = 32;
constexpr int64_t kMaxSampledValues = int64_t{64} << 20;  // 256 MB of floats per round
constexpr float kNegInf = -std::numeric_limits<float>::infinity();

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

Result<PlanMode> ParsePlanMode(const std::string& name) {
  if (const auto mode = common::PlanModeFromName(name)) return *mode;
  return InvalidArgumentError(
      fmt::format("plan mode '{}' is unknown, expected one of {}", name, common::kPlanModeNames));
}

Status ValidatePlannerOptions(const PlannerOptions& o) {
  common::ConfigProblems p;
  common::CheckPlannerConfig(o.config, "planner", &p);
  p.Expect(o.block >= 1, "planner block", o.block, ">= 1");
  p.Expect(o.max_horizon >= 1, "planner max_horizon", o.max_horizon, ">= 1");
  p.Expect(o.max_candidates >= 1, "planner max_candidates", o.max_candidates, ">= 1");
  if (o.config.precision == common::PlannerPrecision::kBf16 && !Bf16GemmAvailable()) {
    p.Add("planner.precision: BF16 (expected FP32 on this CPU: the BF16 kernel needs avx512_bf16)");
  }
  return common::ProblemsToStatus("planner options", p.lines());
}

namespace {

Precision PrecisionOf(const common::PlannerConfig& c) {
  return c.precision == common::PlannerPrecision::kBf16 ? Precision::kBf16 : Precision::kFp32;
}

// The refinement rounds after the uniform one; the uniform round's size is the request's.
CemOptions CemOf(const common::PlannerConfig& c) {
  CemOptions cem;
  cem.iterations = c.cem_iterations;
  cem.population = c.cem_population;
  cem.elite_fraction = c.cem_elite_fraction;
  return cem;
}

}  // namespace

CriticScaling CriticScalingFromConfig(const common::ExperimentConfig& config, const common::EnvSpec& spec) {
  CriticScaling s;
  s.structure = config.critic_structure;
  s.reward_scale = config.optim.reward_scale;
  s.goal_weights = spec.goal.weights;
  return s;
}

Planner::Planner(const common::EnvSpec& spec, const CriticScaling& scaling, const PlannerOptions& options)
    : spec_(spec),
      options_(options),
      structure_(scaling.structure),
      evaluator_(spec, scaling, options.config.threads, options.block, PrecisionOf(options.config)),
      single_(spec, scaling, 1, 1),
      rng_(options.seed) {
  std::vector<char> is_free(spec.goal_dim(), 0);
  for (int d : spec.goal.free_dims) is_free[d] = 1;
  for (int d = 0; d < spec.goal_dim(); ++d) {
    if (!is_free[d]) fixed_dims_.push_back(d);
  }
}

Result<std::unique_ptr<Planner>> Planner::Create(const common::EnvSpec& spec, const CriticScaling& scaling,
                                                 const PlannerOptions& options) {
  TDM_RETURN_IF_ERROR(ValidatePlannerOptions(options));
  const int g = spec.goal_dim();
  if (spec.goal.free_low.size() != spec.goal.free_dims.size() ||
      spec.goal.free_high.size() != spec.goal.free_dims.size()) {
    return InvalidArgumentError(fmt::format("planner: task {} has {} free dims but {}/{} bounds", spec.name,
                                            spec.goal.free_dims.size(), spec.goal.free_low.size(),
                                            spec.goal.free_high.size()));
  }
  for (int d : spec.goal.free_dims) {
    if (d < 0 || d >= g) return InvalidArgumentError(fmt::format("planner: free dim {} outside [0, {})", d, g));
  }
  if (static_cast<int>(spec.goal.weights.size()) != g || static_cast<int>(spec.goal.indices.size()) != g) {
    return InvalidArgumentError(fmt::format("planner: task {} has {} goal weights and {} indices, expected {} each",
                                            spec.name, spec.goal.weights.size(), spec.goal.indices.size(), g));
  }
  if (const std::vector<std::string> shaped =
          common::ShapedRewardProblems(spec.shaped_reward, spec.goal, spec.observation_dim);
      !shaped.empty()) {
    std::string all;
    for (const std::string& problem : shaped) all += (all.empty() ? "" : "; ") + problem;
    return InvalidArgumentError(fmt::format("planner: task {}: {}", spec.name, all));
  }
  if (!scaling.goal_weights.empty() && static_cast<int>(scaling.goal_weights.size()) != g) {
    return InvalidArgumentError(
        fmt::format("planner: {} goal weights, expected {} (goal dims)", scaling.goal_weights.size(), g));
  }
  if (!(scaling.reward_scale > 0)) {
    return InvalidArgumentError(fmt::format("planner: reward_scale is {}, expected > 0", scaling.reward_scale));
  }
  return std::unique_ptr<Planner>(new Planner(spec, scaling, options));
}

Result<std::unique_ptr<Planner>> Planner::CreateForRun(const common::EnvSpec& spec,
                                                       const common::ExperimentConfig& config, uint64_t seed) {
  PlannerOptions options;
  options.config = config.planner;
  options.seed = seed;
  return Create(spec, CriticScalingFromConfig(config, spec), options);
}

Status Planner::SetTdmNetworks(const common::Mlp& policy, const common::Mlp& critic, int64_t version) {
  const int o = spec_.observation_dim, a = spec_.action_dim, g = spec_.goal_dim();
  if (policy.shape().input_dim != o + g + 1 || policy.shape().output_dim != a ||
      policy.shape().output_activation != common::OutputActivation::kTanh) {
    return InvalidArgumentError(fmt::format("planner: policy is {} -> {}, expected {} -> {} with tanh output",
                                            policy.shape().input_dim, policy.shape().output_dim, o + g + 1, a));
  }
  if (critic.shape().input_dim != o + a + g + 1 || critic.shape().output_dim != g) {
    return InvalidArgumentError(fmt::format("planner: critic is {} -> {}, expected {} -> {}", critic.shape().input_dim,
                                            critic.shape().output_dim, o + a + g + 1, g));
  }
  if (!policy.params().allFinite() || !critic.params().allFinite()) {
    return InvalidArgumentError("planner: network parameters are not all finite");
  }
  policy_ = std::make_unique<common::Mlp>(policy);
  critic_ = std::make_unique<common::Mlp>(critic);
  evaluator_.Pack(*policy_, *critic_);
  tdm_version_ = version;
  return OkStatus();
}

Status Planner::SetTdmParams(const VectorXf& policy, const VectorXf& critic, int64_t version) {
  if (!has_tdm()) return FailedPreconditionError("planner: SetTdmParams before SetTdmNetworks");
  if (policy.size() != policy_->num_params() || critic.size() != critic_->num_params()) {
    return InvalidArgumentError(fmt::format("planner: {}/{} policy/critic parameters, expected {}/{}", policy.size(),
                                            critic.size(), policy_->num_params(), critic_->num_params()));
  }
  if (!policy.allFinite() || !critic.allFinite()) {
    return InvalidArgumentError("planner: network parameters are not all finite");
  }
  policy_->params() = policy;
  critic_->params() = critic;
  evaluator_.Pack(*policy_, *critic_);
  tdm_version_ = version;
  return OkStatus();
}

Status Planner::CheckRequest(const PlanRequest& r) const {
  const int o = spec_.observation_dim, g = spec_.goal_dim();
  if (r.state.size() != o)
    return InvalidArgumentError(fmt::format("state has {} values, expected {}", r.state.size(), o));
  if (!r.state.allFinite()) return InvalidArgumentError("state has a non-finite value, expected all finite");
  if (r.goal.size() != g) return InvalidArgumentError(fmt::format("goal has {} values, expected {}", r.goal.size(), g));
  if (!r.goal.allFinite()) return InvalidArgumentError("goal has a non-finite value, expected all finite");
  if (r.horizon < 1 || r.horizon > options_.max_horizon) {
    return InvalidArgumentError(fmt::format("horizon is {}, expected in [1, {}]", r.horizon, options_.max_horizon));
  }
  if (r.num_candidates < 0 || r.num_candidates > options_.max_candidates) {
    return InvalidArgumentError(
        fmt::format("num_candidates is {}, expected in [0, {}]", r.num_candidates, options_.max_candidates));
  }
  if (r.segment_steps < 0) {
    return InvalidArgumentError(fmt::format("segment_steps is {}, expected >= 0", r.segment_steps));
  }
  if (r.mode == PlanMode::kMultiStep) {
    const int k = r.segment_steps > 0 ? r.segment_steps : options_.config.segment_steps;
    const int segments = (r.horizon + k - 1) / k;
    if (segments > kMaxSegments) {
      return InvalidArgumentError(fmt::format("horizon {} / segment_steps {} gives {} segments, expected <= {}",
                                              r.horizon, k, segments, kMaxSegments));
    }
  }
  // bound the memory one request can ask for: sampled values per round
  {
    const int64_t n = r.num_candidates > 0              ? r.num_candidates
                      : r.mode == PlanMode::kModelBased ? options_.config.model_sequences
                                                        : options_.config.num_candidates;
    const int k = r.segment_steps > 0 ? r.segment_steps : options_.config.segment_steps;
    const int64_t segments = r.mode == PlanMode::kMultiStep ? (r.horizon + k - 1) / k : 1;
    const int64_t dims = r.mode == PlanMode::kModelBased
                             ? static_cast<int64_t>(options_.config.model_horizon) * spec_.action_dim
                             : (segments - 1) * g + static_cast<int64_t>(spec_.goal.free_dims.size()) + g;
    if (n * dims > kMaxSampledValues) {
      return InvalidArgumentError(fmt::format("num_candidates {} x {} sampled values each = {}, expected <= {}", n,
                                              dims, n * dims, kMaxSampledValues));
    }
  }
  if (r.mode == PlanMode::kPusherStages && !spec_.stages.enabled) {
    return InvalidArgumentError(fmt::format("mode is pusher_stages, but task {} has no stage heuristic", spec_.name));
  }
  if (structure_ == common::CriticStructure::kNorm &&
      (r.mode == PlanMode::kGoalSampling || r.mode == PlanMode::kMultiStep)) {
    return InvalidArgumentError(fmt::format(
        "mode is {}, but the critic is NORM (Q = -|f|, no predicted state): expected direct or pusher_stages",
        PlanModeName(r.mode)));
  }
  if (r.mode == PlanMode::kModelBased) {
    if (!has_dynamics()) return FailedPreconditionError("mode model_based: no dynamics model yet");
  } else if (!has_tdm()) {
    return FailedPreconditionError(fmt::format("mode {}: no TDM weights yet", PlanModeName(r.mode)));
  }
  return OkStatus();
}

void Planner::TerminalReward(const MatrixXf& predicted, const VectorXf& goal, VectorXf* scores) const {
  const int n = static_cast<int>(predicted.cols());
  scores->resize(n);
  for (int c = 0; c < n; ++c)
    (*scores)[c] = -static_cast<float>(common::MetricDistance(spec_.goal, predicted.col(c), goal));
}

VectorXf Planner::StageGoal(const Eigen::VectorXd& state, const Eigen::VectorXd& goal) const {
  const Eigen::VectorXd now = common::GoalOfObservation(spec_.goal, state);
  const auto& st = spec_.stages;
  VectorXf stage = goal.cast<float>();
  const bool reached = common::StageOneEnded(st, now);
  // stage 1: hand and object both to the object. Stage 2: the object to its target, the hand
  // to the object moved `stage_hand_lead` of the way there (0: on the object, the authors').
  // With lead 0 and the vector critic's summed |error|, every step the object moves toward its
  // target moves the hand as far from its goal, so pushing gains nothing (learning_health §8).
  const double lead = options_.config.stage_hand_lead;
  for (size_t i = 0; i < st.hand_dims.size(); ++i) {
    const double object = now[st.object_dims[i]], target = goal[st.object_dims[i]];
    stage[st.hand_dims[i]] = static_cast<float>(reached ? object + lead * (target - object) : object);
    stage[st.object_dims[i]] = static_cast<float>(reached ? target : object);
  }
  return stage;
}

void Planner::PlanDirect(const PlanRequest& r, const VectorXf& goal, PlanResult* result) {
  MatrixXf states = r.state.cast<float>(), goals = goal, actions, predicted;
  std::vector<char> done;
  single_.Evaluate(*policy_, *critic_, states, goals, r.horizon - 1, &actions, &predicted, r.deadline, &done);
  result->rounds = 1;
  if (!done[0]) return;  // nothing evaluated: the deadline had passed
  VectorXf score;
  TerminalReward(predicted, r.goal.cast<float>(), &score);
  result->action = actions.col(0).cast<double>();
  result->predicted_goal = predicted.col(0).cast<double>();
  result->plan_goal = goal.cast<double>();
  result->score = score[0];
  result->evaluated = 1;
}

void Planner::PlanSubgoals(const PlanRequest& r, int k, PlanResult* result) {
  const int g = spec_.goal_dim();
  const int horizon = r.horizon;
  const int segments = std::max(1, (horizon + k - 1) / k);
  const int last_len = horizon - (segments - 1) * k;
  const std::vector<int>& free = spec_.goal.free_dims;
  const int nfree = static_cast<int>(free.size());
  const int dims = (segments - 1) * g + nfree;

  const VectorXf goal = r.goal.cast<float>();
  const VectorXf state = r.state.cast<float>();
  const MatrixXf state_col = state;
  const VectorXf now = common::GoalOfObservation(spec_.goal, r.state).cast<float>();
  VectorXf low(dims), high(dims);
  std::vector<float> free_low(g, 0), free_high(g, 0);
  for (int i = 0; i < nfree; ++i) {
    free_low[free[i]] = static_cast<float>(spec_.goal.free_low[i]);
    free_high[free[i]] = static_cast<float>(spec_.goal.free_high[i]);
  }
  for (int s = 0; s + 1 < segments; ++s) {
    for (int d = 0; d < g; ++d) {
      const bool is_free = std::find(free.begin(), free.end(), d) != free.end();
      const float margin = static_cast<float>(options_.config.intermediate_margin);
      low[s * g + d] = is_free ? free_low[d] : std::min(now[d], goal[d]) - margin;
      high[s * g + d] = is_free ? free_high[d] : std::max(now[d], goal[d]) + margin;
    }
  }
  for (int i = 0; i < nfree; ++i) {
    low[(segments - 1) * g + i] = free_low[free[i]];
    high[(segments - 1) * g + i] = free_high[free[i]];
  }

  CemOptions cem = CemOf(options_.config);
  cem.initial_population = r.num_candidates > 0 ? r.num_candidates : options_.config.num_candidates;
  if (!r.use_cem) cem.iterations = 0;
  // candidate 0: the request's own goal (its free dims as given, e.g. an actor's full rollout
  // goal), reached through subgoals on the straight line from the current goal-space state
  Eigen::MatrixXf seeds;
  if (options_.seed_with_request_goal) {
    seeds.resize(dims, 1);
    for (int s = 0; s + 1 < segments; ++s) {
      const float t = static_cast<float>(s + 1) / static_cast<float>(segments);
      seeds.col(0).segment(s * g, g) = now + t * (goal - now);
    }
    for (int i = 0; i < nfree; ++i) seeds((segments - 1) * g + i, 0) = goal[free[i]];
  }

  float best = kNegInf;
  int64_t scored = 0;
  // reused across plans: fresh multi-megabyte buffers would page-fault on every plan
  MatrixXf &goals = scratch_.goals, &states = scratch_.states, &actions = scratch_.actions;
  MatrixXf &first_actions = scratch_.first_actions, &first_goals = scratch_.first_goals;
  MatrixXf& predicted = scratch_.predicted;
  VectorXf& penalty = scratch_.penalty;
  VectorXf& terminal = scratch_.terminal;
  std::vector<char>&done = scratch_.done, &all_done = scratch_.all_done;
  const float lambda = static_cast<float>(options_.config.constraint_weight);
  auto all_segments = [&](const MatrixXf& points, VectorXf* out) {
    const int n = static_cast<int>(points.cols());
    all_done.assign(n, 1);
    penalty.setZero(n);
    bool complete = true, reached_last = false;
    for (int s = 0; s < segments; ++s) {
      reached_last = s + 1 == segments;
      goals.resize(g, n);
      if (s + 1 < segments) {
        goals = points.middleRows(s * g, g);
      } else {
        goals = goal.replicate(1, n);
        for (int i = 0; i < nfree; ++i) goals.row(free[i]) = points.row((segments - 1) * g + i);
      }
      const int tau = (s + 1 < segments ? k : last_len) - 1;
      const MatrixXf& from = s == 0 ? state_col : states;
      complete = evaluator_.Evaluate(*policy_, *critic_, from, goals, tau, &actions, &predicted, r.deadline, &done) &&
                 complete;
      for (int c = 0; c < n; ++c) all_done[c] = all_done[c] && done[c];
      if (s == 0) {
        first_actions = actions;
        first_goals = goals;
      }
      if (lambda > 0) {
        // the shortfall |p - g| the TDM predicts for this (sub)goal: the constraint of eq. 6/7,
        // Q(s_i, a_i, g_i, tau) = 0, as a penalty (on every dim of intermediate subgoals, on the
        // free dims of the final one; its fixed dims are scored by r_c)
        if (s + 1 < segments) {
          penalty += lambda * (predicted - goals).colwise().norm().transpose();
        } else if (nfree > 0) {
          for (int c = 0; c < n; ++c) {
            float sq = 0;
            for (int d : free) sq += (predicted(d, c) - goals(d, c)) * (predicted(d, c) - goals(d, c));
            penalty[c] += lambda * std::sqrt(sq);
          }
        }
      }
      if (s + 1 < segments) {
        // the next segment starts where the TDM says this one ends
        states = state.replicate(1, n);
        for (int j = 0; j < g; ++j) states.row(spec_.goal.indices[j]) = predicted.row(j);
      }
      if (!complete) break;
    }
    if (reached_last) {  // columns of blocks the deadline skipped stay out
      TerminalReward(predicted, goal, &terminal);
      *out = terminal - penalty;
    }
    for (int c = 0; c < n; ++c) {
      if (!reached_last || !all_done[c]) {
        (*out)[c] = kNegInf;
      } else {
        ++scored;
      }
      if ((*out)[c] > best) {
        best = (*out)[c];
        result->action = first_actions.col(c).cast<double>();
        result->plan_goal = first_goals.col(c).cast<double>();
        result->predicted_goal = predicted.col(c).cast<double>();
        result->score = terminal[c];  // r_c; the penalty only ranks candidates
      }
    }
    if (options_.keep_candidates) {
      result->candidate_goals = goals;
      result->candidate_scores = *out;
    }
    return complete;
  };
  // With several segments, candidates go through all of them a wave at a time, so a deadline
  // leaves the waves already done scored (segment by segment over all N would leave none).
  const int wave = std::max(1024, 4 * options_.block * options_.config.threads);
  MatrixXf wave_points;
  VectorXf wave_scores;
  auto objective = [&](const MatrixXf& points, VectorXf* out) {
    const int n = static_cast<int>(points.cols());
    if (segments == 1 || n <= wave) return all_segments(points, out);
    out->setConstant(n, kNegInf);
    for (int begin = 0; begin < n; begin += wave) {
      const int count = std::min(wave, n - begin);
      wave_points = points.middleCols(begin, count);
      wave_scores.resize(count);
      const bool complete = all_segments(wave_points, &wave_scores);
      out->segment(begin, count) = wave_scores;
      if (!complete) return false;
    }
    return true;
  };
  const CemResult cem_result =
      CemMaximize(low, high, cem, rng_, objective, &scratch_.cem, seeds.size() > 0 ? &seeds : nullptr);
  result->evaluated = scored;
  result->rounds = cem_result.rounds_done;
  if (cem_result.stopped_early) result->deadline_exceeded = true;
}

void Planner::AddShapedCost(const MatrixXf& states, const VectorXf& goal, VectorXf* cost) const {
  // -r per column, r = common::ShapedRewardOf: the one definition the learner's labels use
  for (int c = 0; c < states.cols(); ++c)
    (*cost)[c] -= static_cast<float>(common::ShapedRewardOf(spec_, states.col(c), goal));
}

void Planner::PlanModelBased(const PlanRequest& r, PlanResult* result) {
  const int a = spec_.action_dim;
  const int steps = options_.config.model_horizon;
  const VectorXf low = VectorXf::Constant(steps * a, -1.0f), high = VectorXf::Constant(steps * a, 1.0f);
  CemOptions cem = CemOf(options_.config);
  cem.initial_population = r.num_candidates > 0 ? r.num_candidates : options_.config.model_sequences;
  cem.population = cem.initial_population;
  if (!r.use_cem) cem.iterations = 0;
  const VectorXf goal = r.goal.cast<float>();
  const VectorXf state = r.state.cast<float>();
  DynamicsModel::Scratch& scratch = scratch_.dynamics;
  MatrixXf &states = scratch_.states, &next = scratch_.next, &final_goal = scratch_.predicted;
  VectorXf &cost = scratch_.penalty, &terminal = scratch_.terminal;
  float best = kNegInf;
  auto objective = [&](const MatrixXf& points, VectorXf* out) {
    const int n = static_cast<int>(points.cols());
    if (r.deadline && Clock::now() >= *r.deadline) return false;
    states = state.replicate(1, n);
    cost.setZero(n);
    for (int t = 0; t < steps; ++t) {
      dynamics_->Predict(states, points.middleRows(t * a, a), &next, &scratch);
      if (spec_.shaped_reward.enabled) {
        AddShapedCost(next, goal, &cost);
      } else {
        for (int d : fixed_dims_) {
          const float w = static_cast<float>(spec_.goal.weights[d]);
          cost += w * (next.row(spec_.goal.indices[d]).array() - goal[d]).square().matrix().transpose();
        }
      }
      states.swap(next);
    }
    final_goal.resize(spec_.goal_dim(), n);
    for (int j = 0; j < spec_.goal_dim(); ++j) final_goal.row(j) = states.row(spec_.goal.indices[j]);
    TerminalReward(final_goal, goal, &terminal);
    *out = -cost;
    for (int c = 0; c < n; ++c) {
      if ((*out)[c] > best) {
        best = (*out)[c];
        result->action = points.col(c).head(a).cast<double>();
        result->plan_goal = goal.cast<double>();
        result->predicted_goal = final_goal.col(c).cast<double>();
        result->score = terminal[c];
      }
    }
    return true;
  };
  const CemResult cem_result = CemMaximize(low, high, cem, rng_, objective, &scratch_.cem);
  result->evaluated = cem_result.evaluated;
  result->rounds = cem_result.rounds_done;
  if (cem_result.stopped_early) result->deadline_exceeded = true;
}

Result<PlanResult> Planner::Plan(const PlanRequest& r) {
  const Clock::time_point start = Clock::now();
  TDM_RETURN_IF_ERROR(CheckRequest(r));
  PlanResult result;
  switch (r.mode) {
    case PlanMode::kDirect: PlanDirect(r, r.goal.cast<float>(), &result); break;
    case PlanMode::kPusherStages: PlanDirect(r, StageGoal(r.state, r.goal), &result); break;
    case PlanMode::kGoalSampling: PlanSubgoals(r, r.horizon, &result); break;
    case PlanMode::kMultiStep:
      PlanSubgoals(r, r.segment_steps > 0 ? r.segment_steps : options_.config.segment_steps, &result);
      break;
    case PlanMode::kModelBased: PlanModelBased(r, &result); break;
  }
  result.weights_version = r.mode == PlanMode::kModelBased ? dynamics_->version() : tdm_version_;
  result.compute_ms = MsSince(start);
  if (r.deadline && Clock::now() > *r.deadline) result.deadline_exceeded = true;
  if (result.action.size() == 0) {
    return DeadlineExceededError(
        fmt::format("mode {}: the deadline passed before any candidate was scored", PlanModeName(r.mode)));
  }
  return result;
}

}  // namespace tdm::planner
