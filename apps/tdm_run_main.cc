// tdm-run: a whole distributed run in one process. The learner and N actors are the same
// node code as tdm-learner / tdm-actor, over one LCM instance on the in-process memq://
// provider (or any URL given), pumped by one thread; the learner's update still uses both
// cores (learner.run.threads).
//   tdm-run --config FILE [--actors N] [--key FILE | --insecure] [--robot-key FILE] [--set ...]
// Every node signs and checks its messages (lcmtypes/auth_bus.h) with the run key: --key, else
// a key made for this process alone over memq://, else (another URL, which other processes
// may join) <run folder>/run.key, made when missing. The in-process robots take a robot key
// made in memory; external robot drivers (robot.lcm_url) need --robot-key.
// With robot.use_bridge the actors drive robots through the hardware bridge: by default each
// drives its own in-process tdm-robot-sim (lock-step) over a private memq:// bus; with
// robot.lcm_url set they drive external robot drivers there (prefix robot.channel_prefix +
// "<actor id>_" when there are several actors).
// Exit codes: 0 done, 1 runtime failure, 2 bad config (or a run folder that does not fit it, as
// in tdm-train).

#include <filesystem>
#include <thread>

#include <spdlog/spdlog.h>

#include "actor/hardware/hardware_bridge_env.h"
#include "actor/hardware/robot_sim.h"
#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "actor/node/actor_node.h"
#include "apps/embedded.h"
#include "common/log.h"
#include "common/proto/cli.h"
#include "common/proto/config_io.h"
#include "common/stop_signal.h"
#include "lcmtypes/auth_bus.h"
#include "lcmtypes/auth_flags.h"
#include "lcmtypes/lcm_bus.h"
#include "learner/node/learner_node.h"
#include "learner/run/run_folder.h"
#include "planner/node/planner_node.h"

