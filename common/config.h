#pragma once
// Plain configuration structs, one per component. Parsed from protobuf text format in
// common/proto (config_io.h), validated whole there, then passed by const& into the
// components. Every field has a default and a unit, written here only. No globals.
//
// Each struct lists its fields once, in Serialize(Archive*), under the name config.proto
// gives them: reading, writing, comparing and printing follow from that list
// (common/proto/config_archive.cc). A new field is: the member here, one TDM_CONFIG_FIELD
// line, the proto field (same name and type), and its check in config_validate.cc.
// Enumerators carry the proto's numbers.

#include <cstdint>
#include <string>
#include <vector>

// Archive::Visit("name", &member): the member's name is its proto field's name.
#define TDM_CONFIG_FIELD(archive, member) (archive)->Visit(#member, &(member))

namespace tdm::common {

enum class Activation { kRelu = 1, kSoftplus = 2 };
enum class OutputActivation { kLinear, kTanh };

// NetworkConfig::hidden_bias_init's range, [-1, 1]: the one check the config validator and
// the learners' own Create share (false for NaN and inf too).
inline bool HiddenBiasInitOk(double value) { return value >= -1.0 && value <= 1.0; }

struct NetworkConfig {
  std::vector<int> hidden = {300, 300};       // hidden layer widths
  Activation activation = Activation::kRelu;  // hidden activation
  double hidden_bias_init = 0.1;              // every hidden bias at the start (rlkit: 0.1)
  // Each hidden pre-activation normalised per sample (layer norm, no gain or bias; MlpShape);
  // not in the paper (docs/robust_tdm.md §5).
  bool layer_norm = false;

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, hidden);
    TDM_CONFIG_FIELD(a, activation);
    TDM_CONFIG_FIELD(a, hidden_bias_init);
    TDM_CONFIG_FIELD(a, layer_norm);
  }
};

// TDM, or a baseline in the same learner (docs/reference.md §1, paper appendix A):
//   kDdpg        dense task reward -d(G(s'), g) on the task metric (or the task's shaped
//                reward, common::ShapedReward), rollout goals only
//   kDdpgSparse  sparse reward (-1 unless within optim.sparse_reward_threshold), rollout goals
//   kHer         the sparse reward with hindsight (future) goals, pre-tanh penalty
//   kModelBased  a delta-state dynamics MLP trained online, MPC through it (control and
//                eval_control mode MODEL_BASED: random shooting, planner.model_sequences x
//                planner.model_horizon); normalisation from the first
//                optim.dynamics_normalization_episodes episodes of random actions
// Baselines have a scalar critic Q(s, a, g) with no output structure, no horizon input
// (relabel.tau_max 0 keeps the tau input at 0) and bootstrap until a true terminal.
enum class Algorithm { kTdm = 1, kDdpg = 2, kDdpgSparse = 3, kHer = 4, kModelBased = 5 };
inline bool IsTdm(Algorithm a) { return a == Algorithm::kTdm; }
inline bool HasSparseReward(Algorithm a) { return a == Algorithm::kDdpgSparse || a == Algorithm::kHer; }
// Q = -|f - g| per dim, -sum_j |f_j - g_j|, or -|f| per dim (the authors' plotted cheetah critic:
// f is then no goal-space prediction, so no planner mode that reads one; docs/fidelity.md §3)
enum class CriticStructure { kVectorized = 1, kScalar = 2, kNorm = 3 };
enum class GoalStrategy { kFuture = 1, kBuffer = 2, kRollout = 3, kStored = 4 };
enum class CriticLoss { kHuber = 1, kMse = 2 };
enum class TargetUpdate { kPolyak = 1, kHard = 2 };

struct ReplayConfig {
  int64_t capacity = 200000;  // transitions kept (ring)

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, capacity);
  }
};

inline constexpr int kMaxStoredGoals = 64;  // RelabelConfig::stored_goals' upper bound

struct RelabelConfig {
  GoalStrategy strategy = GoalStrategy::kFuture;  // for the non-rollout rows
  double rollout_goal_fraction = 0.25;            // rows of each batch that keep the rollout goal
  int tau_max = 15;                               // tau ~ U{0..tau_max}
  int stored_goals = 4;                           // kStored: future goals fixed per transition
  // Share of the future-goal rows (kFuture, kStored) whose tau is the goal's own offset: a goal
  // taken j steps after s' gets min(tau_max, j) instead of U{0..tau_max}, so the goal is where
  // the episode really was tau steps on. 0 = the paper's sampling.
  double tau_from_goal_offset = 0.0;

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, strategy);
    TDM_CONFIG_FIELD(a, rollout_goal_fraction);
    TDM_CONFIG_FIELD(a, tau_max);
    TDM_CONFIG_FIELD(a, stored_goals);
    TDM_CONFIG_FIELD(a, tau_from_goal_offset);
  }
};

