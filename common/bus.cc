#include "common/bus.h"

#include <thread>

namespace tdm::common {

Status InMemoryBus::Publish(std::string_view channel, const std::vector<uint8_t>& bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  queue_.emplace_back(std::string(channel), bytes);
  return OkStatus();
}

Status InMemoryBus::Subscribe(std::string_view channel, Handler handler) {
  std::lock_guard<std::mutex> lock(mutex_);
  handlers_.emplace(std::string(channel), std::move(handler));
  return OkStatus();
}

Status InMemoryBus::SubscribePrefix(std::string_view prefix, Handler handler) {
  std::lock_guard<std::mutex> lock(mutex_);
  prefix_handlers_.emplace_back(std::string(prefix), std::move(handler));
  return OkStatus();
}

Result<int> InMemoryBus::HandleFor(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int handled = 0;
  for (;;) {
    std::pair<std::string, std::vector<uint8_t>> message;
    std::vector<Handler> targets;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (queue_.empty()) {
        if (handled > 0 || std::chrono::steady_clock::now() >= deadline) return handled;
      } else {
        message = std::move(queue_.front());
        queue_.pop_front();
        auto range = handlers_.equal_range(message.first);
        for (auto it = range.first; it != range.second; ++it) targets.push_back(it->second);
        for (const auto& [prefix, handler] : prefix_handlers_) {
          if (message.first.rfind(prefix, 0) == 0) targets.push_back(handler);
        }
      }
    }
    if (targets.empty() && message.first.empty()) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      continue;
    }
    for (const Handler& h : targets) h(message.first, message.second.data(), message.second.size());
    ++handled;
  }
}

}  // namespace tdm::common
