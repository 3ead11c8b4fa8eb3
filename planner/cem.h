#pragma once
// Sampling-based maximisation over a box, the optimiser behind every sampling plan mode:
// round 0 draws `initial_population` points uniformly in the box (plain random shooting, the
// paper's eq. 8 sampler and the model-based baseline's 512 sequences); each of `iterations`
// cross-entropy rounds then fits a diagonal Gaussian to the best `elite_fraction` of the
// previous round (smoothed toward the previous Gaussian), draws `population` points from it
// (clipped to the box), and always re-evaluates the best point so far. The result is the best
// point ever evaluated, so more rounds can only improve the score.
// With iterations = 0 it is random shooting exactly.
// Pure given the rng and the objective; not thread-safe (the objective may use threads).

#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "common/status.h"
#include "planner/sample_rng.h"

namespace tdm::planner {

struct CemOptions {
  int initial_population = 10000;  // round 0 (uniform)
  int iterations = 0;              // cross-entropy rounds after round 0
  int population = 2000;           // points per cross-entropy round
  double elite_fraction = 0.1;     // of the previous round's points, at least 2
  double smoothing = 0.1;          // mean/std <- smoothing * old + (1 - smoothing) * elites'
  double min_std_fraction = 1e-3;  // std floor, as a fraction of the box width per dim
};

// Validates options (field, value, expected).
Status ValidateCemOptions(const CemOptions& options);

// Scores the columns of `points` (D x N) into `scores` (N), higher is better. Returns false
// when it had to stop early (a deadline); columns it did not evaluate must score -infinity.
using BatchObjective = std::function<bool(const Eigen::MatrixXf& points, Eigen::VectorXf* scores)>;

struct CemResult {
  Eigen::VectorXf best;                       // D
  float best_score = 0;                       // -infinity if nothing was evaluated
  int best_index = -1;                        // column of `best` in the round that found it
  int best_round = -1;                        // the round (0 = uniform) that found it
  int rounds_done = 0;                        // rounds whose objective call returned (fully or not)
  int64_t evaluated = 0;                      // points handed to the objective
  bool stopped_early = false;                 // the objective returned false
  std::vector<float> best_score_after_round;  // running best after each round
};

// Buffers CemMaximize may reuse across calls (optional).
struct CemWorkspace {
  Eigen::MatrixXf points;
  Eigen::VectorXf scores;
};

// Maximises `objective` over [low, high] (D each, low <= high). D = 0 evaluates the single
// empty point once. `seeds` (D x S, optional) replace the first S uniform points of round 0
// (clipped to the box): known good guesses, e.g. the caller's own goal.
CemResult CemMaximize(const Eigen::VectorXf& low, const Eigen::VectorXf& high, const CemOptions& options,
                      SampleRng& rng, const BatchObjective& objective, CemWorkspace* workspace = nullptr,
                      const Eigen::MatrixXf* seeds = nullptr);

}  // namespace tdm::planner
