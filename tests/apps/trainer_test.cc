// End-to-end learning on point2d: the real MuJoCo task, the deploy config, the trainer.
// Fixed seed; tolerance: the trained policy's final distance must be under a tenth of a
// uniformly random policy's on the same evaluation episodes (the bar), and the
// run must be reproducible bit for bit. Checkpoints and resume: trainer_checkpoint_test.cc.

#include "apps/trainer.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include <gtest/gtest.h>

#include "actor/mujoco/tasks.h"
#include "apps/trained_run.h"
#include "common/gemm.h"
#include "common/proto/checkpoint.pb.h"
#include "common/proto/config_io.h"
#include "learner/run/checkpoint_io.h"
#include "learner/run/progress.h"
#include "trainer_test_util.h"

namespace tdm::apps {

using learner::CheckpointExtras;
using learner::EvalRow;
using learner::ReadCheckpoint;
using learner::ReadProgressCsv;
using learner::TdmLearner;
using learner::WriteCheckpoint;
using trainer_testing::MakeTrainer;
using trainer_testing::Point2dConfig;
using trainer_testing::TrainerTest;
namespace {

double RandomPolicyFinalDistance(const std::string& task, int episodes, uint64_t seed) {
  auto env = std::move(actor::MakeTask(task)).value();
  common::Rng rng(seed);
  double sum = 0;
  for (int e = 0; e < episodes; ++e) {
    Eigen::VectorXd obs = *env->Reset(rng.NextSeed());
    const Eigen::VectorXd goal = env->SampleGoal(rng);
    for (;;) {
      Eigen::VectorXd action(env->spec().action_dim);
      for (int i = 0; i < action.size(); ++i) action[i] = rng.Uniform(-1, 1);
      auto step = env->Step(action);
      EXPECT_TRUE(step.ok());
      obs = step->observation;
      if (step->terminated || step->truncated) break;
    }
    sum += common::MetricDistance(env->spec().goal, env->GoalOf(obs), goal);
  }
  return sum / episodes;
}

TEST_F(TrainerTest, TdmLearnsPoint2dToATenthOfRandom) {
  const double random = RandomPolicyFinalDistance("point2d", 100, 123);
  EXPECT_GT(random, 0.7);  // sanity: the task is not trivially solved by noise

  common::ExperimentConfig config = Point2dConfig(dir_.string(), "learn");
  config.eval.episodes = 50;  // a tighter estimate of the final number
  auto trainer = MakeTrainer(config);
  ASSERT_TRUE(trainer->Run().ok());
  const auto& rows = trainer->rows();
  ASSERT_GE(rows.size(), 2u);
  const double first = rows.front().final_distance_mean;
  const double last = rows.back().final_distance_mean;
  EXPECT_EQ(rows.back().env_steps, config.run.env_steps);
  EXPECT_LT(last, 0.1 * random) << "untrained " << first << ", random " << random;
  EXPECT_EQ(rows.back().nonfinite_updates, 0);
  // the learner's health on every row after updates began, in the ranges its definitions allow
  for (size_t i = 1; i < rows.size(); ++i) {
    const learner::EvalRow& r = rows[i];
    SCOPED_TRACE("row at " + std::to_string(r.env_steps) + " env steps");
    EXPECT_LE(r.q_min, r.q_mean);
    EXPECT_LE(r.q_min, 0.0);  // Q = -|f - g| is never positive
    EXPECT_LE(r.target_mean, 0.0);
    EXPECT_GT(r.critic_grad_norm, 0.0);
    if (rows[i - 1].updates >= config.optim.policy_delay_updates) {
      EXPECT_GT(r.policy_grad_norm, 0.0);  // past the critic's head start
    } else if (r.updates <= config.optim.policy_delay_updates) {
      EXPECT_EQ(r.policy_grad_norm, 0.0);  // within it: no policy step
    }
    EXPECT_GE(r.pre_tanh_saturated, 0.0);
    EXPECT_LE(r.pre_tanh_saturated, 1.0);
    EXPECT_GE(r.actions_at_bound, 0.0);
    EXPECT_LE(r.actions_at_bound, 1.0);
    // uniform over the stored transitions: the mean age is about half the replay
    EXPECT_GT(r.replay_age_mean, 0.25 * r.replay_size);
    EXPECT_LT(r.replay_age_mean, 0.75 * r.replay_size);
    EXPECT_NEAR(r.rollout_goal_share, config.relabel.rollout_goal_fraction, 1e-6);  // the first rows, exactly
    EXPECT_NEAR(r.tau_mean, 0.5 * config.relabel.tau_max, 0.5);  // U{0..tau_max}: mean 5, SE ~0.01 here
  }
  EXPECT_TRUE(std::isnan(rows.front().q_min)) << "no updates before the first row";

  // the run folder a user looks at
  const std::filesystem::path run = dir_ / "learn";
  EXPECT_TRUE(std::filesystem::exists(run / "config.pbtxt"));
  EXPECT_TRUE(std::filesystem::exists(run / "checkpoint.pb"));
  std::ifstream csv(run / "progress.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("env_steps,updates,episodes,eval_final_distance_mean,eval_final_distance_std", 0), 0u);
  int lines = 0;
  while (std::getline(csv, line)) ++lines;
  EXPECT_EQ(lines, static_cast<int>(rows.size()));
  // the resolved config in the run folder reloads to the same config
  std::ifstream written(run / "config.pbtxt");
  std::string text((std::istreambuf_iterator<char>(written)), std::istreambuf_iterator<char>());
  auto reloaded = common::ParseConfigText(text, {}, actor::TaskNames());
  ASSERT_TRUE(reloaded.ok()) << reloaded.status().ToString();
  EXPECT_TRUE(common::SameConfig(*reloaded, config));
}

// The baselines in the same learner on point2d, from the TDM deploy config with the paper's
// baseline settings (appendix A: polyak 0.999 for DDPG, 0.95 plus the pre-tanh penalty for the
// sparse ones; discount 0.99; no horizon). Fixed seed 0. Measured at this budget (before point2d
// gave its critic a head start; the bars hold with it): DDPG 0.076,
// HER 0.015, DDPG-sparse 0.33, random 0.97. Tolerances: DDPG and HER under a fifth of random,
// and HER below DDPG-sparse -- the paper's ordering (Fig. 2: HER significantly outperforms
// DDPG-Sparse).
TEST_F(TrainerTest, BaselinesLearnPoint2d) {
  const double random = RandomPolicyFinalDistance("point2d", 100, 123);
  auto final_distance = [&](const std::string& name, std::vector<std::string> sets) {
    sets.insert(sets.end(), {"run.output_dir=" + dir_.string(), "run.name=" + name, "relabel.tau_max=0",
                             "optim.discount=0.99", "eval.episodes=50", "optim.sparse_reward_threshold=0.1"});
    auto config =
        common::LoadConfigFile(std::string(TDM_SOURCE_DIR) + "/deploy/configs/point2d.pbtxt", sets, actor::TaskNames());
    EXPECT_TRUE(config.ok()) << config.status().ToString();
    auto trainer = MakeTrainer(*config);
    EXPECT_TRUE(trainer->Run().ok());
    EXPECT_EQ(trainer->rows().back().nonfinite_updates, 0);
    std::printf("%s: final distance %.3f (random %.3f)\n", name.c_str(), trainer->rows().back().final_distance_mean,
                random);
    return trainer->rows().back().final_distance_mean;
  };
  const double ddpg =
      final_distance("ddpg", {"algorithm=DDPG", "relabel.strategy=ROLLOUT", "relabel.rollout_goal_fraction=1"});
  const double her =
      final_distance("her", {"algorithm=HER", "relabel.strategy=FUTURE", "relabel.rollout_goal_fraction=0.2",
                             "optim.polyak=0.95", "optim.policy_pre_activation_weight=0.01"});
  const double sparse = final_distance(
      "ddpg_sparse", {"algorithm=DDPG_SPARSE", "relabel.strategy=ROLLOUT", "relabel.rollout_goal_fraction=1",
                      "optim.polyak=0.95", "optim.policy_pre_activation_weight=0.01"});
  EXPECT_LT(ddpg, 0.2 * random);
  EXPECT_LT(her, 0.2 * random);
  EXPECT_LT(her, sparse);
}

// A diverging critic is counted and logged: HER with appendix A's polyak 0.95 on the reacher,
// whose batch Q mean passes 1000 in the first 1000 env steps (RESULTS §62), where HER's
// rewards (-1 or 0) allow no return above 0. With the overlay's hard targets, as the authors
// ran HER, the same run stays in range. Seed 0; tolerance: the critic's ceiling plus one reward unit.
TEST_F(TrainerTest, ADivergingCriticIsCountedAndTheAuthorsHerStaysInRange) {
  auto run = [&](const std::string& name, std::vector<std::string> sets) {
    sets.insert(sets.end(), {"run.output_dir=" + dir_.string(), "run.name=" + name, "run.env_steps=1000",
                             "eval.every_env_steps=1000", "eval.episodes=2"});
    const std::string configs = std::string(TDM_SOURCE_DIR) + "/deploy/configs/";
    auto config = common::LoadConfigFiles({configs + "reacher7dof.pbtxt", configs + "algorithms/her.pbtxt"}, sets,
                                          actor::TaskNames());
    EXPECT_TRUE(config.ok()) << config.status().ToString();
    auto trainer = MakeTrainer(*config);
    EXPECT_TRUE(trainer->Run().ok());
    std::printf("%s: batch Q mean %.4g at %lld env steps\n", name.c_str(), trainer->rows().back().q_mean,
                static_cast<long long>(trainer->rows().back().env_steps));
    return std::make_pair(trainer->rows().back().q_mean, trainer->critic_out_of_range_rows());
  };
  const auto [polyak_q, polyak_out] = run("her_polyak", {"optim.target_update=POLYAK", "optim.polyak=0.95"});
  EXPECT_GT(polyak_q, 1.0);
  EXPECT_EQ(polyak_out, 1);  // the 1000-step row; the one at 0 has no updates
  const auto [hard_q, hard_out] = run("her_hard", {});
  EXPECT_LE(hard_q, 0.0);
  EXPECT_EQ(hard_out, 0);
}

// The model-based baseline on point2d: 20 random episodes fix the normalisation, then a
// delta-state MLP trains one step per env step and MPC (512 random sequences x 15 steps through
// it) explores and evaluates. Seed 0, 1500 env steps (fewer planner sequences than the paper's
// 512 would do here; the paper's are kept). Tolerance: under a fifth of random.
TEST_F(TrainerTest, ModelBasedLearnsPoint2d) {
  const double random = RandomPolicyFinalDistance("point2d", 100, 123);
  auto config = common::LoadConfigFile(
      std::string(TDM_SOURCE_DIR) + "/deploy/configs/point2d.pbtxt",
      {"run.output_dir=" + dir_.string(), "run.name=mb", "algorithm=MODEL_BASED", "relabel.tau_max=0",
       "control.mode=MODEL_BASED", "eval_control.mode=MODEL_BASED", "updates_per_env_step=1", "run.env_steps=1500",
       "eval.every_env_steps=500", "eval.episodes=20", "planner.threads=1"},
      actor::TaskNames());
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  auto trainer = MakeTrainer(*config);
  ASSERT_TRUE(trainer->Run().ok());
  const auto& rows = trainer->rows();
  std::printf("model-based: final distance %.3f (first %.3f, random %.3f)\n", rows.back().final_distance_mean,
              rows.front().final_distance_mean, random);
  EXPECT_EQ(rows.back().env_steps, 1500);
  EXPECT_LT(rows.back().final_distance_mean, 0.2 * random);
  // the rows count the dynamics model's steps (one per env step once the replay holds a
  // batch), not the idle TDM learner's zero
  ASSERT_NE(trainer->dynamics(), nullptr);
  EXPECT_EQ(rows.back().updates, trainer->dynamics()->updates());
  EXPECT_GT(rows.back().updates, 0);
  EXPECT_LE(rows.back().updates, 1500);  // I = 1
  EXPECT_GT(rows.back().updates_per_s, 0.0);
}

// eval.tau_one_step_lag (the authors' evaluation rollouts) changes what evaluation measures and
// nothing of training.
TEST_F(TrainerTest, TheEvaluationTauLagChangesOnlyTheEvaluation) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "no_lag");
  config.run.env_steps = 300;
  config.eval.every_env_steps = 100;
  auto plain = MakeTrainer(config);
  ASSERT_TRUE(plain->Run().ok());
  config.run.name = "lag";
  config.eval.tau_one_step_lag = true;
  auto lagged = MakeTrainer(config);
  ASSERT_TRUE(lagged->Run().ok());
  EXPECT_EQ(lagged->learner().critic().params(), plain->learner().critic().params());
  ASSERT_EQ(lagged->rows().size(), plain->rows().size());
  bool differs = false;
  for (size_t i = 0; i < plain->rows().size(); ++i)
    differs = differs || lagged->rows()[i].final_distance_mean != plain->rows()[i].final_distance_mean;
  EXPECT_TRUE(differs) << "the lag reaches the evaluation";
}

// optim.min_replay_size: updates wait until the replay holds that many transitions (the
// authors' pusher began about 600 env steps in), then run I per env step as before.
TEST_F(TrainerTest, UpdatesWaitForTheMinimumReplaySize) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "a_batch");
  config.run.env_steps = 300;
  config.eval.every_env_steps = 100;
  ASSERT_EQ(config.optim.batch_size, 128);
  ASSERT_EQ(config.optim.input_normalization_episodes, 0);  // every stored step is a rollout step
  const int64_t i = config.updates_per_env_step;
  auto plain = MakeTrainer(config);
  ASSERT_TRUE(plain->Run().ok());
  config.run.name = "later";
  config.optim.min_replay_size = 250;
  auto later = MakeTrainer(config);
  ASSERT_TRUE(later->Run().ok());
  ASSERT_EQ(plain->rows().size(), 4u);
  ASSERT_EQ(later->rows().size(), 4u);
  // episodes (25 steps) are stored whole, so updates start at the step that ends the episode
  // which brings the replay to the size: step 150 (150 >= 128 transitions), or step 250
  EXPECT_EQ(plain->rows()[1].updates, 0);
  EXPECT_EQ(plain->rows()[2].updates, (200 - 150 + 1) * i);
  EXPECT_EQ(plain->rows()[3].updates, (300 - 150 + 1) * i);
  EXPECT_EQ(later->rows()[2].updates, 0);
  EXPECT_EQ(later->rows()[3].updates, (300 - 250 + 1) * i);
}