struct OptimConfig {
  int batch_size = 128;
  double critic_lr = 1e-3;
  double policy_lr = 1e-4;
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  double adam_eps = 1e-8;
  double reward_scale = 1.0;             // r = -scale * w .* |G(s') - g| at tau == 0
  double discount = 1.0;                 // gamma in the TD target (1 in every TDM run)
  CriticLoss loss = CriticLoss::kHuber;  // Huber has delta 1 (SmoothL1)
  double huber_delta = 1.0;
  TargetUpdate target_update = TargetUpdate::kPolyak;
  double polyak = 0.999;  // target <- polyak * target + (1 - polyak) * online
  // Updates between hard copies (kHard). rlkit's examples copied every 1000 *env steps*,
  // i.e. every 1000 * I updates; set it to that product to reproduce them.
  int64_t hard_update_period = 1000;
  double policy_pre_activation_weight = 0.0;  // penalty on pre-tanh^2 (HER); 0 for TDM
  // The penalty acts only past this |pre-tanh| (a hinge, max(0, |z| - margin)^2): 0 is the
  // quadratic of HER and rlkit; 3 leaves every action up to tanh(3) = 0.995 unbiased and only
  // pulls a saturated tanh back (docs/learning_health.md).
  double policy_pre_activation_margin = 0.0;
  // The penalty taxes each output's mean over the batch instead of each sample's: a policy
  // stuck at a bound whatever the state pays; one that saturates either way by state (a
  // bang-bang controller, point2d's best) pays nothing.
  bool policy_pre_activation_on_batch_mean = false;
  // The policy gradient that would move an action toward 0 passes the tanh undamped (its
  // derivative taken as 1); one that pushes the action out is damped by 1 - a^2 as usual. A
  // saturated output can come back when the critic asks for it; nothing is taxed.
  bool policy_tanh_inward_straight_through = false;
  // Updates before the first policy step: the critic learns alone from the early data first,
  // so the policy does not climb the random critic's slopes into a saturated tanh.
  int64_t policy_delay_updates = 0;
  // The robust variant (deploy/configs/algorithms/tdm_robust.pbtxt, docs/robust_tdm.md), after
  // TD3 (Fujimoto et al. 2018). All off by default, which is TDM as published:
  bool twin_critics = false;                 // a second critic; the target takes the elementwise min of both
  double target_policy_noise = 0.0;          // std of N(0, s^2) on the target policy's action [action units]
  double target_noise_clip = 0.5;            // that noise clipped to +-this [action units]
  int policy_update_period = 1;              // policy step and polyak target update every this many updates
  double sparse_reward_threshold = 0.05;     // [metric units] DDPG-sparse/HER: reward 0 within, else -1
  int dynamics_normalization_episodes = 20;  // MODEL_BASED: random-action episodes for the statistics
  int input_normalization_episodes = 0;      // TDM and baselines: same for the input normalisation; 0 = none
  // Transitions stored before the first update; 0 = batch_size. Use MinReplayBeforeUpdates().
  int64_t min_replay_size = 0;

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, batch_size);
    TDM_CONFIG_FIELD(a, critic_lr);
    TDM_CONFIG_FIELD(a, policy_lr);
    TDM_CONFIG_FIELD(a, adam_beta1);
    TDM_CONFIG_FIELD(a, adam_beta2);
    TDM_CONFIG_FIELD(a, adam_eps);
    TDM_CONFIG_FIELD(a, reward_scale);
    TDM_CONFIG_FIELD(a, discount);
    TDM_CONFIG_FIELD(a, loss);
    TDM_CONFIG_FIELD(a, huber_delta);
    TDM_CONFIG_FIELD(a, target_update);
    TDM_CONFIG_FIELD(a, polyak);
    TDM_CONFIG_FIELD(a, hard_update_period);
    TDM_CONFIG_FIELD(a, policy_pre_activation_weight);
    TDM_CONFIG_FIELD(a, policy_pre_activation_margin);
    TDM_CONFIG_FIELD(a, policy_pre_activation_on_batch_mean);
    TDM_CONFIG_FIELD(a, policy_tanh_inward_straight_through);
    TDM_CONFIG_FIELD(a, policy_delay_updates);
    TDM_CONFIG_FIELD(a, twin_critics);
    TDM_CONFIG_FIELD(a, target_policy_noise);
    TDM_CONFIG_FIELD(a, target_noise_clip);
    TDM_CONFIG_FIELD(a, policy_update_period);
    TDM_CONFIG_FIELD(a, sparse_reward_threshold);
    TDM_CONFIG_FIELD(a, dynamics_normalization_episodes);
    TDM_CONFIG_FIELD(a, input_normalization_episodes);
    TDM_CONFIG_FIELD(a, min_replay_size);
  }
};

