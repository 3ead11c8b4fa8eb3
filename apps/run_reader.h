#pragma once
// <tdm/run_reader.h>: a trained run, loaded and acting, for C++ programs outside tdm. Installed
// with the tdm-dev package (libtdm_run.so in tdm): find_package(tdm) and link tdm::tdm_run.
// The interface is plain C++ (std::vector, std::string): no Eigen or tdm internals cross it.
//
//   std::string error;
//   std::unique_ptr<tdm::run::TrainedPolicy> policy = tdm::run::TrainedPolicy::Load("runs/point2d", &error);
//   if (!policy) { std::cerr << error << "\n"; return 1; }
//   std::vector<float> action = policy->Act(observation, goal, /*tau=*/policy->tau_max());
//   double distance = policy->RunEpisode(/*seed=*/1);   // an episode of the run's own task
//
// Loading checks the run folder as every tdm tool does (config.pbtxt parsed and validated,
// checkpoint.pb's checksum and values). Threading: one thread per TrainedPolicy.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace tdm::run {

class TrainedPolicy {
 public:
  // The run folder `dir` (config.pbtxt + checkpoint.pb, as tdm-train, tdm-run and tdm-learner
  // write it). nullptr with `error` set when it cannot be loaded, or when the run acts through
  // a planner only (a model-based run: use tdm-eval --modes model_based).
  static std::unique_ptr<TrainedPolicy> Load(const std::string& dir, std::string* error);
  virtual ~TrainedPolicy() = default;

  virtual const std::string& task() const = 0;       // e.g. "point2d"
  virtual const std::string& algorithm() const = 0;  // "TDM", "DDPG", "HER", "DDPG_SPARSE"
  virtual int observation_dim() const = 0;
  virtual int goal_dim() const = 0;
  virtual int action_dim() const = 0;
  virtual int horizon() const = 0;        // env steps per episode
  virtual int tau_max() const = 0;        // the tau an episode starts from (0 for the baselines)
  virtual int64_t env_steps() const = 0;  // what the run had trained on

  // a = pi(s, g, tau), in [-1, 1]^action_dim (the task maps it onto its actuators). Sizes are
  // checked: an empty vector, and `error` set, when they do not match.
  virtual std::vector<float> Act(const std::vector<float>& observation, const std::vector<float>& goal, int tau,
                                 std::string* error = nullptr) = 0;

  // One noise-free episode of the run's own task (MuJoCo) from `seed`'s start state and goal,
  // tau counting down from tau_max and wrapping, as tdm's evaluation runs: the task metric's
  // final distance to the goal, or -1 with `error` set.
  virtual double RunEpisode(uint64_t seed, std::string* error = nullptr) = 0;
};

}  // namespace tdm::run
