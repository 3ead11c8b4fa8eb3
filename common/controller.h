#pragma once
// Controller: whatever turns (observation, goal, tau) into an action. The in-process TDM
// policy (eq. 9, actor::Policy), an in-process planner (planner::PlanningController) and the
// planner service seen from an actor (actor/node) all implement it, so rollouts and
// evaluation run with any of them.
// Not thread-safe unless an implementation says so: one owner thread.

#include <cstdint>

#include <Eigen/Core>

namespace tdm::common {

class Controller {
 public:
  virtual ~Controller() = default;
  // The action in [-1, 1]^action_dim for `observation` toward `goal` with `tau` steps to go
  // (tau + 1 env steps of horizon). Never fails: a controller that cannot plan falls back to
  // something it can do and counts it.
  virtual Eigen::VectorXd Act(const Eigen::VectorXd& observation, const Eigen::VectorXd& goal, int tau) = 0;
  // The weights version behind the last action (0 before any weights arrived).
  virtual int64_t version() const = 0;
};

}  // namespace tdm::common