struct ExplorationConfig {
  double ou_theta = 0.1;  // x += theta * (0 - x) + sigma * N(0, 1), per env step
  double ou_sigma = 0.1;
  // the process restarts at 0 with each episode; false: it runs on across episodes, as in the
  // authors' cheetah and ant runs (docs/fidelity.md item 5)
  bool ou_reset_each_episode = true;

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, ou_theta);
    TDM_CONFIG_FIELD(a, ou_sigma);
    TDM_CONFIG_FIELD(a, ou_reset_each_episode);
  }
};

struct EvalConfig {
  int64_t every_env_steps = 1000;  // evaluate after every this many env steps (and at 0); 0 = never
  int episodes = 5;                // noise-free evaluation episodes per evaluation
  // the authors' evaluation rollouts hand the policy its tau one step late: steps 0 and 1 both
  // see tau_max (docs/fidelity.md, "tau during evaluation"); false: tau counts down from step 0
  bool tau_one_step_lag = false;

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, every_env_steps);
    TDM_CONFIG_FIELD(a, episodes);
    TDM_CONFIG_FIELD(a, tau_one_step_lag);
  }
};

// How actions are chosen (planner/planner.h has the modes' definitions).
enum class PlanMode { kDirect = 0, kGoalSampling = 1, kMultiStep = 2, kModelBased = 3, kPusherStages = 4 };

// The action source of actors (exploration, noise added on top) or of evaluation.
struct ControlConfig {
  PlanMode mode = PlanMode::kDirect;  // kDirect = the in-process policy, eq. 9
  bool use_planner_service = false;   // actors: ask tdm-planner over LCM (else plan in process)
  double plan_timeout_ms = 50.0;      // [ms] wait for a reply before acting with the policy
  bool use_cem = false;               // CEM refinement rounds
  int num_candidates = 0;             // 0 = the planner's default
  int segment_steps = 0;              // multi_step K [env steps]; 0 = the planner's default
  bool best_effort = false;           // past the deadline, take the planner's best plan so far
  int num_planners = 0;               // > 0: actor i asks only planner-(i % num_planners); 0 = any
  // The rollout horizon: the tau given at an episode's start, counting down each step and
  // wrapping to it after 0 (docs/reference.md §1.6); -1 = relabel.tau_max, as the authors ran.
  int rollout_tau_max = -1;

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, mode);
    TDM_CONFIG_FIELD(a, use_planner_service);
    TDM_CONFIG_FIELD(a, plan_timeout_ms);
    TDM_CONFIG_FIELD(a, use_cem);
    TDM_CONFIG_FIELD(a, num_candidates);
    TDM_CONFIG_FIELD(a, segment_steps);
    TDM_CONFIG_FIELD(a, best_effort);
    TDM_CONFIG_FIELD(a, num_planners);
    TDM_CONFIG_FIELD(a, rollout_tau_max);
  }
};

enum class PlannerPrecision { kFp32 = 0, kBf16 = 1 };

