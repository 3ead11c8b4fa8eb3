#include "learner/run/checkpoint_io.h"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "common/check.h"
#include "common/log.h"
#include "common/proto/checkpoint.pb.h"
#include "common/proto/config_io.h"
#include "lcmtypes/weights.h"
#include "learner/run/atomic_file.h"

namespace tdm::learner {
namespace {

std::vector<int> Widths(const common::Mlp& net) {
  std::vector<int> w = {net.shape().input_dim};
  for (int h : net.shape().hidden) w.push_back(h);
  w.push_back(net.shape().output_dim);
  return w;
}

void Put(const Eigen::VectorXf& v, google::protobuf::RepeatedField<float>* out) {
  out->Resize(static_cast<int>(v.size()), 0.0f);
  std::memcpy(out->mutable_data(), v.data(), sizeof(float) * v.size());
}

Eigen::VectorXf Get(const google::protobuf::RepeatedField<float>& in) {
  return Eigen::Map<const Eigen::VectorXf>(in.data(), in.size());
}

void SaveNetwork(const common::Mlp& net, const common::Mlp& target, const common::Adam& adam,
                 proto::NetworkState* out) {
  for (int w : Widths(net)) out->add_layer_widths(w);
  Put(net.params(), out->mutable_params());
  Put(target.params(), out->mutable_target_params());
  Put(adam.m(), out->mutable_adam_m());
  Put(adam.v(), out->mutable_adam_v());
  out->set_adam_steps(adam.step_count());
}

constexpr char kChecksumMagic[4] = {'T', 'D', 'M', 'C'};

// No trained network of ours comes near this in a weight or a gradient moment; a file that
// does was made by hand (or by a learner that had already diverged).
constexpr float kMaxCheckpointValue = 1e4f;
// env steps beyond any run (ten billion: years of a fast simulator)
constexpr int64_t kMaxCheckpointSteps = 10'000'000'000;

// The counters must be ones a run could have reached: none negative, episodes and replay
// inserts at most the env steps, updates at most I per env step, an open episode shorter
// than the horizon.
Status CheckCounters(const proto::Checkpoint& c, const common::ExperimentConfig& config, int horizon) {
  auto bad = [](const char* field, int64_t value, const std::string& expected) {
    return InvalidArgumentError(fmt::format("checkpoint {}: {}, expected {}", field, value, expected));
  };
  const int64_t steps = c.env_steps();
  if (steps < 0 || steps > kMaxCheckpointSteps)
    return bad("env_steps", steps, fmt::format("in [0, {}]", kMaxCheckpointSteps));
  if (c.episodes() < 0 || c.episodes() > steps)
    return bad("episodes", c.episodes(), fmt::format("in [0, env_steps {}]", steps));
  if (c.replay_inserted() < 0 || c.replay_inserted() > steps) {
    return bad("replay_inserted", c.replay_inserted(), fmt::format("in [0, env_steps {}]", steps));
  }
  const int64_t max_updates = steps * static_cast<int64_t>(config.updates_per_env_step);
  if (c.updates() < 0 || c.updates() > max_updates) {
    return bad("updates", c.updates(),
               fmt::format("in [0, {}] (updates_per_env_step {} x env_steps {})", max_updates,
                           config.updates_per_env_step, steps));
  }
  if (c.critic_nonfinite() < 0 || c.critic_nonfinite() > c.updates()) {
    return bad("critic_nonfinite", c.critic_nonfinite(), "in [0, updates]");
  }
  if (c.policy_nonfinite() < 0 || c.policy_nonfinite() > c.updates()) {
    return bad("policy_nonfinite", c.policy_nonfinite(), "in [0, updates]");
  }
  if (c.sim_truncations() < 0 || c.sim_truncations() > steps)
    return bad("sim_truncations", c.sim_truncations(), "in [0, env_steps]");
  if (c.rejected_episodes() < 0 || c.rejected_episodes() > steps) {
    return bad("rejected_episodes", c.rejected_episodes(), "in [0, env_steps]");
  }
  if (c.open_episode_steps() < 0 || c.open_episode_steps() >= std::max(1, horizon)) {
    return bad("open_episode_steps", c.open_episode_steps(), fmt::format("in [0, horizon {})", horizon));
  }
  return OkStatus();
}

// The exploration noise's state: none, or one finite value per action dimension.
Status CheckOuNoiseState(const proto::Checkpoint& c, int action_dim) {
  if (c.ou_noise_state_size() != 0 && c.ou_noise_state_size() != action_dim) {
    return InvalidArgumentError(
        fmt::format("checkpoint ou_noise_state: {} values, expected 0 or the action dimension {}",
                    c.ou_noise_state_size(), action_dim));
  }
  for (int i = 0; i < c.ou_noise_state_size(); ++i) {
    const double x = c.ou_noise_state(i);
    if (!std::isfinite(x) || std::abs(x) > kMaxCheckpointValue) {
      return InvalidArgumentError(
          fmt::format("checkpoint ou_noise_state[{}]: {}, expected finite and within {}", i, x, kMaxCheckpointValue));
    }
  }
  return OkStatus();
}

// The update statistics since the last progress row, one entry per field of
// proto::UpdateAveragesState (the proto and UpdateAverages share the names): the member, the
// count it sums over and the range of one update's value. Save, Load and the check walk this
// list, so a field added to both types needs one line here; UpdateAveragesState's round-trip test
// fails on a proto field the list misses.
constexpr double kMaxStatisticMean = 1e12;
struct AverageSum {
  const char* field;
  double UpdateAverages::*sum;
  int64_t UpdateAverages::*count;  // the count it sums over
  double low, high;                // one update's range
};
constexpr double kNoBound = kMaxStatisticMean;
constexpr double kAge = -1;  // as `high`: the run's largest replay age
constexpr AverageSum kAverageSums[] = {
    {"critic_loss_sum", &UpdateAverages::critic_loss_sum, &UpdateAverages::count, 0, kNoBound},
    {"policy_loss_sum", &UpdateAverages::policy_loss_sum, &UpdateAverages::count, -kNoBound, kNoBound},
    {"q_sum", &UpdateAverages::q_sum, &UpdateAverages::count, -kNoBound, kNoBound},
    {"target_sum", &UpdateAverages::target_sum, &UpdateAverages::health_count, -kNoBound, kNoBound},
    {"critic_grad_sum", &UpdateAverages::critic_grad_sum, &UpdateAverages::health_count, 0, kNoBound},
    {"policy_grad_sum", &UpdateAverages::policy_grad_sum, &UpdateAverages::health_count, 0, kNoBound},
    {"saturated_sum", &UpdateAverages::saturated_sum, &UpdateAverages::health_count, 0, 1},
    {"at_bound_sum", &UpdateAverages::at_bound_sum, &UpdateAverages::health_count, 0, 1},
    {"age_sum", &UpdateAverages::age_sum, &UpdateAverages::health_count, 0, kAge},
    {"rollout_sum", &UpdateAverages::rollout_sum, &UpdateAverages::health_count, 0, 1},
    {"tau_sum", &UpdateAverages::tau_sum, &UpdateAverages::health_count, 0, kNoBound},
};
// the two counts; q_min (the smallest Q, NaN before a health sample) is the one field in neither
// table, saved, loaded and checked on its own
constexpr std::pair<const char*, int64_t UpdateAverages::*> kAverageCounts[] = {
    {"count", &UpdateAverages::count}, {"health_count", &UpdateAverages::health_count}};

const google::protobuf::FieldDescriptor& AverageField(const char* name) {
  const google::protobuf::FieldDescriptor* field = proto::UpdateAveragesState::descriptor()->FindFieldByName(name);
  TDM_CHECK(field != nullptr, "UpdateAveragesState has no field {}", name);
  return *field;
}

// Counts a run could have reached (at most its updates), shares within their counts, norms,
// losses and ages not negative, and no mean beyond kMaxStatisticMean. A sum may be non-finite
// only in a run that has had a non-finite update (whose statistics the straight run's row holds
// too). A file that breaks one was edited: it is refused, naming the field, rather than let into
// the next progress row.
Status CheckUpdateAverages(const proto::Checkpoint& c, const common::ExperimentConfig& config) {
  if (!c.has_update_averages()) return OkStatus();
  const UpdateAverages a = LoadUpdateAverages(c.update_averages());
  const int64_t max_updates = c.env_steps() * static_cast<int64_t>(config.updates_per_env_step);
  auto bad = [](const char* field, double value, const std::string& expected) {
    return InvalidArgumentError(fmt::format("checkpoint update_averages.{}: {}, expected {}", field, value, expected));
  };
  if (a.count < 0 || a.count > max_updates)
    return bad("count", static_cast<double>(a.count),
               fmt::format("in [0, {}] (the run's updates at most)", max_updates));
  if (a.health_count < 0 || a.health_count > a.count)
    return bad("health_count", static_cast<double>(a.health_count), fmt::format("in [0, count {}]", a.count));
  const bool had_nonfinite = c.critic_nonfinite() > 0 || c.policy_nonfinite() > 0;
  const double max_age = std::max(1.0, static_cast<double>(std::max(c.replay_inserted(), c.env_steps())));
  for (const AverageSum& s : kAverageSums) {
    const double value = a.*s.sum;
    const int64_t count = a.*s.count;
    const double n = static_cast<double>(count);
    const double high = s.high == kAge ? max_age : s.high;
    if (!std::isfinite(value) && had_nonfinite) continue;
    if (!std::isfinite(value)) return bad(s.field, value, "finite (the run has had no non-finite update)");
    if (value < s.low * n || value > high * n) {
      return bad(
          s.field, value,
          fmt::format("in [{} x {}, {} x {}] (its count times the per-update range)", s.low, count, high, count));
    }
  }
  const bool q_min_ok = a.health_count == 0 ? std::isnan(a.q_min)
                                            : (!std::isfinite(a.q_min) && had_nonfinite) ||
                                                  (std::isfinite(a.q_min) && std::abs(a.q_min) <= kMaxStatisticMean);
  if (!q_min_ok) {
    return bad(
        "q_min", a.q_min,
        a.health_count == 0 ? "NaN (no health sample yet)" : fmt::format("finite and within {}", kMaxStatisticMean));
  }
  return OkStatus();
}

Status CheckNetwork(const std::string& name, const proto::NetworkState& in, const common::Mlp& net) {
  const std::vector<int> expected = Widths(net);
  const std::vector<int> got(in.layer_widths().begin(), in.layer_widths().end());
  if (got != expected) {
    return InvalidArgumentError(fmt::format("checkpoint {}.layer_widths: [{}], expected [{}]", name,
                                            fmt::join(got, ", "), fmt::join(expected, ", ")));
  }
  const int64_t n = net.num_params();
  for (auto [field, size] : {std::pair<const char*, int>{"params", in.params_size()},
                             {"target_params", in.target_params_size()},
                             {"adam_m", in.adam_m_size()},
                             {"adam_v", in.adam_v_size()}}) {
    if (size != n)
      return InvalidArgumentError(fmt::format("checkpoint {}.{}: {} values, expected {}", name, field, size, n));
  }
  // every array finite (a NaN in Adam's state would surface as a dead learner seconds later)
  for (auto [field, values] :
       {std::pair<const char*, const google::protobuf::RepeatedField<float>*>{"params", &in.params()},
        {"target_params", &in.target_params()},
        {"adam_m", &in.adam_m()},
        {"adam_v", &in.adam_v()}}) {
    for (int i = 0; i < values->size(); ++i) {
      const float v = values->Get(i);
      const bool second_moment = std::string(field) == "adam_v";
      const float limit = second_moment ? kMaxCheckpointValue * kMaxCheckpointValue : kMaxCheckpointValue;
      if (!std::isfinite(v) || (second_moment && v < 0) || std::abs(v) > limit) {
        return InvalidArgumentError(
            fmt::format("checkpoint {}.{}[{}]: {}, expected a finite{} value of magnitude <= {}", name, field, i, v,
                        second_moment ? ", non-negative" : "", limit));
      }
    }
  }
  return OkStatus();
}

void LoadNetwork(const proto::NetworkState& in, common::Mlp* net, common::Mlp* target, common::Adam* adam) {
  net->params() = Get(in.params());
  target->params() = Get(in.target_params());
  adam->m() = Get(in.adam_m());
  adam->v() = Get(in.adam_v());
  adam->set_step_count(in.adam_steps());
}

void SaveDynamics(const DynamicsLearner& dynamics, proto::DynamicsState* out) {
  proto::NetworkState* net = out->mutable_network();
  for (int w : Widths(dynamics.network())) net->add_layer_widths(w);
  Put(dynamics.network().params(), net->mutable_params());
  Put(dynamics.optimizer().m(), net->mutable_adam_m());
  Put(dynamics.optimizer().v(), net->mutable_adam_v());
  net->set_adam_steps(dynamics.optimizer().step_count());
  const DynamicsStats& s = dynamics.stats();
  Put(s.obs_mean, out->mutable_obs_mean());
  Put(s.obs_std, out->mutable_obs_std());
  Put(s.action_mean, out->mutable_action_mean());
  Put(s.action_std, out->mutable_action_std());
  Put(s.delta_mean, out->mutable_delta_mean());
  Put(s.delta_std, out->mutable_delta_std());
  out->set_updates(dynamics.updates());
  out->set_nonfinite(dynamics.nonfinite());
}

Status CheckDynamics(const proto::Checkpoint& ckpt, const DynamicsLearner& dynamics) {
  if (!ckpt.has_dynamics()) return InvalidArgumentError("checkpoint dynamics: missing, expected a dynamics model");
  const proto::DynamicsState& in = ckpt.dynamics();
  const std::vector<int> expected = Widths(dynamics.network());
  const std::vector<int> got(in.network().layer_widths().begin(), in.network().layer_widths().end());
  if (got != expected) {
    return InvalidArgumentError(fmt::format("checkpoint dynamics.network.layer_widths: [{}], expected [{}]",
                                            fmt::join(got, ", "), fmt::join(expected, ", ")));
  }
  const int64_t n = dynamics.network().num_params();
  for (auto [field, size] : {std::pair<const char*, int>{"params", in.network().params_size()},
                             {"adam_m", in.network().adam_m_size()},
                             {"adam_v", in.network().adam_v_size()}}) {
    if (size != n) {
      return InvalidArgumentError(
          fmt::format("checkpoint dynamics.network.{}: {} values, expected {}", field, size, n));
    }
  }
  const int o = dynamics.network().shape().output_dim;
  const int a = dynamics.network().shape().input_dim - o;
  for (auto [field, size, want] : {std::tuple<const char*, int, int>{"obs_mean", in.obs_mean_size(), o},
                                   {"obs_std", in.obs_std_size(), o},
                                   {"action_mean", in.action_mean_size(), a},
                                   {"action_std", in.action_std_size(), a},
                                   {"delta_mean", in.delta_mean_size(), o},
                                   {"delta_std", in.delta_std_size(), o}}) {
    if (size != want)
      return InvalidArgumentError(fmt::format("checkpoint dynamics.{}: {} values, expected {}", field, size, want));
  }
  for (auto [field, values, positive] :
       {std::tuple<const char*, const google::protobuf::RepeatedField<float>*, bool>{"obs_mean", &in.obs_mean(), false},
        {"obs_std", &in.obs_std(), true},
        {"action_mean", &in.action_mean(), false},
        {"action_std", &in.action_std(), true},
        {"delta_mean", &in.delta_mean(), false},
        {"delta_std", &in.delta_std(), true}}) {
    for (int i = 0; i < values->size(); ++i) {
      const float v = values->Get(i);
      if (!std::isfinite(v) || (positive && v <= 0)) {
        return InvalidArgumentError(fmt::format("checkpoint dynamics.{}[{}]: {}, expected a finite{} value", field, i,
                                                v, positive ? " positive" : ""));
      }
    }
  }
  return OkStatus();
}

void SaveInputNormalization(const InputNormalization& n, proto::InputNormalizationState* out) {
  Put(n.obs_mean, out->mutable_obs_mean());
  Put(n.obs_scale, out->mutable_obs_scale());
  Put(n.action_mean, out->mutable_action_mean());
  Put(n.action_scale, out->mutable_action_scale());
  Put(n.goal_mean, out->mutable_goal_mean());
  Put(n.goal_scale, out->mutable_goal_scale());
}

InputNormalization LoadInputNormalization(const proto::InputNormalizationState& in) {
  InputNormalization n;
  n.obs_mean = Get(in.obs_mean());
  n.obs_scale = Get(in.obs_scale());
  n.action_mean = Get(in.action_mean());
  n.action_scale = Get(in.action_scale());
  n.goal_mean = Get(in.goal_mean());
  n.goal_scale = Get(in.goal_scale());
  return n;
}

void LoadDynamics(const proto::DynamicsState& in, DynamicsLearner* dynamics) {
  dynamics->mutable_network().params() = Get(in.network().params());
  dynamics->mutable_optimizer().m() = Get(in.network().adam_m());
  dynamics->mutable_optimizer().v() = Get(in.network().adam_v());
  dynamics->mutable_optimizer().set_step_count(in.network().adam_steps());
  DynamicsStats stats;
  stats.obs_mean = Get(in.obs_mean());
  stats.obs_std = Get(in.obs_std());
  stats.action_mean = Get(in.action_mean());
  stats.action_std = Get(in.action_std());
  stats.delta_mean = Get(in.delta_mean());
  stats.delta_std = Get(in.delta_std());
  dynamics->SetStats(stats);
  dynamics->set_counters(in.updates(), in.nonfinite());
}

}  // namespace

void SaveUpdateAverages(const UpdateAverages& in, proto::UpdateAveragesState* out) {
  const google::protobuf::Reflection& r = *out->GetReflection();
  for (const AverageSum& s : kAverageSums) r.SetDouble(out, &AverageField(s.field), in.*s.sum);
  for (const auto& [field, count] : kAverageCounts) r.SetInt64(out, &AverageField(field), in.*count);
  out->set_q_min(in.q_min);
}

UpdateAverages LoadUpdateAverages(const proto::UpdateAveragesState& in) {
  const google::protobuf::Reflection& r = *in.GetReflection();
  UpdateAverages out;
  for (const AverageSum& s : kAverageSums) out.*s.sum = r.GetDouble(in, &AverageField(s.field));
  for (const auto& [field, count] : kAverageCounts) out.*count = r.GetInt64(in, &AverageField(field));
  out.q_min = in.q_min();
  return out;
}

Status WriteCheckpoint(const std::string& path, const TdmLearner& learner, const CheckpointExtras& extras,
                       const DynamicsLearner* dynamics) {
  proto::Checkpoint ckpt;
  ckpt.set_format_version(learner.has_input_normalization() ? kCheckpointFormatVersionNormalized
                                                            : kCheckpointFormatVersion);
  ckpt.set_task(learner.spec().name);
  ckpt.set_config_text(extras.config_text);
  ckpt.set_model_fingerprint(learner.spec().model_fingerprint);
  SaveNetwork(learner.trained_policy(), learner.target_policy(), learner.policy_optimizer(), ckpt.mutable_policy());
  SaveNetwork(learner.trained_critic(), learner.target_critic(), learner.critic_optimizer(), ckpt.mutable_critic());
  if (learner.trained_critic2() != nullptr) {
    SaveNetwork(*learner.trained_critic2(), *learner.target_critic2(), *learner.critic2_optimizer(),
                ckpt.mutable_critic2());
  }
  if (learner.has_input_normalization())
    SaveInputNormalization(learner.input_normalization(), ckpt.mutable_input_normalization());
  ckpt.set_env_steps(extras.env_steps);
  ckpt.set_updates(learner.counters().updates);
  ckpt.set_episodes(extras.episodes);
  ckpt.set_critic_nonfinite(learner.counters().critic_nonfinite);
  ckpt.set_policy_nonfinite(learner.counters().policy_nonfinite);
  ckpt.set_learner_rng_state(extras.learner_rng_state);
  ckpt.set_rollout_rng_state(extras.rollout_rng_state);
  ckpt.set_eval_rng_state(extras.eval_rng_state);
  ckpt.set_explore_planner_rng_state(extras.explore_planner_rng_state);
  ckpt.set_eval_planner_rng_state(extras.eval_planner_rng_state);
  ckpt.set_replay_inserted(extras.replay_inserted);
  ckpt.set_sim_truncations(extras.sim_truncations);
  ckpt.set_rejected_episodes(extras.rejected_episodes);
  ckpt.set_open_episode_steps(extras.open_episode_steps);
  for (double x : extras.ou_noise_state) ckpt.add_ou_noise_state(x);
  SaveUpdateAverages(extras.update_averages, ckpt.mutable_update_averages());
  if (dynamics != nullptr) {
    TDM_CHECK(dynamics->has_stats(), "WriteCheckpoint: the dynamics model has no normalisation yet");
    SaveDynamics(*dynamics, ckpt.mutable_dynamics());
  }
  ckpt.set_utime(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count());

  std::string bytes;
  if (!ckpt.SerializeToString(&bytes))
    return UnavailableError("WriteCheckpoint: serialisation for " + path + " failed");
  bytes = WithChecksum(std::move(bytes));
  const Status written = WriteFileAtomically(path, bytes.data(), bytes.size());
  if (!written.ok()) return UnavailableError("WriteCheckpoint: " + written.message());
  return OkStatus();
}

std::string WithChecksum(std::string message) {
  // the message, then "TDMC" and the crc32 of the message (little endian)
  const uint32_t crc = wire::Crc32(reinterpret_cast<const uint8_t*>(message.data()), message.size());
  message.append(kChecksumMagic, 4);
  for (int i = 0; i < 4; ++i) message.push_back(static_cast<char>((crc >> (8 * i)) & 0xff));
  return message;
}

Status ReadCheckpoint(const std::string& path, TdmLearner* learner, CheckpointExtras* extras,
                      DynamicsLearner* dynamics) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError(fmt::format("ReadCheckpoint: cannot open {}: {}", path, std::strerror(errno)));
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() >= 8 && bytes.compare(bytes.size() - 8, 4, kChecksumMagic, 4) == 0) {
    uint32_t stored = 0;
    for (int i = 0; i < 4; ++i)
      stored |= static_cast<uint32_t>(static_cast<uint8_t>(bytes[bytes.size() - 4 + i])) << (8 * i);
    bytes.resize(bytes.size() - 8);
    const uint32_t actual = wire::Crc32(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    if (actual != stored) {
      return DataLossError(
          fmt::format("ReadCheckpoint: {} fails its checksum (crc32 {:08x}, stored {:08x}): the file "
                      "is corrupted; resume from a copy or start the run again",
                      path, actual, stored));
    }
  } else {
    // every checkpoint tdm writes ends in one: a file without it was cut short, edited, or
    // made by a tdm too old to resume from, and is not read as something it may not be
    return DataLossError(
        fmt::format("ReadCheckpoint: {} has no checksum trailer (expected one at its end: the file is truncated, "
                    "edited, or from a tdm older than format {}); start the run again",
                    path, kCheckpointFormatVersion));
  }
  proto::Checkpoint ckpt;
  if (!ckpt.ParseFromString(bytes)) return DataLossError("ReadCheckpoint: " + path + " does not parse as a Checkpoint");
  const int expected_version =
      ckpt.has_input_normalization() ? kCheckpointFormatVersionNormalized : kCheckpointFormatVersion;
  if (ckpt.format_version() != expected_version) {
    return InvalidArgumentError(fmt::format("checkpoint format_version: {}, expected {} (input_normalization {})",
                                            ckpt.format_version(), expected_version,
                                            ckpt.has_input_normalization() ? "present" : "absent"));
  }
  if (ckpt.task() != learner->spec().name) {
    return InvalidArgumentError(
        fmt::format("checkpoint task: \"{}\", expected \"{}\"", ckpt.task(), learner->spec().name));
  }
  // validate everything before changing anything
  TDM_RETURN_IF_ERROR(CheckCounters(ckpt, learner->config(), learner->spec().horizon));
  TDM_RETURN_IF_ERROR(CheckOuNoiseState(ckpt, learner->spec().action_dim));
  TDM_RETURN_IF_ERROR(CheckUpdateAverages(ckpt, learner->config()));
  TDM_RETURN_IF_ERROR(CheckNetwork("policy", ckpt.policy(), learner->trained_policy()));
  TDM_RETURN_IF_ERROR(CheckNetwork("critic", ckpt.critic(), learner->trained_critic()));
  const bool twin = learner->trained_critic2() != nullptr;
  if (ckpt.has_critic2() != twin) {
    return InvalidArgumentError(
        fmt::format("checkpoint critic2: {}, expected {} (optim.twin_critics is {} in the "
                    "learner's config)",
                    ckpt.has_critic2() ? "present" : "absent", twin ? "one" : "none", twin ? "true" : "false"));
  }
  if (twin) TDM_RETURN_IF_ERROR(CheckNetwork("critic2", ckpt.critic2(), *learner->trained_critic2()));
  if (dynamics != nullptr) TDM_RETURN_IF_ERROR(CheckDynamics(ckpt, *dynamics));
  InputNormalization normalization;
  if (ckpt.has_input_normalization()) {
    normalization = LoadInputNormalization(ckpt.input_normalization());
    const Status usable = CheckInputNormalization(normalization, learner->spec());
    if (!usable.ok()) return InvalidArgumentError("checkpoint " + usable.message());
  }
  const bool expected = learner->has_input_normalization() || learner->config().optim.input_normalization_episodes > 0;
  if (ckpt.has_input_normalization() != expected) {
    return InvalidArgumentError(
        expected ? "checkpoint input_normalization: absent, expected one (the learner normalises its inputs; the "
                   "file's networks take raw inputs)"
                 : "checkpoint input_normalization: present, expected none (optim.input_normalization_episodes is 0 "
                   "in the learner's config)");
  }
  LoadNetwork(ckpt.policy(), &learner->mutable_policy(), &learner->mutable_target_policy(),
              &learner->policy_optimizer());
  LoadNetwork(ckpt.critic(), &learner->mutable_critic(), &learner->mutable_target_critic(),
              &learner->critic_optimizer());
  if (twin) {
    LoadNetwork(ckpt.critic2(), learner->mutable_critic2(), learner->mutable_target_critic2(),
                learner->mutable_critic2_optimizer());
  }
  learner->set_counters(LearnerCounters{ckpt.updates(), ckpt.critic_nonfinite(), ckpt.policy_nonfinite()});
  if (ckpt.has_input_normalization()) {
    const Status set = learner->SetInputNormalization(normalization);  // checked above: cannot fail
    TDM_CHECK(set.ok(), "ReadCheckpoint: {}", set.message());
  }
  if (dynamics != nullptr) LoadDynamics(ckpt.dynamics(), dynamics);
  extras->config_text = ckpt.config_text();
  extras->model_fingerprint = ckpt.model_fingerprint();
  extras->env_steps = ckpt.env_steps();
  extras->episodes = ckpt.episodes();
  extras->learner_rng_state = ckpt.learner_rng_state();
  extras->rollout_rng_state = ckpt.rollout_rng_state();
  extras->eval_rng_state = ckpt.eval_rng_state();
  extras->explore_planner_rng_state = ckpt.explore_planner_rng_state();
  extras->eval_planner_rng_state = ckpt.eval_planner_rng_state();
  extras->replay_inserted = ckpt.replay_inserted();
  extras->sim_truncations = ckpt.sim_truncations();
  extras->rejected_episodes = ckpt.rejected_episodes();
  extras->open_episode_steps = ckpt.open_episode_steps();
  extras->ou_noise_state.assign(ckpt.ou_noise_state().begin(), ckpt.ou_noise_state().end());
  extras->update_averages = ckpt.has_update_averages() ? LoadUpdateAverages(ckpt.update_averages()) : UpdateAverages{};
  return OkStatus();
}

