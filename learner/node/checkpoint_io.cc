#include "learner/node/checkpoint_io.h"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "common/proto/checkpoint.pb.h"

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
    if (size != n) return InvalidArgumentError(fmt::format("checkpoint {}.{}: {} values, expected {}", name, field, size, n));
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

}  // namespace

Status WriteCheckpoint(const std::string& path, const TdmLearner& learner, const CheckpointExtras& extras) {
  proto::Checkpoint ckpt;
  ckpt.set_format_version(kCheckpointFormatVersion);
  ckpt.set_task(learner.spec().name);
  ckpt.set_config_text(extras.config_text);
  SaveNetwork(learner.policy(), learner.target_policy(), learner.policy_optimizer(), ckpt.mutable_policy());
  SaveNetwork(learner.critic(), learner.target_critic(), learner.critic_optimizer(), ckpt.mutable_critic());
  ckpt.set_env_steps(extras.env_steps);
  ckpt.set_updates(learner.counters().updates);
  ckpt.set_episodes(extras.episodes);
  ckpt.set_critic_nonfinite(learner.counters().critic_nonfinite);
  ckpt.set_policy_nonfinite(learner.counters().policy_nonfinite);
  ckpt.set_learner_rng_state(extras.learner_rng_state);
  ckpt.set_rollout_rng_state(extras.rollout_rng_state);
  ckpt.set_eval_rng_state(extras.eval_rng_state);
  ckpt.set_replay_inserted(extras.replay_inserted);
  ckpt.set_sim_truncations(extras.sim_truncations);
  ckpt.set_rejected_episodes(extras.rejected_episodes);
  ckpt.set_open_episode_steps(extras.open_episode_steps);
  ckpt.set_utime(std::chrono::duration_cast<std::chrono::microseconds>(
                     std::chrono::system_clock::now().time_since_epoch()).count());

  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return UnavailableError(fmt::format("WriteCheckpoint: cannot open {}: {}", tmp, std::strerror(errno)));
    if (!ckpt.SerializeToOstream(&out)) return UnavailableError("WriteCheckpoint: serialisation to " + tmp + " failed");
    out.flush();
    if (!out) return UnavailableError(fmt::format("WriteCheckpoint: write to {} failed: {}", tmp, std::strerror(errno)));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    return UnavailableError(fmt::format("WriteCheckpoint: rename {} -> {}: {}", tmp, path, std::strerror(errno)));
  }
  return OkStatus();
}

Status ReadCheckpoint(const std::string& path, TdmLearner* learner, CheckpointExtras* extras) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError(fmt::format("ReadCheckpoint: cannot open {}: {}", path, std::strerror(errno)));
  proto::Checkpoint ckpt;
  if (!ckpt.ParseFromIstream(&in)) return DataLossError("ReadCheckpoint: " + path + " does not parse as a Checkpoint");
  if (ckpt.format_version() != kCheckpointFormatVersion) {
    return InvalidArgumentError(fmt::format("checkpoint format_version: {}, expected {}", ckpt.format_version(),
                                            kCheckpointFormatVersion));
  }
  if (ckpt.task() != learner->spec().name) {
    return InvalidArgumentError(fmt::format("checkpoint task: \"{}\", expected \"{}\"", ckpt.task(), learner->spec().name));
  }
  // validate everything before changing anything
  TDM_RETURN_IF_ERROR(CheckNetwork("policy", ckpt.policy(), learner->policy()));
  TDM_RETURN_IF_ERROR(CheckNetwork("critic", ckpt.critic(), learner->critic()));
  LoadNetwork(ckpt.policy(), &learner->mutable_policy(), &learner->mutable_target_policy(),
              &learner->policy_optimizer());
  LoadNetwork(ckpt.critic(), &learner->mutable_critic(), &learner->mutable_target_critic(),
              &learner->critic_optimizer());
  learner->set_counters(LearnerCounters{ckpt.updates(), ckpt.critic_nonfinite(), ckpt.policy_nonfinite()});
  extras->config_text = ckpt.config_text();
  extras->env_steps = ckpt.env_steps();
  extras->episodes = ckpt.episodes();
  extras->learner_rng_state = ckpt.learner_rng_state();
  extras->rollout_rng_state = ckpt.rollout_rng_state();
  extras->eval_rng_state = ckpt.eval_rng_state();
  extras->replay_inserted = ckpt.replay_inserted();
  extras->sim_truncations = ckpt.sim_truncations();
  extras->rejected_episodes = ckpt.rejected_episodes();
  extras->open_episode_steps = ckpt.open_episode_steps();
  return OkStatus();
}

}  // namespace tdm::learner