// Evaluation with a plan mode (eval_control): training is untouched (same losses), and on
// point2d -- no free goal dims, so eq. 8's only candidate is the task goal -- goal_sampling
// evaluates as the policy does; multi_step (subgoals on the way) still reaches the goal.
TEST_F(TrainerTest, EvaluationRunsAnyPlanMode) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "direct");
  config.run.env_steps = 2000;
  config.eval.every_env_steps = 1000;
  config.eval.episodes = 10;
  config.planner.threads = 1;
  config.planner.num_candidates = 200;
  auto direct = MakeTrainer(config);
  ASSERT_TRUE(direct->Run().ok());
  for (auto mode : {common::PlanMode::kGoalSampling, common::PlanMode::kMultiStep}) {
    common::ExperimentConfig planned = config;
    planned.run.name = mode == common::PlanMode::kGoalSampling ? "goal_sampling" : "multi_step";
    planned.eval_control.mode = mode;
    planned.eval_control.segment_steps = 5;
    auto trainer = MakeTrainer(planned);
    ASSERT_TRUE(trainer->Run().ok());
    ASSERT_EQ(trainer->rows().size(), direct->rows().size());
    for (size_t i = 0; i < direct->rows().size(); ++i) {
      EXPECT_EQ(trainer->rows()[i].critic_loss, direct->rows()[i].critic_loss) << "row " << i;
    }
    const double planned_final = trainer->rows().back().final_distance_mean;
    const double direct_final = direct->rows().back().final_distance_mean;
    if (mode == common::PlanMode::kGoalSampling) {
      EXPECT_NEAR(planned_final, direct_final, 0.01);
    } else {
      EXPECT_LT(planned_final, 0.2) << "direct " << direct_final;
    }
  }
}