Status CheckResumeModel(const std::string& checkpoint_path, const std::string& checkpoint_fingerprint,
                        const common::EnvSpec& spec) {
  if (checkpoint_fingerprint.empty() || spec.model_fingerprint.empty()) {
    common::Logger("checkpoint")
        ->warn(
            "{} or the task {} holds no model fingerprint (a checkpoint written before they were kept); the "
            "task's model is not checked against the run's",
            checkpoint_path, spec.name);
    return OkStatus();
  }
  if (checkpoint_fingerprint == spec.model_fingerprint) return OkStatus();
  return InvalidArgumentError(fmt::format(
      "checkpoint model_fingerprint: \"{}\", expected \"{}\" (task {}): the task's model changed since this run "
      "started; continue it with the build that started it, or start a new run",
      checkpoint_fingerprint, spec.model_fingerprint, spec.name));
}

Status CheckResumeConfig(const std::string& checkpoint_config_text, const common::ExperimentConfig& config) {
  Result<common::ExperimentConfig> before =
      common::ParseConfigText(checkpoint_config_text, {}, {}, "checkpoint config");
  if (!before.ok()) return InvalidArgumentError("--resume: the checkpoint's config: " + before.status().message());
  // what may change between the legs of a run: its budget, its speed, and where its folder lives (a run folder
  // may be moved or linked from elsewhere; the folder itself must be the run's)
  before->run.env_steps = config.run.env_steps;
  before->run.output_dir = config.run.output_dir;
  before->run.threads = config.run.threads;
  before->run.progress_every_s = config.run.progress_every_s;
  if (common::SameConfig(*before, config)) return OkStatus();
  std::istringstream a(common::ToText(*before)), b(common::ToText(config));
  std::string la, lb;
  for (int line = 1;; ++line) {
    const bool more_a = static_cast<bool>(std::getline(a, la)), more_b = static_cast<bool>(std::getline(b, lb));
    if (!more_a && !more_b) break;
    if (la != lb || more_a != more_b) {
      return InvalidArgumentError(fmt::format(
          "--resume: the config differs from the checkpoint's at line {} of the resolved config: '{}' (expected '{}'); "
          "only run.env_steps, run.threads, run.progress_every_s and run.output_dir may change",
          line, more_b ? lb : "<end>", more_a ? la : "<end>"));
    }
  }
  return InvalidArgumentError("--resume: the config differs from the checkpoint's");
}

