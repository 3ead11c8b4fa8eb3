#include "learner/node/progress.h"

#include <cstdlib>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

namespace tdm::learner {

namespace {
constexpr const char* kHeader =
    "env_steps,updates,episodes,eval_final_distance_mean,eval_final_distance_std,critic_loss,policy_loss,q_mean,"
    "updates_per_s,env_steps_per_s,wall_s,replay_size,nonfinite_updates,sim_truncations,rejected_episodes";
constexpr int kColumns = 15;
}  // namespace

Status StartProgressCsv(const std::string& path) {
  std::ofstream csv(path, std::ios::trunc);
  csv << kHeader << '\n';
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

Result<std::vector<EvalRow>> ReadProgressCsv(const std::string& path) {
  std::ifstream csv(path);
  if (!csv) return NotFoundError("no progress file " + path);
  std::string line;
  if (!std::getline(csv, line) || line != kHeader) {
    return DataLossError(fmt::format("{} line 1: not a progress header (expected '{}')", path, kHeader));
  }
  std::vector<EvalRow> rows;
  for (int number = 2; std::getline(csv, line); ++number) {
    if (line.empty()) continue;
    std::vector<double> v;
    std::stringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) {
      char* end = nullptr;
      v.push_back(std::strtod(field.c_str(), &end));
      if (field.empty() || *end != '\0') {
        return DataLossError(
            fmt::format("{} line {}: field {} is '{}', expected a number", path, number, v.size(), field));
      }
    }
    if (static_cast<int>(v.size()) != kColumns) {
      return DataLossError(fmt::format("{} line {}: {} fields, expected {}", path, number, v.size(), kColumns));
    }
    EvalRow r;
    r.env_steps = static_cast<int64_t>(v[0]);
    r.updates = static_cast<int64_t>(v[1]);
    r.episodes = static_cast<int64_t>(v[2]);
    r.final_distance_mean = v[3];
    r.final_distance_std = v[4];
    r.critic_loss = v[5];
    r.policy_loss = v[6];
    r.q_mean = v[7];
    r.updates_per_s = v[8];
    r.env_steps_per_s = v[9];
    r.wall_s = v[10];
    r.replay_size = static_cast<int64_t>(v[11]);
    r.nonfinite_updates = static_cast<int64_t>(v[12]);
    r.sim_truncations = static_cast<int64_t>(v[13]);
    r.rejected_episodes = static_cast<int64_t>(v[14]);
    rows.push_back(r);
  }
  return rows;
}

}  // namespace tdm::learner
