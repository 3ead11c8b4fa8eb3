// tdm-run: a whole distributed run in one process. The learner and N actors are the same
// node code as tdm-learner / tdm-actor, over one LCM instance on the in-process memq://
// provider (or any URL given), pumped by one thread; the learner's update still uses both
// cores (learner.run.threads).
//   tdm-run --config FILE [--actors N] [--set ...]
// Exit codes: 0 done, 1 runtime failure, 2 bad config.

#include <filesystem>
#include <thread>

#include <spdlog/spdlog.h>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "actor/node/actor_node.h"
#include "common/log.h"
#include "common/proto/cli.h"
#include "common/stop_signal.h"
#include "common/proto/config_io.h"
#include "learner/node/embedded.h"
#include "learner/node/learner_node.h"
#include "lcmtypes/lcm_bus.h"
#include "planner/node/planner_node.h"

int main(int argc, char** argv) {
  auto parsed = tdm::common::ParseCommandLine(
      argc, argv, "tdm-run", "Learner and actors in one process over LCM memq:// (the embedded setup).",
      {{"--actors", "number of actors", "1"},
       {"--lcm-url", "LCM provider URL", "memq://"},
       {"--run-id", "run id on the wire (default: run.name)", ""}},
      tdm::actor::TaskNames());
  if (std::holds_alternative<int>(parsed)) return std::get<int>(parsed);
  auto& cli = std::get<tdm::common::CliResult>(parsed);
  tdm::common::InstallStopSignalHandlers();
  tdm::actor::InstallMujocoLogHandlers();
  auto log = tdm::common::Logger("tdm-run");
  const int num_actors = std::atoi(cli.flags["--actors"].c_str());
  if (num_actors < 1 || num_actors > 64) {
    log->error("--actors: {} (expected 1..64)", cli.flags["--actors"]);
    return tdm::common::kConfigErrorExitCode;
  }
  const std::string run_id = cli.flags["--run-id"].empty() ? cli.config.run.name : cli.flags["--run-id"];

  tdm::common::DropCounters bus_drops;
  auto bus = tdm::wire::LcmBus::Create(cli.flags["--lcm-url"], &bus_drops);
  if (!bus.ok()) {
    log->error("{}", bus.status().ToString());
    return 1;
  }
  // the learner
  tdm::learner::LearnerNodeOptions learner_options;
  learner_options.run_id = run_id;
  learner_options.run_dir = (std::filesystem::path(cli.config.run.output_dir) / cli.config.run.name).string();
  learner_options.config_text = cli.config_text;
  auto spec_env = tdm::actor::MakeTask(cli.config.task.name, cli.config.task.horizon);
  auto eval_env = tdm::actor::MakeTask(cli.config.task.name, cli.config.task.horizon);
  if (!spec_env.ok() || !eval_env.ok()) {
    log->error("{}", (spec_env.ok() ? eval_env.status() : spec_env.status()).ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  auto learner = tdm::learner::LearnerNode::Create(cli.config, (*spec_env)->spec(), learner_options,
                                                   std::move(eval_env).value(), bus->get());
  if (!learner.ok()) {
    log->error("{}", learner.status().ToString());
    return 1;
  }
  // the actors
  std::vector<std::unique_ptr<tdm::actor::ActorNode>> actors;
  for (int i = 0; i < num_actors; ++i) {
    tdm::actor::ActorNodeOptions options;
    options.actor_id = i;
    options.run_id = run_id;
    options.seed = cli.config.seed * 1000003ULL + 7919ULL * (i + 1);
    auto env = tdm::actor::MakeTask(cli.config.task.name, cli.config.task.horizon);
    if (!env.ok()) {
      log->error("{}", env.status().ToString());
      return 1;
    }
    auto actor = tdm::actor::ActorNode::Create(cli.config, options, std::move(env).value(), bus->get());
    if (!actor.ok()) {
      log->error("{}", actor.status().ToString());
      return 1;
    }
    actors.push_back(std::move(actor).value());
  }
  // the planner service, when the actors explore through it
  std::unique_ptr<tdm::planner::PlannerNode> planner;
  if (cli.config.control.use_planner_service) {
    tdm::planner::PlannerNodeOptions options;
    options.run_id = run_id;
    auto node = tdm::planner::PlannerNode::Create(cli.config, (*spec_env)->spec(), options, bus->get());
    if (!node.ok()) {
      log->error("{}", node.status().ToString());
      return 1;
    }
    planner = std::move(node).value();
  }
  log->info("tdm-run: learner + {} actor(s){} on {}, run {}", num_actors, planner ? " + planner" : "", (*bus)->url(),
            run_id);

  // one thread pumps the bus and ticks every node
  std::vector<tdm::actor::ActorNode*> actor_ptrs;
  for (auto& actor : actors) actor_ptrs.push_back(actor.get());
  const tdm::Status status =
      tdm::learner::RunEmbedded(bus->get(), learner->get(), actor_ptrs, [] { return tdm::common::StopRequested(); },
                                [&planner] {
                                  if (planner) planner->Tick();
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
  return 0;
}