Status CheckResumeReplay(const std::string& snapshot_path, int64_t restored_inserted, int64_t checkpoint_inserted) {
  if (checkpoint_inserted <= 0 || restored_inserted == checkpoint_inserted) return OkStatus();
  if (restored_inserted < 0) {
    return DataLossError(
        fmt::format("--resume: the checkpoint was written with a replay snapshot of {} inserted "
                    "transitions, but {} is missing",
                    checkpoint_inserted, snapshot_path));
  }
  return DataLossError(fmt::format("--resume: {} holds {} inserted transitions, expected {} (the checkpoint's)",
                                   snapshot_path, restored_inserted, checkpoint_inserted));
}

std::string ReplaySnapshotPath(const std::string& run_dir, int64_t inserted) {
  return fmt::format("{}/replay.{}.snapshot", run_dir, inserted);
}

std::string ResumeSnapshotPath(const std::string& run_dir, int64_t inserted) {
  const std::string numbered = ReplaySnapshotPath(run_dir, inserted);
  std::error_code error;
  if (inserted > 0 && std::filesystem::exists(numbered, error)) return numbered;
  return run_dir + "/replay.snapshot";
}

bool IsReplaySnapshotName(const std::string& name) {
  return name == "replay.snapshot" ||
         (name.size() > 16 && name.rfind("replay.", 0) == 0 && name.compare(name.size() - 9, 9, ".snapshot") == 0);
}

int RemoveStaleSnapshots(const std::string& run_dir, const std::string& keep) {
  namespace fs = std::filesystem;
  std::error_code error;
  std::vector<fs::path> stale;
  for (const auto& entry : fs::directory_iterator(run_dir, error)) {
    const std::string name = entry.path().filename().string();
    if (IsReplaySnapshotName(name) && entry.path().filename() != fs::path(keep).filename()) {
      stale.push_back(entry.path());
    }
  }
  int failed = 0;
  if (error) {
    ++failed;
    common::Logger("checkpoint")->warn("could not list {} for stale replay snapshots: {}", run_dir, error.message());
  }
  for (const fs::path& path : stale) {
    std::error_code removed;
    if (!fs::remove(path, removed) || removed) {
      ++failed;
      common::Logger("checkpoint")
          ->warn("could not remove the stale replay snapshot {}: {}", path.string(),
                 removed ? removed.message() : "not removed");
    }
  }
  return failed;
}

}  // namespace tdm::learner
