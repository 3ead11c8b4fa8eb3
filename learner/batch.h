#pragma once
// Batch: one relabelled minibatch, one column per sample (the layout the networks take).

#include <Eigen/Core>

namespace tdm::learner {

struct Batch {
  Eigen::MatrixXf observation;         // (obs_dim x B) s
  Eigen::MatrixXf action;              // (action_dim x B) a
  Eigen::MatrixXf next_observation;    // (obs_dim x B) s'
  Eigen::MatrixXf goal;                // (goal_dim x B) g, rollout goal or relabelled
  Eigen::MatrixXf next_achieved_goal;  // (goal_dim x B) G(s')
  Eigen::VectorXf tau;                 // (B) steps left, integers stored as float
  Eigen::VectorXf terminated;          // (B) 1 if s' is a true env terminal, else 0

  int size() const { return static_cast<int>(observation.cols()); }
  void Resize(int obs_dim, int action_dim, int goal_dim, int batch) {
    observation.resize(obs_dim, batch);
    action.resize(action_dim, batch);
    next_observation.resize(obs_dim, batch);
    goal.resize(goal_dim, batch);
    next_achieved_goal.resize(goal_dim, batch);
    tau.resize(batch);
    terminated.resize(batch);
  }
};

}  // namespace tdm::learner