// The planner (in process or tdm-planner).
struct PlannerConfig {
  int threads = 2;  // 1 or 2
  // Candidate batches; BF16 is faster on AVX-512 BF16 CPUs (bench/RESULTS.md section 6).
  PlannerPrecision precision = PlannerPrecision::kFp32;
  int num_candidates = 10000;        // eq. 8's N, multi_step's uniform round
  int cem_iterations = 3;            // refinement rounds with use_cem
  int cem_population = 2000;         // candidates per refinement round
  double cem_elite_fraction = 0.1;   // of each round
  int segment_steps = 5;             // multi_step K [env steps]
  double intermediate_margin = 0.1;  // [goal units] widening of intermediate subgoal boxes
  double constraint_weight = 0.0;    // lambda: feasibility penalty on |p - g| (0 = eq. 8 as published)
  int model_sequences = 512;         // model_based N
  int model_horizon = 15;            // model_based H [env steps]
  // pusher_stages, stage 2: the hand's goal leads the object this fraction of the way to the
  // object's target (0 = the authors' heuristic, the hand on the object; docs/learning_health.md §8)
  double stage_hand_lead = 0.0;

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, threads);
    TDM_CONFIG_FIELD(a, precision);
    TDM_CONFIG_FIELD(a, num_candidates);
    TDM_CONFIG_FIELD(a, cem_iterations);
    TDM_CONFIG_FIELD(a, cem_population);
    TDM_CONFIG_FIELD(a, cem_elite_fraction);
    TDM_CONFIG_FIELD(a, segment_steps);
    TDM_CONFIG_FIELD(a, intermediate_margin);
    TDM_CONFIG_FIELD(a, constraint_weight);
    TDM_CONFIG_FIELD(a, model_sequences);
    TDM_CONFIG_FIELD(a, model_horizon);
    TDM_CONFIG_FIELD(a, stage_hand_lead);
  }
};

struct TaskConfig {
  std::string name = "point2d";  // a registered task: point2d, reacher7dof
  int horizon = 0;               // episode length override; 0 = the task's own
  // pusher2d tasks only: the palm also collides with the arm's distal links and gripper, as in
  // the authors' model (docs/fidelity.md item 4); false: only the puck meets it
  bool palm_hits_arm = false;
  // ant_pos only: the COM observation (the goal position) is the whole ant's, as in the
  // authors' env (docs/fidelity.md item 6); false: the torso body's own
  bool ant_whole_body_com = false;

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, name);
    TDM_CONFIG_FIELD(a, horizon);
    TDM_CONFIG_FIELD(a, palm_hits_arm);
    TDM_CONFIG_FIELD(a, ant_whole_body_com);
  }
};

struct RunConfig {
  std::string name = "run";                   // runs/<name>/ under output_dir
  std::string output_dir = "runs";            // parent folder of run folders
  int64_t env_steps = 10000;                  // budget: total training env steps
  int64_t checkpoint_every_env_steps = 5000;  // 0 = only at the end
  double progress_every_s = 5.0;              // progress line period [s]
  int threads = 2;                            // learner threads: 1, or 2 (policy and critic steps in parallel)

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, name);
    TDM_CONFIG_FIELD(a, output_dir);
    TDM_CONFIG_FIELD(a, env_steps);
    TDM_CONFIG_FIELD(a, checkpoint_every_env_steps);
    TDM_CONFIG_FIELD(a, progress_every_s);
    TDM_CONFIG_FIELD(a, threads);
  }
};

enum class ExpiryAction { kHold = 0, kZeroTorque = 1 };  // a robot's answer to an expired command

