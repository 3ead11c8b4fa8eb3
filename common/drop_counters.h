#pragma once
// DropCounters: every rejected message, sample or update is counted here by
// (channel, reason), so nothing is lost silently. The first occurrence of
// each key is logged at warn level with its detail; Summary() gives a line for periodic
// logs; Snapshot() feeds lcmt_node_stats. Thread-safe.
// Bounded: at most kMaxKeys distinct (channel, reason) keys are kept by name. Past that, a
// drop on a channel not yet named counts under (kOtherChannels, reason), so a flood of random
// channel names cannot grow the counters (or the stats message that carries them).

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace tdm::common {

class DropCounters {
 public:
  struct Entry {
    std::string channel;
    std::string reason;
    int64_t count = 0;
  };

  static constexpr size_t kMaxKeys = 256;
  static constexpr const char* kOtherChannels = "<other channels>";

  // Counts one drop. `detail` is logged the first time this (channel, reason) is seen.
  void Count(const std::string& channel, const std::string& reason, const std::string& detail);

  int64_t Get(const std::string& channel, const std::string& reason) const;
  int64_t Total() const;
  std::vector<Entry> Snapshot() const;  // sorted by channel, then reason
  // "TDM_TRANSITIONS/dims=3 TDM_WEIGHTS/stale=1", or "" when nothing was dropped.
  std::string Summary() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, int64_t> counts_;  // guarded by mutex_
};

}  // namespace tdm::common
