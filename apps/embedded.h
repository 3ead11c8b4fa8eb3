#pragma once
// The embedded run loop shared by tdm-run and the integration tests: one thread pumps the
// bus and ticks the learner and every actor until the learner is done and every actor has
// heard the stop, `interrupted()` turns true, or a node fails.

#include <functional>
#include <memory>
#include <vector>

#include "actor/node/actor_node.h"
#include "common/bus.h"
#include "common/status.h"
#include "learner/node/learner_node.h"

namespace tdm::apps {

// `before_tick`, when set, runs once per iteration before the nodes tick (tests inject
// faults there). Returns the first node error.
Status RunEmbedded(common::Bus* bus, learner::LearnerNode* learner, const std::vector<actor::ActorNode*>& actors,
                   const std::function<bool()>& interrupted, const std::function<void()>& before_tick = nullptr);

}  // namespace tdm::apps