// The hardware bridge actor and the tdm-robot-sim driver (actor/hardware). Limits come from the
// task's MJCF, the robot description: torque limits = ctrlrange x gear, joint limits = range.
struct RobotConfig {
  bool use_bridge = false;           // actors step the robot through the bridge, not MuJoCo
  std::string channel_prefix;        // robot channels <prefix>ROBOT_COMMAND/_STATUS/_ESTOP
  std::string lcm_url;               // the robot's LCM; "" = the actor's URL
  double status_timeout_ms = 200;    // [ms] wait for the status that answers a command
  int64_t max_weights_lag = 20;      // [versions] behind the learner's newest: refuse to act
  double max_weights_age_s = 30;     // [s] without word from the learner: refuse to act
  double torque_scale = 1.0;         // (0, 1]: fraction of the model's torque limits used
  double joint_limit_margin = 0.05;  // [rad or m] no torque pushing further within this of a limit
  double max_joint_velocity = 50;    // [rad/s or m/s] a status beyond it is rejected
  // The bridge's safety envelope (actor/hardware/robot_model.h ApplySafetyEnvelope), which no
  // policy output passes: a joint heading for a limit faster than it can stop before the margin
  // (braking with envelope_brake_fraction of its torque limit) is braked at full torque, and
  // one faster than envelope_max_velocity (0: no cap) gets no torque that speeds it up.
  double envelope_brake_fraction = 0.5;    // (0, 1]
  double envelope_max_velocity = 0;        // [rad/s or m/s] >= 0
  double reset_kp = 25;                    // [1/s^2] reset procedure: PD to the model's qpos0, gains per
  double reset_kd = 10;                    // [1/s]   unit of joint inertia (MJCF dof_M0): w0 5 rad/s, zeta 1
  double reset_position_tolerance = 0.02;  // [rad] reset done when every joint is this close
  double reset_velocity_tolerance = 0.05;  // [rad/s] and this slow
  double reset_timeout_s = 5;              // [s of robot time] then the reset has failed
  // tdm-robot-sim
  double sim_rate_hz = 0;                            // status rate in real time; 0 = lock-step (a tick per command)
  double command_expiry_ms = 50;                     // [ms] a command older than this is not applied
  ExpiryAction expiry_action = ExpiryAction::kHold;  // then: hold position, or zero torque
  double sim_heartbeat_ms = 100;                     // [ms] lock-step: status period while no command comes

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, use_bridge);
    TDM_CONFIG_FIELD(a, channel_prefix);
    TDM_CONFIG_FIELD(a, lcm_url);
    TDM_CONFIG_FIELD(a, status_timeout_ms);
    TDM_CONFIG_FIELD(a, max_weights_lag);
    TDM_CONFIG_FIELD(a, max_weights_age_s);
    TDM_CONFIG_FIELD(a, torque_scale);
    TDM_CONFIG_FIELD(a, joint_limit_margin);
    TDM_CONFIG_FIELD(a, max_joint_velocity);
    TDM_CONFIG_FIELD(a, envelope_brake_fraction);
    TDM_CONFIG_FIELD(a, envelope_max_velocity);
    TDM_CONFIG_FIELD(a, reset_kp);
    TDM_CONFIG_FIELD(a, reset_kd);
    TDM_CONFIG_FIELD(a, reset_position_tolerance);
    TDM_CONFIG_FIELD(a, reset_velocity_tolerance);
    TDM_CONFIG_FIELD(a, reset_timeout_s);
    TDM_CONFIG_FIELD(a, sim_rate_hz);
    TDM_CONFIG_FIELD(a, command_expiry_ms);
    TDM_CONFIG_FIELD(a, expiry_action);
    TDM_CONFIG_FIELD(a, sim_heartbeat_ms);
  }
};

struct ExperimentConfig {
  TaskConfig task;
  Algorithm algorithm = Algorithm::kTdm;
  CriticStructure critic_structure = CriticStructure::kVectorized;
  NetworkConfig critic;
  NetworkConfig policy;
  ReplayConfig replay;
  RelabelConfig relabel;
  OptimConfig optim;
  int updates_per_env_step = 25;  // I
  ExplorationConfig exploration;
  EvalConfig eval;
  ControlConfig control;       // actors' action source during training
  ControlConfig eval_control;  // evaluation's action source
  PlannerConfig planner;
  RobotConfig robot;
  uint64_t seed = 0;
  RunConfig run;

  template <typename Archive>
  void Serialize(Archive* a) {
    TDM_CONFIG_FIELD(a, task);
    TDM_CONFIG_FIELD(a, algorithm);
    TDM_CONFIG_FIELD(a, critic_structure);
    TDM_CONFIG_FIELD(a, critic);
    TDM_CONFIG_FIELD(a, policy);
    TDM_CONFIG_FIELD(a, replay);
    TDM_CONFIG_FIELD(a, relabel);
    TDM_CONFIG_FIELD(a, optim);
    TDM_CONFIG_FIELD(a, updates_per_env_step);
    TDM_CONFIG_FIELD(a, exploration);
    TDM_CONFIG_FIELD(a, eval);
    TDM_CONFIG_FIELD(a, control);
    TDM_CONFIG_FIELD(a, eval_control);
    TDM_CONFIG_FIELD(a, planner);
    TDM_CONFIG_FIELD(a, robot);
    TDM_CONFIG_FIELD(a, seed);
    TDM_CONFIG_FIELD(a, run);
  }
};

// Transitions the replay holds before the first update (optim.min_replay_size, 0 = a batch).
inline int64_t MinReplayBeforeUpdates(const ExperimentConfig& config) {
  return config.optim.min_replay_size > 0 ? config.optim.min_replay_size : config.optim.batch_size;
}

// The tau a rollout under `control` (config.control or config.eval_control) starts from and
// cycles down from: control.rollout_tau_max, or relabel.tau_max when that is -1.
inline int RolloutTauMax(const ExperimentConfig& config, const ControlConfig& control) {
  return control.rollout_tau_max >= 0 ? control.rollout_tau_max : config.relabel.tau_max;
}

}  // namespace tdm::common
