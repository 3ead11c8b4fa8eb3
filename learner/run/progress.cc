#include "learner/run/progress.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string_view>

#include <fmt/format.h>

#include "learner/run/atomic_file.h"

namespace tdm::learner {

namespace {
// the columns before the learner's health: progress.csv files written before it have only these
constexpr const char* kBaseHeader =
    "env_steps,updates,episodes,eval_final_distance_mean,eval_final_distance_std,critic_loss,policy_loss,q_mean,"
    "updates_per_s,env_steps_per_s,wall_s,replay_size,nonfinite_updates,sim_truncations,rejected_episodes";
constexpr int kBaseColumns = 15;
// the columns after those, one each: the name in the header and the row's field. Files of each
// generation hold a prefix of this list: kGenerations counts its columns (the 15 above, the
// learner's health, then the distance over the evaluation episodes' second halves)
struct TrailingColumn {
  const char* name;
  double EvalRow::*field;
};
constexpr TrailingColumn kTrailingColumns[] = {
    {"q_min", &EvalRow::q_min},
    {"target_mean", &EvalRow::target_mean},
    {"critic_grad_norm", &EvalRow::critic_grad_norm},
    {"policy_grad_norm", &EvalRow::policy_grad_norm},
    {"pre_tanh_saturated", &EvalRow::pre_tanh_saturated},
    {"actions_at_bound", &EvalRow::actions_at_bound},
    {"replay_age_mean", &EvalRow::replay_age_mean},
    {"rollout_goal_share", &EvalRow::rollout_goal_share},
    {"tau_mean", &EvalRow::tau_mean},
    {"eval_late_distance_mean", &EvalRow::late_distance_mean},
};
constexpr int kColumns = kBaseColumns + static_cast<int>(std::size(kTrailingColumns));
// the second generation ends with the learner's health, at tau_mean
constexpr int kHealthColumns = 9;
static_assert(std::string_view(kTrailingColumns[kHealthColumns - 1].name) == "tau_mean",
              "kHealthColumns must end the second generation's columns at tau_mean");
constexpr int kGenerations[] = {kBaseColumns, kBaseColumns + kHealthColumns, kColumns};
// the header of a file with the first `columns` columns
std::string HeaderOf(int columns) {
  std::string header = kBaseHeader;
  for (int i = 0; i < columns - kBaseColumns; ++i) header += std::string(",") + kTrailingColumns[i].name;
  return header;
}
const std::string kHeader = HeaderOf(kColumns);
}  // namespace

void UpdateAverages::AddHealth(const UpdateStats& stats, const Batch& batch,
                               const std::vector<GoalProvenance>& provenance, int64_t inserted) {
  q_min = health_count == 0 ? stats.q_min : std::min(q_min, stats.q_min);
  target_sum += stats.target_mean;
  critic_grad_sum += stats.critic_grad_norm;
  policy_grad_sum += stats.policy_grad_norm;
  saturated_sum += stats.pre_tanh_saturated;
  at_bound_sum += (batch.action.array().abs() >= 0.999f).cast<double>().mean();
  double age = 0, rollout = 0;
  for (const GoalProvenance& p : provenance) {
    age += static_cast<double>(inserted - 1 - p.transition);
    rollout += p.goal_source < 0 ? 1.0 : 0.0;
  }
  const double n = std::max<size_t>(1, provenance.size());
  age_sum += age / n;
  rollout_sum += rollout / n;
  tau_sum += batch.tau.size() > 0 ? static_cast<double>(batch.tau.mean()) : 0.0;
  ++health_count;
}

void UpdateAverages::MoveInto(EvalRow* row) {
  if (count > 0) {
    row->critic_loss = critic_loss();
    row->policy_loss = policy_loss();
    row->q_mean = q_sum / count;
  }
  if (health_count > 0) {
    const double n = static_cast<double>(health_count);
    row->q_min = q_min;
    row->target_mean = target_sum / n;
    row->critic_grad_norm = critic_grad_sum / n;
    row->policy_grad_norm = policy_grad_sum / n;
    row->pre_tanh_saturated = saturated_sum / n;
    row->actions_at_bound = at_bound_sum / n;
    row->replay_age_mean = age_sum / n;
    row->rollout_goal_share = rollout_sum / n;
    row->tau_mean = tau_sum / n;
  }
  *this = UpdateAverages{};
}

Status StartProgressCsv(const std::string& path) {
  std::ofstream csv(path, std::ios::trunc);
  csv << kHeader << '\n';
  if (!csv) return UnavailableError("cannot write " + path);
  return OkStatus();
}

namespace {

std::string RowText(const EvalRow& r) {
  std::string line = fmt::format("{},{},{},{:.6f},{:.6f},{:.6g},{:.6g},{:.6g},{:.1f},{:.1f},{:.1f},{},{},{},{}",
                                 r.env_steps, r.updates, r.episodes, r.final_distance_mean, r.final_distance_std,
                                 r.critic_loss, r.policy_loss, r.q_mean, r.updates_per_s, r.env_steps_per_s, r.wall_s,
                                 r.replay_size, r.nonfinite_updates, r.sim_truncations, r.rejected_episodes);
  for (const TrailingColumn& c : kTrailingColumns) line += fmt::format(",{:.6g}", r.*c.field);
  return line + '\n';
}

}  // namespace

Status AppendProgressCsv(const std::string& path, const EvalRow& r) {
  std::ofstream csv(path, std::ios::app);
  csv << RowText(r);
  if (!csv) return UnavailableError("cannot append to " + path);
  return OkStatus();
}

Status WriteProgressCsv(const std::string& path, const std::vector<EvalRow>& rows) {
  std::string text = std::string(kHeader) + '\n';
  for (const EvalRow& r : rows) text += RowText(r);
  return WriteFileAtomically(path, text.data(), text.size());
}

Result<std::vector<EvalRow>> ReadProgressCsv(const std::string& path) {
  std::ifstream csv(path);
  if (!csv) return NotFoundError("no progress file " + path);
  std::string line;
  int columns = 0;  // an older file has fewer: its rows keep NaN in the columns it lacks
  if (std::getline(csv, line)) {
    for (int generation : kGenerations) columns = line == HeaderOf(generation) ? generation : columns;
  }
  if (columns == 0) {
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
    if (static_cast<int>(v.size()) != columns) {
      return DataLossError(fmt::format("{} line {}: {} fields, expected {}", path, number, v.size(), columns));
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
    for (int i = kBaseColumns; i < columns; ++i) r.*kTrailingColumns[i - kBaseColumns].field = v[i];
    rows.push_back(r);
  }
  return rows;
}

}  // namespace tdm::learner
