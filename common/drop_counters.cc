#include "common/drop_counters.h"

#include <spdlog/spdlog.h>

#include "common/log.h"

namespace tdm::common {

void DropCounters::Count(const std::string& channel, const std::string& reason, const std::string& detail) {
  bool first = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = counts_.find({channel, reason});
    if (it == counts_.end() && counts_.size() >= kMaxKeys) it = counts_.try_emplace({kOtherChannels, reason}, 0).first;
    if (it == counts_.end()) it = counts_.emplace(std::make_pair(channel, reason), 0).first;
    first = it->second == 0;
    ++it->second;
  }
  if (first) Logger("drops")->warn("dropped on {} ({}): {} [counted from now on]", channel, reason, detail);
}

int64_t DropCounters::Get(const std::string& channel, const std::string& reason) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = counts_.find({channel, reason});
  return it == counts_.end() ? 0 : it->second;
}

int64_t DropCounters::Total() const {
  std::lock_guard<std::mutex> lock(mutex_);
  int64_t total = 0;
  for (const auto& [key, n] : counts_) total += n;
  return total;
}

std::vector<DropCounters::Entry> DropCounters::Snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<Entry> entries;
  for (const auto& [key, n] : counts_) entries.push_back(Entry{key.first, key.second, n});
  return entries;
}

std::string DropCounters::Summary() const {
  std::string out;
  for (const Entry& e : Snapshot()) {
    if (!out.empty()) out += ' ';
    out += e.channel + "/" + e.reason + "=" + std::to_string(e.count);
  }
  return out;
}

}  // namespace tdm::common