// Exploration through an in-process planner (control.mode): point2d's only eq. 8 candidate is
// the rollout goal, so it explores as the policy does, and it learns.
TEST_F(TrainerTest, ExploresThroughAPlanMode) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "explore");
  config.run.env_steps = 2500;
  config.control.mode = common::PlanMode::kGoalSampling;
  config.planner.threads = 1;
  config.planner.num_candidates = 16;
  auto trainer = MakeTrainer(config);
  ASSERT_TRUE(trainer->Run().ok());
  EXPECT_LT(trainer->rows().back().final_distance_mean, 0.1);
  config.control.use_planner_service = true;  // tdm-train has no service to ask
  auto env = actor::MakeTask("point2d"), eval_env = actor::MakeTask("point2d");
  auto refused = Trainer::Create(config, common::ToText(config), std::move(env).value(), std::move(eval_env).value());
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("control.use_planner_service"), std::string::npos);
}

// The same seeded run under every GEMM kernel this CPU runs (generic, avx2, avx512): the kernels
// sum in different orders, so the numbers drift apart after some updates, but each learns,
// and the curves agree within the tolerance stated here (0.1 at every evaluation past the
// start, where random is ~0.9 and the learned policy ~0.03).
TEST_F(TrainerTest, EveryGemmKernelLearnsTheSameCurve) {
  const common::GemmKernel active = common::ActiveGemmKernel();
  std::vector<std::vector<double>> curves;
  std::vector<std::string> names;
  for (common::GemmKernel kernel : common::RunnableGemmKernels()) {
    ASSERT_TRUE(common::SetGemmKernel(kernel).ok());
    common::ExperimentConfig config = Point2dConfig(dir_.string(), std::string("k_") + common::GemmKernelName(kernel));
    config.eval.episodes = 30;
    auto trainer = MakeTrainer(config);
    ASSERT_TRUE(trainer->Run().ok());
    std::vector<double> curve;
    for (const EvalRow& row : trainer->rows()) curve.push_back(row.final_distance_mean);
    curves.push_back(curve);
    names.emplace_back(common::GemmKernelName(kernel));
  }
  ASSERT_TRUE(common::SetGemmKernel(active).ok());
  for (size_t k = 0; k < curves.size(); ++k) {
    EXPECT_LT(curves[k].back(), 0.09) << names[k] << " did not learn";
    ASSERT_EQ(curves[k].size(), curves[0].size());
    EXPECT_EQ(curves[k][0], curves[0][0]) << "the untrained evaluation is the same network";
    for (size_t i = 1; i < curves[k].size(); ++i) {
      EXPECT_NEAR(curves[k][i], curves[0][i], 0.1) << names[k] << " vs " << names[0] << " at evaluation " << i;
    }
  }
}

TEST_F(TrainerTest, SameSeedSameNumbersWhateverTheThreadCount) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "a");
  config.run.env_steps = 600;
  config.eval.every_env_steps = 300;
  auto a = MakeTrainer(config);
  ASSERT_TRUE(a->Run().ok());
  config.run.name = "b";
  config.run.threads = 2;
  auto b = MakeTrainer(config);
  ASSERT_TRUE(b->Run().ok());
  ASSERT_EQ(a->rows().size(), b->rows().size());
  for (size_t i = 0; i < a->rows().size(); ++i) {
    EXPECT_EQ(a->rows()[i].final_distance_mean, b->rows()[i].final_distance_mean);
    EXPECT_EQ(a->rows()[i].critic_loss, b->rows()[i].critic_loss);
  }
  EXPECT_EQ(a->learner().policy().params(), b->learner().policy().params());
}

}  // namespace
}  // namespace tdm::apps
