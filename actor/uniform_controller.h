#pragma once
// UniformController: actions drawn uniformly from [-1, 1] per dim, whatever the state: the
// model-based baseline's first episodes (its normalisation, paper appendix A) and, in a
// distributed run, an actor's action until the planner has a model to plan with.
// Not thread-safe (one Rng).

#include <cstdint>

#include <Eigen/Core>

#include "common/controller.h"
#include "common/rng.h"

namespace tdm::actor {

class UniformController final : public common::Controller {
 public:
  UniformController(int action_dim, uint64_t seed) : action_dim_(action_dim), rng_(seed) {}
  Eigen::VectorXd Act(const Eigen::VectorXd&, const Eigen::VectorXd&, int) override {
    Eigen::VectorXd a(action_dim_);
    for (int i = 0; i < action_dim_; ++i) a[i] = rng_.Uniform(-1.0, 1.0);
    return a;
  }
  int64_t version() const override { return 0; }

 private:
  int action_dim_;
  common::Rng rng_;
};

}  // namespace tdm::actor
