#include "common/drop_counters.h"

#include <spdlog/spdlog.h>

#include "common/log.h"

namespace tdm::common {

void DropCounters::Count(const std::string& channel, const std::string& reason, const std::string& detail) {
  bool first = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    int64_t& n = counts_[{channel, reason}];
    first = n == 0;
    ++n;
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
