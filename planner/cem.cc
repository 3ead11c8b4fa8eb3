#include "planner/cem.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>

namespace tdm::planner {

Status ValidateCemOptions(const CemOptions& o) {
  if (o.initial_population < 1) {
    return InvalidArgumentError(fmt::format("cem.initial_population is {}, expected >= 1", o.initial_population));
  }
  if (o.iterations < 0) return InvalidArgumentError(fmt::format("cem.iterations is {}, expected >= 0", o.iterations));
  if (o.iterations > 0 && o.population < 2) {
    return InvalidArgumentError(fmt::format("cem.population is {}, expected >= 2", o.population));
  }
  if (!(o.elite_fraction > 0 && o.elite_fraction <= 1)) {
    return InvalidArgumentError(fmt::format("cem.elite_fraction is {}, expected in (0, 1]", o.elite_fraction));
  }
  if (!(o.smoothing >= 0 && o.smoothing < 1)) {
    return InvalidArgumentError(fmt::format("cem.smoothing is {}, expected in [0, 1)", o.smoothing));
  }
  if (!(o.min_std_fraction >= 0 && o.min_std_fraction < 1)) {
    return InvalidArgumentError(fmt::format("cem.min_std_fraction is {}, expected in [0, 1)", o.min_std_fraction));
  }
  return OkStatus();
}

namespace {

// Indices of the `count` highest finite scores, best first.
std::vector<int> TopIndices(const Eigen::VectorXf& scores, int count) {
  std::vector<int> order;
  order.reserve(scores.size());
  for (int i = 0; i < scores.size(); ++i) {
    if (std::isfinite(scores[i])) order.push_back(i);
  }
  count = std::min<int>(count, static_cast<int>(order.size()));
  std::partial_sort(order.begin(), order.begin() + count, order.end(),
                    [&](int a, int b) { return scores[a] > scores[b] || (scores[a] == scores[b] && a < b); });
  order.resize(count);
  return order;
}

}  // namespace

CemResult CemMaximize(const Eigen::VectorXf& low, const Eigen::VectorXf& high, const CemOptions& options,
                      SampleRng& rng, const BatchObjective& objective, CemWorkspace* workspace,
                      const Eigen::MatrixXf* seeds) {
  const int dims = static_cast<int>(low.size());
  CemResult result;
  result.best = Eigen::VectorXf::Zero(dims);
  result.best_score = -std::numeric_limits<float>::infinity();
  const Eigen::VectorXf width = high - low;

  CemWorkspace local;
  CemWorkspace& buffers = workspace ? *workspace : local;
  Eigen::MatrixXf& points = buffers.points;
  Eigen::VectorXf& scores = buffers.scores;
  Eigen::VectorXf mean = 0.5f * (low + high);
  Eigen::VectorXf stddev = 0.5f * width;
  const int rounds = dims == 0 ? 1 : 1 + options.iterations;
  for (int round = 0; round < rounds; ++round) {
    const int n = dims == 0 ? 1 : (round == 0 ? options.initial_population : options.population);
    points.resize(dims, n);
    if (round == 0) {
      for (int c = 0; c < n; ++c) {
        for (int d = 0; d < dims; ++d) points(d, c) = rng.Uniform(low[d], high[d]);
      }
      if (seeds != nullptr && seeds->rows() == dims) {
        const int s = std::min<int>(n, static_cast<int>(seeds->cols()));
        points.leftCols(s) = seeds->leftCols(s).cwiseMax(low.replicate(1, s)).cwiseMin(high.replicate(1, s));
      }
    } else {
      // column 0 re-evaluates the best point so far (elitism, once there is one); the rest come
      // from the Gaussian
      const bool elite = std::isfinite(result.best_score);
      if (elite) points.col(0) = result.best;
      for (int c = elite ? 1 : 0; c < n; ++c) {
        for (int d = 0; d < dims; ++d) {
          points(d, c) = std::clamp(mean[d] + stddev[d] * rng.Normal(), low[d], high[d]);
        }
      }
    }
    scores.setConstant(n, -std::numeric_limits<float>::infinity());
    const bool finished = objective(points, &scores);
    result.evaluated += n;
    result.rounds_done = round + 1;
    for (int c = 0; c < n; ++c) {
      if (scores[c] > result.best_score) {  // NaN never wins
        result.best_score = scores[c];
        result.best = points.col(c);
        result.best_index = c;
        result.best_round = round;
      }
    }
    result.best_score_after_round.push_back(result.best_score);
    if (!finished) {
      result.stopped_early = true;
      break;
    }
    if (round + 1 == rounds) break;

    // refit the sampling Gaussian to this round's elites
    const int elites_wanted = std::max(2, static_cast<int>(std::ceil(options.elite_fraction * n)));
    const std::vector<int> elites = TopIndices(scores, elites_wanted);
    if (elites.size() < 2) continue;  // nothing to fit: sample the same Gaussian again
    Eigen::VectorXf elite_mean = Eigen::VectorXf::Zero(dims);
    for (int e : elites) elite_mean += points.col(e);
    elite_mean /= static_cast<float>(elites.size());
    Eigen::VectorXf elite_var = Eigen::VectorXf::Zero(dims);
    for (int e : elites) elite_var += (points.col(e) - elite_mean).cwiseAbs2();
    elite_var /= static_cast<float>(elites.size());
    const float keep = static_cast<float>(options.smoothing);
    mean = keep * mean + (1.0f - keep) * elite_mean;
    stddev = keep * stddev + (1.0f - keep) * elite_var.cwiseSqrt();
    stddev = stddev.cwiseMax(static_cast<float>(options.min_std_fraction) * width);
  }
  return result;
}

}  // namespace tdm::planner
