#include "learner/node/progress.h"

#include <fstream>

#include <fmt/format.h>

namespace tdm::learner {

Status StartProgressCsv(const std::string& path) {
  std::ofstream csv(path, std::ios::trunc);
  csv << "env_steps,updates,episodes,eval_final_distance_mean,eval_final_distance_std,critic_loss,policy_loss,q_mean,"
         "updates_per_s,env_steps_per_s,wall_s,replay_size,nonfinite_updates,sim_truncations,rejected_episodes\n";
  if (!csv) return UnavailableError("cannot write " + path);
  return OkStatus();
}

Status AppendProgressCsv(const std::string& path, const EvalRow& r) {
  std::ofstream csv(path, std::ios::app);
  csv << fmt::format("{},{},{},{:.6f},{:.6f},{:.6g},{:.6g},{:.6g},{:.1f},{:.1f},{:.1f},{},{},{},{}\n", r.env_steps,
                     r.updates, r.episodes, r.final_distance_mean, r.final_distance_std, r.critic_loss, r.policy_loss,
                     r.q_mean, r.updates_per_s, r.env_steps_per_s, r.wall_s, r.replay_size, r.nonfinite_updates,
                     r.sim_truncations, r.rejected_episodes);
  if (!csv) return UnavailableError("cannot append to " + path);
  return OkStatus();
}

}  // namespace tdm::learner
