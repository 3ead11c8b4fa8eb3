// Loads a trained run folder and acts with its policy: one action for a state of your own,
// then whole episodes of the run's task.
//   act RUN_DIR [EPISODES]
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <tdm/run_reader.h>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: act RUN_DIR [EPISODES]\n");
    return 2;
  }
  std::string error;
  auto policy = tdm::run::TrainedPolicy::Load(argv[1], &error);
  if (!policy) {
    std::fprintf(stderr, "act: %s\n", error.c_str());
    return 1;
  }
  std::printf("%s run of %s: observation %d, goal %d, action %d, horizon %d, trained on %lld env steps\n",
              policy->algorithm().c_str(), policy->task().c_str(), policy->observation_dim(), policy->goal_dim(),
              policy->action_dim(), policy->horizon(), static_cast<long long>(policy->env_steps()));
  // a = pi(s, g, tau) for a state and goal of your own (here: all zeros, goal at 0.1)
  const std::vector<float> observation(policy->observation_dim(), 0.0f), goal(policy->goal_dim(), 0.1f);
  const std::vector<float> action = policy->Act(observation, goal, policy->tau_max(), &error);
  if (action.empty()) {
    std::fprintf(stderr, "act: %s\n", error.c_str());
    return 1;
  }
  std::printf("action:");
  for (float a : action) std::printf(" %.3f", a);
  std::printf("\n");
  const int episodes = argc > 2 ? std::atoi(argv[2]) : 3;
  double sum = 0;
  for (int e = 0; e < episodes; ++e) {
    const double distance = policy->RunEpisode(/*seed=*/100 + e, &error);
    if (distance < 0) {
      std::fprintf(stderr, "act: %s\n", error.c_str());
      return 1;
    }
    std::printf("episode %d: final distance %.4f\n", e, distance);
    sum += distance;
  }
  std::printf("mean final distance %.4f over %d episodes\n", episodes > 0 ? sum / episodes : 0.0, episodes);
  return 0;
}
