// What each task's physics allows, with no learner: a scripted controller that knows the model
// reaches the goal. A learning curve that stays far from these numbers points at the learner;
// one that cannot be beaten by a script points at the model (the pusher taught us this: on our
// first gripper the same two-stage script below ended at a mean 1.16, and no learner beat 0.8).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Core>

#include "actor/mujoco/tasks.h"

namespace tdm::actor {
namespace {

std::unique_ptr<MujocoEnv> Make(const std::string& name) {
  Result<std::unique_ptr<MujocoEnv>> env = MakeTask(name);
  EXPECT_TRUE(env.ok()) << env.status().ToString();
  return env.ok() ? std::move(env).value() : nullptr;
}

constexpr double kPi = 3.14159265358979323846;

double WrapAngle(double a) { return std::remainder(a, 2 * kPi); }

// ------------------------------------------------------------------ pusher2d

// A two-stage pusher controller in the task's own terms. Stage 1 (hand site farther than the
// stage threshold from the puck) brings the gripper behind the puck, mouth facing the goal,
// then into contact; stage 2 drives the hand site (the seated puck's centre) to the goal. Both
// are Jacobian-transpose pose control of the hand site's xy and the gripper's heading, the
// torques clipped to the motors' +-3 N m.
class ScriptedPusher {
 public:
  explicit ScriptedPusher(const MujocoEnv& env) : m_(env.model()) {
    hand_ = mj_name2id(m_, mjOBJ_SITE, "hand");
    gripper_ = mj_name2id(m_, mjOBJ_BODY, "distal_4");
    puck_ = mj_name2id(m_, mjOBJ_BODY, "puck");
    jacp_.resize(3 * m_->nv);
  }

  // The normalised action for the current state of `d` and the puck goal (x, y).
  Eigen::Vector3d Act(const mjData& d, const Eigen::Vector2d& goal, double threshold) {
    const Eigen::Vector2d hand(d.site_xpos[3 * hand_], d.site_xpos[3 * hand_ + 1]);
    const Eigen::Vector2d puck(d.xpos[3 * puck_], d.xpos[3 * puck_ + 1]);
    Eigen::Vector2d push = goal - puck;
    const double left = push.norm();
    push = left > 1e-6 ? Eigen::Vector2d(push / left) : Eigen::Vector2d(1, 0);
    const double heading = std::atan2(push.y(), push.x());
    Eigen::Vector2d target;
    if ((hand - puck).norm() > threshold) {
      // behind the puck first (the mouth's fingers clear it), then in
      const Eigen::Vector2d behind = puck - kBehind * push;
      const bool lined_up = (hand - behind).norm() < 0.08 && std::abs(WrapAngle(heading - Heading(d))) < 0.35;
      if (lined_up) approach_ = true;
      target = approach_ ? puck : behind;
    } else {
      target = puck + std::min(left, kLead) * push;
    }
    return Torques(d, target, heading);
  }

  void Reset() { approach_ = false; }

 private:
  static constexpr double kBehind = 0.3;  // [m] the approach point behind the puck
  static constexpr double kLead = 0.25;   // [m] how far ahead of the puck stage 2 aims
  static constexpr double kP = 60, kD = 20, kRot = 3, kRotD = 0.6, kMax = 3;

  double Heading(const mjData& d) const { return std::atan2(d.xmat[9 * gripper_ + 3], d.xmat[9 * gripper_]); }

  Eigen::Vector3d Torques(const mjData& d, const Eigen::Vector2d& target, double heading) {
    mj_jacSite(m_, &d, jacp_.data(), nullptr, hand_);
    const Eigen::Vector2d hand(d.site_xpos[3 * hand_], d.site_xpos[3 * hand_ + 1]);
    Eigen::Vector2d velocity = Eigen::Vector2d::Zero();
    double spin = 0;
    for (int j = 0; j < 3; ++j) {
      velocity.x() += jacp_[j] * d.qvel[j];
      velocity.y() += jacp_[m_->nv + j] * d.qvel[j];
      spin += d.qvel[j];
    }
    const Eigen::Vector2d force = kP * (target - hand) - kD * velocity;
    const double moment = kRot * WrapAngle(heading - Heading(d)) - kRotD * spin;
    Eigen::Vector3d action;
    for (int j = 0; j < 3; ++j) {
      const double tau = jacp_[j] * force.x() + jacp_[m_->nv + j] * force.y() + moment;
      action[j] = std::clamp(tau, -kMax, kMax) / kMax;
    }
    return action;
  }

