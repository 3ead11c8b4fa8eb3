#include "apps/embedded.h"

namespace tdm::apps {

Status RunEmbedded(common::Bus* bus, learner::LearnerNode* learner, const std::vector<actor::ActorNode*>& actors,
                   const std::function<bool()>& interrupted, const std::function<void()>& before_tick) {
  while (!interrupted()) {
    bool all_waiting = true;
    for (actor::ActorNode* actor : actors) all_waiting = all_waiting && (actor->waiting() || actor->stopped());
    const bool idle = all_waiting && !learner->busy();
    const Result<int> handled = bus->HandleFor(std::chrono::milliseconds(idle ? 1 : 0));
    if (!handled.ok()) {
      if (interrupted()) break;  // the stop signal cut the wait short: stop as asked
      return handled.status();
    }
    if (before_tick) before_tick();
    TDM_RETURN_IF_ERROR(learner->Tick());
    for (actor::ActorNode* actor : actors) TDM_RETURN_IF_ERROR(actor->Tick());
    bool all_stopped = true;
    for (actor::ActorNode* actor : actors) all_stopped = all_stopped && actor->stopped();
    if (learner->done() && all_stopped) break;
  }
  return OkStatus();
}

}  // namespace tdm::apps