int main(int argc, char** argv) {
  auto parsed = tdm::common::ParseCommandLine(
      argc, argv, "tdm-run", "Learner and actors in one process over LCM memq:// (the embedded setup).",
      tdm::wire::WithAuthFlags({{"--actors", "number of actors", "1"},
                                {"--lcm-url", "LCM provider URL", "memq://"},
                                {"--run-id", "run id on the wire (default: run.name)", ""},
                                {"--resume", "continue the run in the run folder from its checkpoint", "", true},
                                {"--overwrite",
                                 "a new run even where the run folder holds one: move that folder aside to "
                                 "<folder>.<n>",
                                 "", true}},
                               /*robot_key_flag=*/true),
      tdm::actor::TaskNames());
  if (std::holds_alternative<int>(parsed)) return std::get<int>(parsed);
  auto& cli = std::get<tdm::common::CliResult>(parsed);
  tdm::common::InstallStopSignalHandlers();
  tdm::actor::InstallMujocoLogHandlers();
  auto log = tdm::common::Logger("tdm-run");
  auto actors_flag = tdm::common::FlagIntegerIn(cli.flags, "--actors", 1, 64);
  if (!actors_flag.ok()) {
    log->error("{}", actors_flag.status().message());
    return tdm::common::kConfigErrorExitCode;
  }
  const int num_actors = static_cast<int>(*actors_flag);
  const std::string run_id = cli.flags["--run-id"].empty() ? cli.config.run.name : cli.flags["--run-id"];

  const tdm::common::RobotConfig& robot = cli.config.robot;
  const std::string run_dir = (std::filesystem::path(cli.config.run.output_dir) / cli.config.run.name).string();
  const bool resume = cli.flags["--resume"] == "true", overwrite = cli.flags["--overwrite"] == "true";
  if (resume && overwrite) {
    log->error("--resume and --overwrite exclude each other");
    return tdm::common::kConfigErrorExitCode;
  }
  {  // before anything is written there (the run key)
    const tdm::Status claimed = tdm::learner::ClaimRunFolder(run_dir, tdm::learner::RunFolderUseOf(resume, overwrite));
    if (!claimed.ok()) {
      log->error("{}", claimed.message());
      return tdm::common::ExitCodeForOpenFailure(claimed);
    }
  }
  auto auth = tdm::wire::AuthOptionsFromFlags(cli.flags, "tdm-run", tdm::wire::Role::kLearner, /*need_run_key=*/false,
                                              /*need_robot_key=*/robot.use_bridge && !robot.lcm_url.empty());
  if (!auth.ok()) {
    log->error("{}", auth.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  if (!auth->insecure && !auth->run_key) {
    if (cli.flags["--lcm-url"] == "memq://") {
      auth->run_key = tdm::wire::RandomKey();  // no other process can hear memq://
    } else {
      std::filesystem::create_directories(run_dir);
      const std::string key_path = run_dir + "/run.key";
      if (!std::filesystem::exists(key_path)) {
        const tdm::Status made = tdm::wire::WriteNewKeyFile(key_path);
        if (!made.ok()) {
          log->error("{}", made.ToString());
          return 1;
        }
      }
      auto key = tdm::wire::ReadKeyFile(key_path);
      if (!key.ok()) {
        log->error("{}", key.status().ToString());
        return tdm::common::kConfigErrorExitCode;
      }
      auth->run_key = *key;
      log->info("run key {} (give it to nodes on other hosts with --key)", key_path);
    }
  }
  if (!auth->insecure && robot.use_bridge && !auth->robot_key) auth->robot_key = tdm::wire::RandomKey();

  tdm::common::DropCounters bus_drops;
  auto bus = tdm::wire::LcmBus::Create(cli.flags["--lcm-url"], &bus_drops);
  if (!bus.ok()) {
    log->error("{}", bus.status().ToString());
    return 1;
  }
  // each node signs as itself over the one LCM instance
  std::vector<std::unique_ptr<tdm::wire::AuthBus>> node_buses;
  auto node_bus = [&](const std::string& sender, tdm::common::Bus* inner, tdm::wire::Role role) {
    tdm::wire::AuthOptions options = *auth;
    options.role = role;  // the run key signs as any role: each node as its own
    node_buses.push_back(std::make_unique<tdm::wire::AuthBus>(inner, options, sender, &bus_drops));
    return node_buses.back().get();
  };
  // the learner
  tdm::learner::LearnerNodeOptions learner_options;
  learner_options.run_id = run_id;
  learner_options.run_dir = run_dir;
  learner_options.config_text = cli.config_text;
  learner_options.resume = resume;  // the folder is claimed above
  auto spec_env = tdm::actor::MakeTask(cli.config.task);
  auto eval_env = tdm::actor::MakeTask(cli.config.task);
  if (!spec_env.ok() || !eval_env.ok()) {
    log->error("{}", (spec_env.ok() ? eval_env.status() : spec_env.status()).ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  tdm::wire::AuthBus* learner_bus = node_bus("learner", bus->get(), tdm::wire::Role::kLearner);
  auto learner = tdm::learner::LearnerNode::Create(cli.config, (*spec_env)->spec(), learner_options,
                                                   std::move(eval_env).value(), learner_bus);
  if (!learner.ok()) {
    log->error("{}", learner.status().ToString());
    return tdm::common::ExitCodeForOpenFailure(learner.status());
  }
  // each node's transport drops go into its own counters (its stats show them)
  learner_bus->CountDropsInto((*learner)->mutable_drops());
  // the actors, and their robots when they drive robots
  std::vector<std::unique_ptr<tdm::wire::LcmBus>> robot_buses;
  std::vector<std::unique_ptr<tdm::actor::RobotSim>> robot_sims;
  if (robot.use_bridge && robot.lcm_url.empty() && robot.sim_rate_hz > 0) {
    log->error(
        "robot.sim_rate_hz: {} (expected 0 in tdm-run: in-process robots run lock-step; start tdm-robot-sim "
        "for a real-time robot and set robot.lcm_url)",
        robot.sim_rate_hz);
    return tdm::common::kConfigErrorExitCode;
  }
  std::vector<std::unique_ptr<tdm::actor::ActorNode>> actors;
  for (int i = 0; i < num_actors; ++i) {
    tdm::actor::ActorNodeOptions options;
    options.actor_id = i;
    options.run_id = run_id;
    options.seed = tdm::actor::ActorSeed(cli.config.seed, i);
    std::unique_ptr<tdm::actor::Env> env;
    tdm::wire::AuthBus* bridge_bus = nullptr;
    if (robot.use_bridge) {
      tdm::common::ExperimentConfig actor_config = cli.config;
      if (num_actors > 1) actor_config.robot.channel_prefix += "ARM" + std::to_string(i) + "_";
      auto robot_bus = tdm::wire::LcmBus::Create(robot.lcm_url.empty() ? "memq://" : robot.lcm_url, &bus_drops);
      if (!robot_bus.ok()) {
        log->error("robot bus: {}", robot_bus.status().ToString());
        return 1;
      }
      if (robot.lcm_url.empty()) {
        auto task = tdm::actor::TaskDefinition(cli.config.task.name);
        tdm::wire::AuthBus* sim_bus =
            node_bus("robot-sim-" + std::to_string(i), robot_bus->get(), tdm::wire::Role::kActor);
        tdm::actor::RobotSimOptions sim_options = tdm::actor::RobotSimOptionsFromConfig(actor_config.robot, run_id);
        sim_options.start_engaged = false;  // a simulated arm inside this run, with no operator to release it
        auto sim = task.ok() ? tdm::actor::RobotSim::Create(std::move(task).value(), sim_options, sim_bus)
                             : tdm::Result<std::unique_ptr<tdm::actor::RobotSim>>(task.status());
        if (!sim.ok()) {
          log->error("{}", sim.status().ToString());
          return tdm::common::kConfigErrorExitCode;
        }
        sim_bus->CountDropsInto((*sim)->mutable_drops());
        (*sim)->Start();
        robot_sims.push_back(std::move(sim).value());
      }
      bridge_bus = node_bus("bridge-" + std::to_string(i), robot_bus->get(), tdm::wire::Role::kActor);
      auto bridge =
          tdm::actor::HardwareBridgeEnv::Create(actor_config, run_id, "bridge-" + std::to_string(i), bridge_bus);
      if (!bridge.ok()) {
        log->error("{}", bridge.status().ToString());
        return tdm::common::kConfigErrorExitCode;
      }
      env = std::move(bridge).value();
      robot_buses.push_back(std::move(robot_bus).value());
    } else {
      auto mujoco = tdm::actor::MakeTask(cli.config.task);
      if (!mujoco.ok()) {
        log->error("{}", mujoco.status().ToString());
        return 1;
      }
      env = std::move(mujoco).value();
    }
    tdm::wire::AuthBus* actor_bus = node_bus("actor-" + std::to_string(i), bus->get(), tdm::wire::Role::kActor);
    auto actor = tdm::actor::ActorNode::Create(cli.config, options, std::move(env), actor_bus);
    if (!actor.ok()) {
      log->error("{}", actor.status().ToString());
      return 1;
    }
    actor_bus->CountDropsInto((*actor)->mutable_drops());
    if (bridge_bus != nullptr) bridge_bus->CountDropsInto((*actor)->mutable_drops());
    actors.push_back(std::move(actor).value());
  }
  // the planner service, when the actors explore through it
  std::unique_ptr<tdm::planner::PlannerNode> planner;
  if (cli.config.control.use_planner_service) {
    tdm::planner::PlannerNodeOptions options;
    options.run_id = run_id;
    tdm::wire::AuthBus* planner_bus = node_bus("planner-0", bus->get(), tdm::wire::Role::kPlanner);
    auto node = tdm::planner::PlannerNode::Create(cli.config, (*spec_env)->spec(), options, planner_bus);
    if (!node.ok()) {
      log->error("{}", node.status().ToString());
      return 1;
    }
    planner_bus->CountDropsInto((*node)->mutable_drops());
    planner = std::move(node).value();
  }
  log->info("tdm-run: learner + {} actor(s){}{} on {}, run {}", num_actors,
            robot.use_bridge ? (robot_sims.empty() ? " through robot bridges" : " driving in-process robot sims") : "",
            planner ? " + planner" : "", (*bus)->url(), run_id);

  // one thread pumps the bus and ticks every node
  std::vector<tdm::actor::ActorNode*> actor_ptrs;
  for (auto& actor : actors) actor_ptrs.push_back(actor.get());
  const tdm::Status status = tdm::apps::RunEmbedded(
      bus->get(), learner->get(), actor_ptrs, [] { return tdm::common::StopRequested(); },
      [&planner, &robot_sims] {
        if (planner) planner->Tick();
        for (auto& sim : robot_sims) sim->Tick();  // lock-step heartbeats
      });
  if (!status.ok()) {
    log->error("run failed: {}", status.ToString());
    return 1;
  }
  if (tdm::common::StopRequested() && !(*learner)->done()) (void)(*learner)->WriteCheckpointNow();
  const auto& rows = (*learner)->rows();
  if (!rows.empty()) {
    log->info("final distance {:.4f} +- {:.4f} at {} env steps; results in {}", rows.back().final_distance_mean,
              rows.back().final_distance_std, rows.back().env_steps, learner_options.run_dir);
  }
  for (auto& actor : actors) {
    for (const auto& [name, value] : actor->env_counters()) log->info("{}: {}", name, value);
  }
  return tdm::common::StopExitCode();  // 0 unless a signal stopped it
}
