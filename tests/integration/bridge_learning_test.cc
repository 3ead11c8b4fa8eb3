// The hardware bridge in a whole run: the real learner node and an actor node whose Env is the
// HardwareBridgeEnv, driving the MuJoCo stand-in robot (RobotSim, lock-step) over its own LCM
// memq:// bus, learn reacher7dof from deploy/configs/reacher7dof.pbtxt as the MuJoCo actor
// does. Fixed seed 0, 5000 env steps (125k updates).
// Tolerance: the run is not bit-reproducible (which weights the actor acts on depends on
// timing), so the bar sits where reacher TDM has settled, not mid-descent. bench/RESULTS.md
// section 8 has 3 seeds of both at 5k: the bridge 0.095 +- 0.017, the MuJoCo actor
// 0.092 +- 0.017, untrained about 0.8. The run must end under 0.40 and under 0.6x its first
// evaluation: it learned, with room for seed noise and the reset difference (the bridge resets
// by a PD procedure, the MuJoCo env by writing the state). At 3000 steps, where this test used
// to stop, one run in about ten on a loaded machine was still at 0.9.

#include <filesystem>

#include <gtest/gtest.h>

#include "actor/hardware/hardware_bridge_env.h"
#include "actor/hardware/robot_sim.h"
#include "actor/mujoco/tasks.h"
#include "apps/embedded.h"
#include "common/proto/config_io.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/lcm_bus.h"

namespace tdm::learner {
namespace {

TEST(BridgeRun, LearnsReacherThroughTheRobotProtocol) {
  const auto dir = std::filesystem::temp_directory_path() / ("tdm_bridge_run_" + std::to_string(::getpid()));
  auto config = common::LoadConfigFile(std::string(TDM_SOURCE_DIR) + "/deploy/configs/reacher7dof.pbtxt",
                                       {"run.output_dir=" + dir.string(), "run.env_steps=5000",
                                        "run.checkpoint_every_env_steps=0", "robot.use_bridge=true"},
                                       actor::TaskNames());
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  common::DropCounters drops;
  auto bus = std::move(wire::LcmBus::Create("memq://", &drops)).value();
  auto robot_bus = std::move(wire::LcmBus::Create("memq://", &drops)).value();

  LearnerNodeOptions learner_options;
  learner_options.run_id = "bridge-run";
  learner_options.run_dir = (dir / config->run.name).string();
  learner_options.config_text = common::ToText(*config);
  auto spec_env = std::move(actor::MakeTask("reacher7dof", config->task.horizon)).value();
  auto learner =
      LearnerNode::Create(*config, spec_env->spec(), learner_options,
                          std::move(actor::MakeTask("reacher7dof", config->task.horizon)).value(), bus.get());
  ASSERT_TRUE(learner.ok()) << learner.status().ToString();

  auto sim = actor::RobotSim::Create(std::move(actor::TaskDefinition("reacher7dof")).value(),
                                     actor::RobotSimOptionsFromConfig(config->robot, "bridge-run"), robot_bus.get());
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  (*sim)->Start();
  auto bridge = actor::HardwareBridgeEnv::Create(*config, "bridge-run", "bridge-0", robot_bus.get());
  ASSERT_TRUE(bridge.ok()) << bridge.status().ToString();
  actor::HardwareBridgeEnv* env = bridge->get();
  // the driver comes up e-stopped; the operator releases it once both ends listen
  lcmt_robot_estop release;
  wire::StampHeader(wire::Identity{"bridge-run", "operator"}, &release);
  release.engaged = false;
  release.reason = "start";
  ASSERT_TRUE(robot_bus->Publish(wire::kRobotEstopChannel, wire::Encode(release)).ok());
  actor::ActorNodeOptions actor_options;
  actor_options.actor_id = 0;
  actor_options.run_id = "bridge-run";
  actor_options.seed = actor::ActorSeed(config->seed, 0);
  auto actor = actor::ActorNode::Create(*config, actor_options, std::move(bridge).value(), bus.get());
  ASSERT_TRUE(actor.ok()) << actor.status().ToString();

  // a hang guard, not a budget: the run stops early only when neither its steps nor its
  // updates moved for 300 s, so a slow or loaded machine still finishes it
  auto last_move = std::chrono::steady_clock::now();
  int64_t last_seen = -1;
  auto stalled = [&] {
    const int64_t seen = (*learner)->steps_accounted() + (*learner)->Updates();
    const auto now = std::chrono::steady_clock::now();
    if (seen != last_seen) {
      last_seen = seen;
      last_move = now;
    }
    return now - last_move > std::chrono::seconds(300);
  };
  ASSERT_TRUE(apps::RunEmbedded(bus.get(), learner->get(), {actor->get()}, stalled, [&sim] { (*sim)->Tick(); }).ok());
  ASSERT_TRUE((*learner)->done());
  const auto& rows = (*learner)->rows();
  ASSERT_FALSE(rows.empty());
  const double first = rows.front().final_distance_mean, last = rows.back().final_distance_mean;
  std::printf("bridge run: final distance %.3f at %ld steps -> %.3f at %ld steps\n", first,
              static_cast<long>(rows.front().env_steps), last, static_cast<long>(rows.back().env_steps));
  EXPECT_LT(last, 0.40);
  EXPECT_LT(last, 0.6 * first);

  // every step went through the protocol, nothing faulted, nothing was refused
  const actor::BridgeCounters& c = env->counters();
  EXPECT_GE((*actor)->counters().env_steps, config->run.env_steps);
  EXPECT_GE(c.commands_sent, (*actor)->counters().env_steps);
  EXPECT_EQ(c.status_timeouts, 0);
  EXPECT_EQ(c.missed_ticks, 0);
  EXPECT_EQ(c.estop_truncations + c.fault_truncations + c.expired_truncations + c.stale_weight_refusals, 0);
  EXPECT_GE(c.resets, (*actor)->counters().episodes);  // one per episode (an unfinished one may follow)
  EXPECT_LE(c.resets, (*actor)->counters().episodes + 1);
  EXPECT_EQ((*sim)->counters().commands_refused, 0);
  EXPECT_EQ((*sim)->counters().commands_applied, c.commands_sent);
  EXPECT_EQ((*actor)->drops().Total(), 0) << (*actor)->drops().Summary();
  EXPECT_EQ((*learner)->drops().Total(), 0) << (*learner)->drops().Summary();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace tdm::learner
