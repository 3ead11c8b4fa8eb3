#include "common/bus.h"

#include <thread>

namespace tdm::common {

Status InMemoryBus::Publish(std::string_view channel, const std::vector<uint8_t>& bytes) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  queue_.emplace_back(std::string(channel), bytes);
  return OkStatus();
}

Result<Subscription> InMemoryBus::Add(std::string_view channel, bool prefix, Handler handler) {
  if (!handler) return InvalidArgumentError("InMemoryBus: empty handler for " + std::string(channel));
  std::lock_guard<std::mutex> lock(state_->mutex);
  const uint64_t id = state_->next_id++;
  state_->entries[id] = Entry{std::string(channel), prefix, std::make_shared<Handler>(std::move(handler))};
  std::weak_ptr<State> weak = state_;
  return Subscription([weak, id] {
    if (std::shared_ptr<State> state = weak.lock()) {
      std::lock_guard<std::mutex> lock(state->mutex);
      state->entries.erase(id);
    }
  });
}

Result<Subscription> InMemoryBus::Subscribe(std::string_view channel, Handler handler) {
  return Add(channel, /*prefix=*/false, std::move(handler));
}

Result<Subscription> InMemoryBus::SubscribePrefix(std::string_view prefix, Handler handler) {
  return Add(prefix, /*prefix=*/true, std::move(handler));
}

Result<int> InMemoryBus::HandleFor(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int handled = 0;
  for (;;) {
    std::pair<std::string, std::vector<uint8_t>> message;
    std::vector<std::pair<uint64_t, std::shared_ptr<Handler>>> targets;
    {
      std::lock_guard<std::mutex> lock(state_->mutex);
      if (queue_.empty()) {
        if (handled > 0 || std::chrono::steady_clock::now() >= deadline) return handled;
      } else {
        message = std::move(queue_.front());
        queue_.pop_front();
        for (const auto& [id, entry] : state_->entries) {
          const bool match = entry.prefix ? message.first.rfind(entry.channel, 0) == 0 : message.first == entry.channel;
          if (match) targets.emplace_back(id, entry.handler);
        }
      }
    }
    if (targets.empty() && message.first.empty()) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      continue;
    }
    for (const auto& [id, handler] : targets) {
      {  // one cancelled by an earlier handler of this message is not called
        std::lock_guard<std::mutex> lock(state_->mutex);
        if (state_->entries.count(id) == 0) continue;
      }
      (*handler)(message.first, message.second.data(), message.second.size());
    }
    ++handled;
  }
}

}  // namespace tdm::common