  const mjModel* m_;
  int hand_ = -1, gripper_ = -1, puck_ = -1;
  std::vector<mjtNum> jacp_;
  bool approach_ = false;
};

// The authors' model allows a mean final puck distance of about 0.28 to such a script
// (docs/reference.md §5.5). Ours, rebuilt from its facts, must allow at most 0.35 over 200 fixed-seed
// episodes (it reaches 0.22, with stage 2 begun in 194). Our first pusher (the arm straight
// and turned -45 degrees, a funnel gripper whose centre of mass was the hand, the puck always
// between gripper and base, the mouth facing away) allowed 1.16 to this same script with its
// 0.2 m threshold, stage 2 begun in 38 of 200: the model, not the learner, capped TDM there.
TEST(TaskPhysics, Pusher2d_AScriptedTwoStageControllerPushesThePuckHome) {
  auto env = Make("pusher2d");
  ASSERT_NE(env, nullptr);
  ScriptedPusher script(*env);
  const double threshold = env->spec().stages.threshold;
  constexpr int kEpisodes = 200;
  common::Rng rng(11);
  std::vector<double> finals, starts;
  int stage2 = 0;
  for (int e = 0; e < kEpisodes; ++e) {
    const Eigen::VectorXd goal = env->SampleGoal(rng);
    env->SetGoal(goal);
    Result<Eigen::VectorXd> obs = env->Reset(rng.NextSeed());
    ASSERT_TRUE(obs.ok());
    starts.push_back(env->FinalDistance(*obs, goal));
    script.Reset();
    bool seated = false;
    Result<StepResult> step = StepResult{};
    for (int t = 0; t < env->spec().horizon; ++t) {
      step = env->Step(script.Act(*env->data(), goal.tail(2), threshold));
      ASSERT_TRUE(step.ok());
      ASSERT_FALSE(step->truncated && step->truncation_reason != "time_limit") << step->truncation_reason;
      const Eigen::VectorXd g = env->GoalOf(step->observation);
      seated = seated || (g.head(2) - g.tail(2)).norm() <= threshold;
    }
    stage2 += seated;
    finals.push_back(env->FinalDistance(step->observation, goal));
  }
  double mean = 0, start = 0;
  for (int e = 0; e < kEpisodes; ++e) {
    mean += finals[e] / kEpisodes;
    start += starts[e] / kEpisodes;
  }
  RecordProperty("mean_final_puck_distance", std::to_string(mean));
  std::printf("pusher2d scripted: start %.3f -> final %.3f, stage 2 reached in %d/%d\n", start, mean, stage2,
              kEpisodes);
  EXPECT_NEAR(start, 1.31, 0.1) << "the goal and reset boxes of docs/reference.md §5.5";
  EXPECT_LE(mean, 0.35);
  EXPECT_GE(stage2, kEpisodes * 9 / 10) << "stage 1 should end in most episodes";
}

// ------------------------------------------------------------------ reacher7dof

// A joint-space PD controller toward the goal's joint angles (goal dims 0..6) brings the end
// effector to the goal's xyz: the goals are reachable and the torques (+-2 N m) suffice within
// the horizon. Random actions stay near 1 m away (RESULTS §9: DDPG's 0.4, TDM's 0.05).
TEST(TaskPhysics, Reacher7Dof_AJointSpacePdControllerReachesTheGoal) {
  auto env = Make("reacher7dof");
  ASSERT_NE(env, nullptr);
  constexpr int kEpisodes = 30;
  constexpr double kP = 8, kD = 2, kMax = 2;
  common::Rng rng(5);
  double mean = 0, worst = 0;
  for (int e = 0; e < kEpisodes; ++e) {
    const Eigen::VectorXd goal = env->SampleGoal(rng);
    env->SetGoal(goal);
    ASSERT_TRUE(env->Reset(rng.NextSeed()).ok());
    Result<StepResult> step = StepResult{};
    for (int t = 0; t < env->spec().horizon; ++t) {
      const mjData* d = env->data();
      Eigen::VectorXd action(7);
      for (int j = 0; j < 7; ++j)
        action[j] = std::clamp(kP * (goal[j] - d->qpos[j]) - kD * d->qvel[j], -kMax, kMax) / kMax;
      step = env->Step(action);
      ASSERT_TRUE(step.ok());
    }
    const double final = env->FinalDistance(step->observation, goal);
    mean += final / kEpisodes;
    worst = std::max(worst, final);
  }
  std::printf("reacher7dof joint PD: final distance mean %.4f, worst %.4f\n", mean, worst);
  EXPECT_LT(mean, 0.02);
  EXPECT_LT(worst, 0.1);
}

// ------------------------------------------------------------------ half_cheetah_vel

// Open-loop gaits (every joint a sine, at a few frequencies and phase lags along the leg and
// between the legs) carry the cheetah forward and backward: the best of a small fixed grid
// averages more than 1 m/s either way (2.21 and 2.19 as built; 1.45 and 2.13 while its geoms
// still collided with each other, see the contacts test below) over the episode's second half, so the model can move
// toward the targets U(-6, 6) m/s in both directions. The best speeds are printed; a trained
// policy's closed loop does much better (gym's cheetah runs at ~10 m/s).
TEST(TaskPhysics, HalfCheetahVel_ScriptedGaitsRunBothWays) {
  auto env = Make("half_cheetah_vel");
  ASSERT_NE(env, nullptr);
  const double dt = env->spec().control_dt_s;
  const int horizon = env->spec().horizon;
  double fastest = 0, slowest = 0;  // the best mean speed forward (> 0) and backward (< 0)
  for (double hz : {1.5, 2.5, 4.0}) {
    for (double lag : {-0.5 * kPi, -0.25 * kPi, 0.25 * kPi, 0.5 * kPi}) {
      for (double between : {0.0, 0.5 * kPi, kPi}) {
        ASSERT_TRUE(env->Reset(3).ok());
        double speed = 0;
        for (int t = 0; t < horizon; ++t) {
          Eigen::VectorXd action(6);
          for (int j = 0; j < 6; ++j) {
            action[j] = std::sin(2 * kPi * hz * t * dt + (j < 3 ? 0.0 : between) + (j % 3) * lag);
          }
          Result<StepResult> step = env->Step(action);
          ASSERT_TRUE(step.ok());
          ASSERT_FALSE(step->truncated && step->truncation_reason != "time_limit") << step->truncation_reason;
          if (t >= horizon / 2) speed += step->observation[8] / (horizon - horizon / 2);
        }
        fastest = std::max(fastest, speed);
        slowest = std::min(slowest, speed);
      }
    }
  }
  std::printf("half_cheetah_vel gaits: best forward %.2f m/s, best backward %.2f m/s\n", fastest, slowest);
  EXPECT_GT(fastest, 1.0);
  EXPECT_LT(slowest, -1.0);
}

// ------------------------------------------------------------------ ant_pos

// Open-loop trotting gaits carry the ant's torso toward its goals: for each fixed-seed
// episode, the best of 48 sine gaits (two frequencies, two leg lags, three ankle phases, the
// phase pattern started at each of the four legs) is kept, as an oracle that knows the goal.
// From a mean start of 4.60 m they end at a mean 3.16 m (13 of the 960 gaits tip the ant
// over); the paper's TDM reaches 3.36 at 100k steps, its DDPG 3.88. So the model's legs,
// gears and contacts allow the paper's curve within one 50-step episode, and a closed-loop
// policy can do better than these gaits.
TEST(TaskPhysics, AntPos_OpenLoopGaitsWalkTowardTheGoal) {
  auto env = Make("ant_pos");
  ASSERT_NE(env, nullptr);
  const double dt = env->spec().control_dt_s;
  const int horizon = env->spec().horizon;
  ASSERT_EQ(env->spec().action_dim, 8) << "four legs, a hip and an ankle each";
  struct Gait {
    double hz, lag, ankle;
    int first_leg;
  };
  std::vector<Gait> gaits;
  for (double hz : {1.0, 2.0})
    for (double lag : {0.5 * kPi, -0.5 * kPi})
      for (double ankle : {0.0, 0.5 * kPi, -0.5 * kPi})
        for (int first = 0; first < 4; ++first) gaits.push_back({hz, lag, ankle, first});
  constexpr int kEpisodes = 20;
  common::Rng rng(5);
  double start = 0, final = 0;
  int falls = 0, tried = 0;
  for (int e = 0; e < kEpisodes; ++e) {
    const Eigen::VectorXd goal = env->SampleGoal(rng);
    env->SetGoal(goal);
    const uint64_t seed = rng.NextSeed();
    Result<Eigen::VectorXd> obs = env->Reset(seed);
    ASSERT_TRUE(obs.ok());
    const double initial = env->FinalDistance(*obs, goal);
    double best = initial;
    for (const Gait& gait : gaits) {
      ASSERT_TRUE(env->Reset(seed).ok());
      ++tried;
      Result<StepResult> step = StepResult{};
      for (int t = 0; t < horizon; ++t) {
        Eigen::VectorXd action(8);
        for (int pair = 0; pair < 4; ++pair) {
          const double phase = 2 * kPi * gait.hz * t * dt + ((pair + gait.first_leg) % 4) * gait.lag;
          action[2 * pair] = std::sin(phase);                   // hip
          action[2 * pair + 1] = std::sin(phase + gait.ankle);  // ankle
        }
        step = env->Step(action);
        ASSERT_TRUE(step.ok());
        if (step->terminated) break;
      }
      if (step->terminated) {
        ++falls;
        continue;
      }
      best = std::min(best, env->FinalDistance(step->observation, goal));
    }
    start += initial / kEpisodes;
    final += best / kEpisodes;
  }
  RecordProperty("mean_final_distance", std::to_string(final));
  std::printf("ant_pos open-loop gaits: start %.2f m -> best final %.2f m; %d of %d gaits fell\n", start, final, falls,
              tried);
  EXPECT_NEAR(start, 4.6, 0.4) << "goals U([-6, 6]^2) from the origin (docs/reference.md §1.8)";
  EXPECT_LE(final, 3.36) << "the paper's TDM reaches 3.36 at 100k steps";
  EXPECT_LE(falls, tried / 20) << "trotting gaits should rarely tip the ant over";
}

// ------------------------------------------------------------------ contacts

// Which geoms touch in gym's cheetah and ant: only a body geom and the floor. Their body geoms
// are contype 1, conaffinity 0 and the floor conaffinity 1 (gym's half_cheetah.xml and ant.xml;
// TDM's low-gear ant is gym's otherwise), so the legs pass through each other and the torso.
// Ours collided everywhere until 2026-12-17: under the gaits below the cheetah's own geoms
// touched in 98 of its 1188 steps (8%); the ant's in none of these (its hips share the torso's
// weld, so they never counted). Bang-bang gaits at several frequencies, every contact counted.
TEST(TaskPhysics, CheetahAndAnt_OnlyTheFloorTouchesTheBody) {
  for (const std::string task : {"half_cheetah_vel", "ant_pos"}) {
    auto env = Make(task);
    ASSERT_NE(env, nullptr);
    const mjModel* m = env->model();
    const int floor = mj_name2id(m, mjOBJ_GEOM, "floor");
    ASSERT_GE(floor, 0) << task;
    // the filter itself, geom by geom: the body's geoms reach the floor's bit and nothing else's
    EXPECT_EQ(m->geom_conaffinity[floor], 1) << task;
    for (int g = 0; g < m->ngeom; ++g) {
      if (g == floor) continue;
      const char* name = mj_id2name(m, mjOBJ_GEOM, g);
      EXPECT_EQ(m->geom_contype[g], 1) << task << " geom " << (name ? name : "(unnamed)");
      EXPECT_EQ(m->geom_conaffinity[g], 0) << task << " geom " << (name ? name : "(unnamed)");
    }
    int64_t steps = 0, self_steps = 0, floor_contacts = 0;
    for (int episode = 0; episode < 12; ++episode) {
      ASSERT_TRUE(env->Reset(episode).ok());
      const double hz = 0.5 + 0.5 * episode;
      for (int t = 0; t < env->spec().horizon; ++t) {
        Eigen::VectorXd action(env->spec().action_dim);
        for (int j = 0; j < action.size(); ++j)
          action[j] = std::sin(2 * kPi * hz * t * env->spec().control_dt_s + 0.7 * j) > 0 ? 1.0 : -1.0;
        Result<StepResult> step = env->Step(action);
        ASSERT_TRUE(step.ok());
        if (step->terminated) break;
        ++steps;
        bool self = false;
        for (int c = 0; c < env->data()->ncon; ++c) {
          const mjContact& contact = env->data()->contact[c];
          if (contact.geom1 == floor || contact.geom2 == floor) {
            ++floor_contacts;
          } else {
            self = true;
          }
        }
        self_steps += self ? 1 : 0;
      }
    }
    std::printf("%s: %lld steps, %lld with the body touching itself, %lld floor contacts\n", task.c_str(),
                static_cast<long long>(steps), static_cast<long long>(self_steps),
                static_cast<long long>(floor_contacts));
    EXPECT_EQ(self_steps, 0) << task;
    EXPECT_GT(floor_contacts, 0) << task << ": it stands on the floor";
  }
}

// task.palm_hits_arm, the authors' pusher: with the arm's second link folded back over the
// palm, the palm touches the distal links only when asked to, and never the first link it holds
// (which overlaps it in every pose); the puck still meets it either way.
// task.ant_whole_body_com: the COM slots (the goal position) follow the whole ant's centre of
// mass, the torso's subtree, instead of the torso body's own; the two differ once the legs move.
TEST(TaskPhysics, Ant_TheGoalPositionIsTheWholeAntsComOnlyWhenAsked) {
  for (const char* name : {"ant_pos"}) {
    for (const bool whole : {false, true}) {
      SCOPED_TRACE(std::string(name) + (whole ? " whole body" : " torso"));
      common::TaskConfig config;
      config.name = name;
      config.ant_whole_body_com = whole;
      auto made = MakeTask(config);
      ASSERT_TRUE(made.ok()) << made.status().ToString();
      MujocoEnv& env = **made;
      const mjModel* m = env.model();
      const int torso = mj_name2id(m, mjOBJ_BODY, "torso");
      ASSERT_TRUE(env.Reset(3).ok());
      Eigen::VectorXd action = Eigen::VectorXd::Constant(m->nu, 0.8);
      Eigen::VectorXd obs;
      for (int t = 0; t < 10; ++t) {
        auto step = env.Step(action);
        ASSERT_TRUE(step.ok());
        obs = step->observation;
      }
      const mjData* d = env.data();
      const mjtNum* expected = whole ? d->subtree_com + 3 * torso : d->xipos + 3 * torso;
      const mjtNum* other = whole ? d->xipos + 3 * torso : d->subtree_com + 3 * torso;
      const Eigen::VectorXd achieved = env.GoalOf(obs);
      for (int k = 0; k < 2; ++k) {
        EXPECT_EQ(achieved[k], expected[k]) << k;
        EXPECT_GT(std::abs(achieved[k] - other[k]), 1e-4) << "the legs carry mass off the torso's centre, dim " << k;
      }
    }
  }
  for (const char* name : {"pusher2d", "ant_pos_vel"}) {
    common::TaskConfig other;
    other.name = name;
    other.ant_whole_body_com = true;
    auto refused = MakeTask(other);
    ASSERT_FALSE(refused.ok()) << name;
    EXPECT_NE(refused.status().message().find("task.ant_whole_body_com is true, expected false (ant_pos only)"),
              std::string::npos)
        << refused.status().message();
  }
}

TEST(TaskPhysics, Pusher2d_ThePalmHitsTheDistalLinksOnlyWhenAsked) {
  for (const bool hits : {false, true}) {
    common::TaskConfig config;
    config.name = "pusher2d";
    config.palm_hits_arm = hits;
    auto made = MakeTask(config);
    ASSERT_TRUE(made.ok()) << made.status().ToString();
    MujocoEnv& env = **made;
    const mjModel* m = env.model();
    ASSERT_TRUE(env.Reset(1).ok());
    mjData* d = env.data();
    const int palm = mj_name2id(m, mjOBJ_GEOM, "palm");
    const int proximal = mj_name2id(m, mjOBJ_GEOM, "proximal_1");
    const int puck = mj_name2id(m, mjOBJ_GEOM, "puck");
    d->qpos[m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "distal_j_1")]] = -2.3;  // back across the origin
    mj_forward(m, d);
    int palm_arm = 0, palm_proximal = 0;
    for (int c = 0; c < d->ncon; ++c) {
      const int g1 = d->contact[c].geom1, g2 = d->contact[c].geom2;
      if (g1 != palm && g2 != palm) continue;
      const int other = g1 == palm ? g2 : g1;
      if (other == proximal)
        ++palm_proximal;
      else if (other != puck)
        ++palm_arm;
    }
    EXPECT_EQ(palm_proximal, 0) << "palm_hits_arm " << hits;
    if (hits) {
      EXPECT_GT(palm_arm, 0) << "the folded link passes through the palm";
    } else {
      EXPECT_EQ(palm_arm, 0) << "the arm passes through the palm";
    }
    // the puck's filter bits are unchanged
    EXPECT_TRUE((m->geom_contype[palm] & m->geom_conaffinity[puck]) != 0);
  }
  // a task without the pusher's palm refuses the switch, naming what it lacks
  common::TaskConfig reacher;
  reacher.name = "reacher7dof";
  reacher.palm_hits_arm = true;
  auto refused = MakeTask(reacher);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("task.palm_hits_arm: the model has no geom"), std::string::npos)
      << refused.status().message();
}

}  // namespace
}  // namespace tdm::actor
