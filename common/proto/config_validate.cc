// Required fields and the range of every value (config_internal.h, config.proto's comments).

#include "common/proto/config_internal.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/message.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "common/check.h"
#include "common/config_checks.h"
#include "common/plan_mode.h"
#include "common/proto/config.pb.h"
#include "common/proto/config_io.h"

namespace tdm::common::config_internal {
namespace {

using Problems = ConfigProblems;

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

bool IsSafeFolderName(const std::string& name) {
  if (name.empty() || name.size() > 128 || name[0] == '.') return false;
  for (char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '.' ||
                    ch == '_' || ch == '-';
    if (!ok) return false;
  }
  return true;
}

void CheckNetwork(const NetworkConfig& net, const std::string& path, Problems* problems) {
  constexpr int kMaxWidth = 1 << 16;
  for (size_t i = 0; i < net.hidden.size(); ++i) {
    const int width = net.hidden[i];
    problems->Expect(width > 0 && width <= kMaxWidth, fmt::format("{}.hidden[{}]", path, i), width,
                     fmt::format("a width in [1, {}]", kMaxWidth));
  }
  const int activation = static_cast<int>(net.activation);
  problems->Expect(net.activation == Activation::kRelu || net.activation == Activation::kSoftplus, path + ".activation",
                   activation, "RELU or SOFTPLUS");
  problems->Expect(HiddenBiasInitOk(net.hidden_bias_init), path + ".hidden_bias_init", net.hidden_bias_init,
                   "in [-1, 1]");
}

}  // namespace

std::vector<std::string> MissingRequired(const proto::ExperimentConfig& p,
                                         const std::vector<std::string>& known_tasks) {
  std::vector<std::string> problems;
  if (!p.task().has_name()) {
    problems.push_back(known_tasks.empty()
                           ? std::string("task.name: missing (required; expected a registered task name)")
                           : "task.name: missing (required; expected one of " + Join(known_tasks, ", ") + ")");
  }
  if (!p.has_seed()) problems.push_back("seed: missing (required; expected an integer in [0, 2^64))");
  if (!p.run().has_name()) problems.push_back("run.name: missing (required; expected a run folder name)");
  if (!p.run().has_env_steps()) problems.push_back("run.env_steps: missing (required; expected > 0)");
  return problems;
}

std::vector<std::string> ValidationProblems(const ExperimentConfig& c, const std::vector<std::string>& known_tasks) {
  Problems p;
  // NaN fails every range test below: each test is written as "value is inside"

  // task
  if (c.task.name.empty()) {
    p.Add("task.name: \"\" (expected a registered task name)");
  } else if (!known_tasks.empty()) {
    bool known = false;
    for (const std::string& task : known_tasks) known = known || task == c.task.name;
    p.Expect(known, "task.name", Quoted(c.task.name), "one of " + Join(known_tasks, ", "));
  }
  p.Expect(c.task.horizon >= 0, "task.horizon", c.task.horizon, ">= 0; 0 = the task's own");
  if (c.task.palm_hits_arm) {
    p.Expect(c.task.name.rfind("pusher2d", 0) == 0, "task.palm_hits_arm", "true",
             "false for task " + Quoted(c.task.name) + " (a pusher2d task's palm only)");
  }
  if (c.task.ant_whole_body_com) {
    p.Expect(c.task.name == "ant_pos", "task.ant_whole_body_com", "true",
             "false for task " + Quoted(c.task.name) + " (ant_pos only)");
  }

  // algorithm and networks
  p.Expect(c.optim.dynamics_normalization_episodes >= 1, "optim.dynamics_normalization_episodes",
           c.optim.dynamics_normalization_episodes, ">= 1");
  p.Expect(c.optim.input_normalization_episodes >= 0 && c.optim.input_normalization_episodes <= 1000,
           "optim.input_normalization_episodes", c.optim.input_normalization_episodes, "in [0, 1000]; 0 = none");
  if (c.algorithm == Algorithm::kModelBased) {
    p.Expect(c.optim.input_normalization_episodes == 0, "optim.input_normalization_episodes",
             c.optim.input_normalization_episodes,
             "0 for MODEL_BASED (its model has its own, optim.dynamics_normalization_episodes)");
  }
  p.Expect(c.optim.sparse_reward_threshold > 0 && std::isfinite(c.optim.sparse_reward_threshold),
           "optim.sparse_reward_threshold", c.optim.sparse_reward_threshold, "> 0, finite");
  if (!IsTdm(c.algorithm)) {
    // baselines have no horizon: the tau input stays 0; they plan with nothing but the policy
    p.Expect(c.relabel.tau_max == 0, "relabel.tau_max", c.relabel.tau_max,
             "0 for a baseline (DDPG, DDPG_SPARSE, HER have no horizon input)");
    const bool model_based = c.algorithm == Algorithm::kModelBased;
    const PlanMode mode = model_based ? PlanMode::kModelBased : PlanMode::kDirect;
    const char* expected = model_based ? "model_based for MODEL_BASED (MPC through the learned dynamics)"
                                       : "DIRECT for a baseline (the planner needs a TDM critic)";
    p.Expect(c.control.mode == mode, "control.mode", PlanModeName(c.control.mode), expected);
    p.Expect(c.eval_control.mode == mode, "eval_control.mode", PlanModeName(c.eval_control.mode), expected);
    // a model-free baseline acts with its policy; the model-based one plans, in process (tdm-train)
    // or through the planner service (a distributed run)
    p.Expect(model_based || !c.control.use_planner_service, "control.use_planner_service", "true",
             "false for a model-free baseline (it acts with its policy)");
  }
  p.Expect(c.critic_structure == CriticStructure::kVectorized || c.critic_structure == CriticStructure::kScalar ||
               c.critic_structure == CriticStructure::kNorm,
           "critic_structure", static_cast<int>(c.critic_structure), "VECTORIZED, SCALAR or NORM");
  const bool norm = c.critic_structure == CriticStructure::kNorm;
  if (norm) {
    // Q = -|f|: f is no goal-space state, so nothing may plan through it (the modes: below)
    p.Expect(IsTdm(c.algorithm), "critic_structure", "NORM",
             "VECTORIZED or SCALAR for " + AlgorithmName(c.algorithm) + " (NORM is a TDM critic)");
    // the service's replies carry a predicted goal-space state, which such a critic has not
    p.Expect(!c.control.use_planner_service, "control.use_planner_service", "true",
             "false with critic_structure NORM (a plan reply carries a predicted state; Q = -|f| predicts none)");
  }
  CheckNetwork(c.critic, "critic", &p);
  CheckNetwork(c.policy, "policy", &p);

  // replay and relabelling
  p.Expect(c.replay.capacity > 0, "replay.capacity", c.replay.capacity, "> 0");
  if (c.optim.min_replay_size != 0) {
    p.Expect(c.optim.min_replay_size >= c.optim.batch_size && c.optim.min_replay_size <= c.replay.capacity,
             "optim.min_replay_size", c.optim.min_replay_size,
             fmt::format("0 (= optim.batch_size) or in [optim.batch_size = {}, replay.capacity = {}]",
                         c.optim.batch_size, c.replay.capacity));
  }
  if (c.replay.capacity > 0 && c.optim.batch_size > 0) {
    p.Expect(c.replay.capacity >= c.optim.batch_size, "replay.capacity", c.replay.capacity,
             fmt::format(">= optim.batch_size = {}", c.optim.batch_size));
  }
  p.Expect(c.relabel.strategy == GoalStrategy::kFuture || c.relabel.strategy == GoalStrategy::kBuffer ||
               c.relabel.strategy == GoalStrategy::kRollout || c.relabel.strategy == GoalStrategy::kStored,
           "relabel.strategy", static_cast<int>(c.relabel.strategy), "FUTURE, BUFFER, ROLLOUT or STORED");
  p.Expect(c.relabel.rollout_goal_fraction >= 0.0 && c.relabel.rollout_goal_fraction <= 1.0,
           "relabel.rollout_goal_fraction", c.relabel.rollout_goal_fraction, "in [0, 1]");
  p.Expect(c.relabel.tau_max >= 0, "relabel.tau_max", c.relabel.tau_max, ">= 0");
  p.Expect(c.relabel.tau_from_goal_offset >= 0.0 && c.relabel.tau_from_goal_offset <= 1.0,
           "relabel.tau_from_goal_offset", c.relabel.tau_from_goal_offset, "in [0, 1]");
  p.Expect(c.relabel.stored_goals >= 1 && c.relabel.stored_goals <= kMaxStoredGoals, "relabel.stored_goals",
           c.relabel.stored_goals, fmt::format("in [1, {}]", kMaxStoredGoals));

  // optimisation
  const OptimConfig& o = c.optim;
  p.Expect(o.batch_size > 0, "optim.batch_size", o.batch_size, "> 0");
  p.Expect(o.critic_lr > 0.0 && o.critic_lr <= 1.0, "optim.critic_lr", o.critic_lr, "in (0, 1]");
  p.Expect(o.policy_lr > 0.0 && o.policy_lr <= 1.0, "optim.policy_lr", o.policy_lr, "in (0, 1]");
  p.Expect(o.adam_beta1 >= 0.0 && o.adam_beta1 < 1.0, "optim.adam_beta1", o.adam_beta1, "in [0, 1)");
  p.Expect(o.adam_beta2 >= 0.0 && o.adam_beta2 < 1.0, "optim.adam_beta2", o.adam_beta2, "in [0, 1)");
  p.Expect(o.adam_eps > 0.0 && std::isfinite(o.adam_eps), "optim.adam_eps", o.adam_eps, "> 0, finite");
  p.Expect(o.reward_scale > 0.0 && std::isfinite(o.reward_scale), "optim.reward_scale", o.reward_scale, "> 0, finite");
  p.Expect(o.discount > 0.0 && o.discount <= 1.0, "optim.discount", o.discount, "in (0, 1]");
  p.Expect(o.loss == CriticLoss::kHuber || o.loss == CriticLoss::kMse, "optim.loss", static_cast<int>(o.loss),
           "HUBER or MSE");
  p.Expect(o.huber_delta > 0.0 && std::isfinite(o.huber_delta), "optim.huber_delta", o.huber_delta, "> 0, finite");
  p.Expect(o.target_update == TargetUpdate::kPolyak || o.target_update == TargetUpdate::kHard, "optim.target_update",
           static_cast<int>(o.target_update), "POLYAK or HARD");
  p.Expect(o.polyak >= 0.0 && o.polyak < 1.0, "optim.polyak", o.polyak, "in [0, 1)");
  p.Expect(o.hard_update_period > 0, "optim.hard_update_period", o.hard_update_period, "> 0");
  p.Expect(o.policy_pre_activation_weight >= 0.0 && std::isfinite(o.policy_pre_activation_weight),
           "optim.policy_pre_activation_weight", o.policy_pre_activation_weight, ">= 0, finite");
  p.Expect(o.policy_pre_activation_margin >= 0.0 && std::isfinite(o.policy_pre_activation_margin),
           "optim.policy_pre_activation_margin", o.policy_pre_activation_margin, ">= 0, finite");
  p.Expect(o.policy_delay_updates >= 0, "optim.policy_delay_updates", o.policy_delay_updates, ">= 0");
  p.Expect(o.target_policy_noise >= 0.0 && std::isfinite(o.target_policy_noise), "optim.target_policy_noise",
           o.target_policy_noise, ">= 0, finite");
  p.Expect(o.target_noise_clip > 0.0 && std::isfinite(o.target_noise_clip), "optim.target_noise_clip",
           o.target_noise_clip, "> 0, finite");
  p.Expect(o.policy_update_period >= 1 && o.policy_update_period <= 1000, "optim.policy_update_period",
           o.policy_update_period, "in [1, 1000]");
  p.Expect(c.updates_per_env_step > 0, "updates_per_env_step", c.updates_per_env_step, "> 0");

  // exploration and evaluation
  p.Expect(c.exploration.ou_theta >= 0.0 && c.exploration.ou_theta <= 1.0, "exploration.ou_theta",
           c.exploration.ou_theta, "in [0, 1]");
  p.Expect(c.exploration.ou_sigma >= 0.0 && std::isfinite(c.exploration.ou_sigma), "exploration.ou_sigma",
           c.exploration.ou_sigma, ">= 0, finite");
  p.Expect(c.eval.every_env_steps >= 0, "eval.every_env_steps", c.eval.every_env_steps, ">= 0; 0 = never");
  if (c.eval.every_env_steps > 0) {
    p.Expect(c.eval.episodes >= 1, "eval.episodes", c.eval.episodes,
             fmt::format(">= 1 when eval.every_env_steps = {} > 0", c.eval.every_env_steps));
  } else {
    p.Expect(c.eval.episodes >= 0, "eval.episodes", c.eval.episodes, ">= 0");
  }

  // run
  p.Expect(IsSafeFolderName(c.run.name), "run.name", Quoted(c.run.name),
           "1-128 characters from [A-Za-z0-9._-], not starting with '.'");
  p.Expect(!c.run.output_dir.empty(), "run.output_dir", Quoted(c.run.output_dir), "a non-empty path");
  p.Expect(c.run.env_steps > 0, "run.env_steps", c.run.env_steps, "> 0");
  p.Expect(c.run.checkpoint_every_env_steps >= 0, "run.checkpoint_every_env_steps", c.run.checkpoint_every_env_steps,
           ">= 0; 0 = only at the end");
  p.Expect(c.run.progress_every_s > 0.0 && std::isfinite(c.run.progress_every_s), "run.progress_every_s",
           c.run.progress_every_s, "> 0 s, finite");
  p.Expect(c.run.threads == 1 || c.run.threads == 2, "run.threads", c.run.threads, "1 or 2");

  // action sources and the planner
  for (const auto& [path, control] :
       {std::pair<std::string, const ControlConfig*>{"control", &c.control}, {"eval_control", &c.eval_control}}) {
    p.Expect(control->plan_timeout_ms > 0 && std::isfinite(control->plan_timeout_ms), path + ".plan_timeout_ms",
             control->plan_timeout_ms, "> 0 ms, finite");
    p.Expect(control->num_candidates >= 0 && control->num_candidates <= 1000000, path + ".num_candidates",
             control->num_candidates, "in [0, 1000000]; 0 = the planner's default");
    p.Expect(control->segment_steps >= 0, path + ".segment_steps", control->segment_steps,
             ">= 0; 0 = the planner's default");
    p.Expect(control->num_planners >= 0 && control->num_planners <= 1024, path + ".num_planners", control->num_planners,
             "in [0, 1024]; 0 = any planner");
    if (norm) {
      p.Expect(ActsWithoutPredictedState(control->mode), path + ".mode", PlanModeName(control->mode),
               "direct or pusher_stages with critic_structure NORM (its f predicts no state to plan with)");
    }
    // the critic and policy never see a tau past relabel.tau_max in training
    p.Expect(control->rollout_tau_max == -1 ||
                 (control->rollout_tau_max >= 0 && control->rollout_tau_max <= c.relabel.tau_max),
             path + ".rollout_tau_max", control->rollout_tau_max,
             fmt::format("in [-1, relabel.tau_max = {}]; -1 = relabel.tau_max", c.relabel.tau_max));
  }
  p.Expect(!c.eval_control.use_planner_service, "eval_control.use_planner_service", "true",
           "false: evaluation plans in process");
  CheckPlannerConfig(c.planner, "planner", &p);
  if (c.planner.stage_hand_lead != 0) {
    // it moves the pusher's stage-2 hand goal and nothing else: on a task without stages it
    // would be taken for a setting that acts. On the pusher it stays allowed under any mode, so
    // the config that ships it takes a baseline overlay (whose policy acts without stages)
    p.Expect(c.task.name.rfind("pusher2d", 0) == 0, "planner.stage_hand_lead", c.planner.stage_hand_lead,
             "0 for task " + Quoted(c.task.name) + " (the pusher2d tasks' stage heuristic only)");
  }
  for (const auto& [path, net] :
       {std::pair<std::string, const NetworkConfig*>{"critic", &c.critic}, {"policy", &c.policy}}) {
    if (net->layer_norm) {
      p.Expect(c.planner.precision != PlannerPrecision::kBf16, "planner.precision", "BF16",
               "FP32 with " + path + ".layer_norm (the BF16 kernels have no layer norm)");
    }
  }

  // the hardware bridge and the robot stand-in
  const RobotConfig& ro = c.robot;
  auto positive = [&p](double v, const char* field, const char* unit) {
    p.Expect(v > 0 && std::isfinite(v), field, v, fmt::format("> 0 {}, finite", unit));
  };
  auto non_negative = [&p](double v, const char* field, const char* unit) {
    p.Expect(v >= 0 && std::isfinite(v), field, v, fmt::format(">= 0 {}, finite", unit));
  };
  p.Expect(std::all_of(ro.channel_prefix.begin(), ro.channel_prefix.end(),
                       [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_'; }) &&
               ro.channel_prefix.size() <= 64,
           "robot.channel_prefix", Quoted(ro.channel_prefix), "at most 64 characters from [A-Za-z0-9_]");
  positive(ro.status_timeout_ms, "robot.status_timeout_ms", "ms");
  p.Expect(ro.max_weights_lag >= 0, "robot.max_weights_lag", ro.max_weights_lag, ">= 0 versions");
  positive(ro.max_weights_age_s, "robot.max_weights_age_s", "s");
  p.Expect(ro.torque_scale > 0 && ro.torque_scale <= 1, "robot.torque_scale", ro.torque_scale, "in (0, 1]");
  non_negative(ro.joint_limit_margin, "robot.joint_limit_margin", "rad");
  positive(ro.max_joint_velocity, "robot.max_joint_velocity", "rad/s");
  p.Expect(ro.envelope_brake_fraction > 0 && ro.envelope_brake_fraction <= 1, "robot.envelope_brake_fraction",
           ro.envelope_brake_fraction, "in (0, 1]");
  non_negative(ro.envelope_max_velocity, "robot.envelope_max_velocity", "rad/s");
  non_negative(ro.reset_kp, "robot.reset_kp", "1/s^2");
  non_negative(ro.reset_kd, "robot.reset_kd", "1/s");
  positive(ro.reset_position_tolerance, "robot.reset_position_tolerance", "rad");
  positive(ro.reset_velocity_tolerance, "robot.reset_velocity_tolerance", "rad/s");
  positive(ro.reset_timeout_s, "robot.reset_timeout_s", "s");
  p.Expect(ro.sim_rate_hz >= 0 && ro.sim_rate_hz <= 2000, "robot.sim_rate_hz", ro.sim_rate_hz,
           "in [0, 2000] Hz; 0 = lock-step");
  positive(ro.command_expiry_ms, "robot.command_expiry_ms", "ms");
  positive(ro.sim_heartbeat_ms, "robot.sim_heartbeat_ms", "ms");
  p.Expect(!(ro.use_bridge && c.control.use_planner_service && c.control.plan_timeout_ms >= ro.status_timeout_ms),
           "control.plan_timeout_ms", c.control.plan_timeout_ms,
           fmt::format("< robot.status_timeout_ms = {} with the bridge", ro.status_timeout_ms));
  return std::move(p.lines());
}

}  // namespace tdm::common::config_internal
