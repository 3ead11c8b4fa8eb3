#pragma once
// Every LCM channel name, in one place. A run may put a prefix in front of all of them
// (config / --channel-prefix) so runs sharing a multicast group stay apart.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace tdm::wire {

inline constexpr const char* kTransitionsChannel = "TDM_TRANSITIONS";
inline constexpr const char* kWeightsChannel = "TDM_WEIGHTS";
inline constexpr const char* kControlChannel = "TDM_CONTROL";
// every node's stats go on its own channel, TDM_STATS_<sender> (StatsChannel), so lcm-spy plots
// one node per row; tdm-monitor and tools subscribe to the prefix
inline constexpr const char* kStatsChannel = "TDM_STATS_";
inline constexpr const char* kPlanRequestChannel = "TDM_PLAN_REQUEST";
inline constexpr const char* kPlanReplyChannel = "TDM_PLAN_REPLY";
// TDM_STATS_<sender>, the sender's characters outside [A-Za-z0-9_] as '_' ("actor-0" ->
// TDM_STATS_actor_0), so the name is one lcm-spy and LCM's regexes take as it is
// The characters a channel name may hold without quoting in LCM's regexes.
inline bool IsChannelWordChar(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
}

inline std::string StatsChannel(const std::string& sender) {
  std::string channel = kStatsChannel;
  for (char c : sender) channel += IsChannelWordChar(c) ? c : '_';
  return channel;
}

// robot channels take the robot prefix (Drake iiwa/Franka style), e.g. "ARM0_ROBOT_COMMAND"
inline constexpr const char* kRobotCommandChannel = "ROBOT_COMMAND";
inline constexpr const char* kRobotStatusChannel = "ROBOT_STATUS";
inline constexpr const char* kRobotEstopChannel = "ROBOT_ESTOP";

// The largest message an honest node sends on `channel` (prefix and all), trailer included:
// weights chunks are under 64 KB, robot messages and plans a few KB, control and stats bounded
// by their tables; transition batches hold at most 200 transitions (ActorNodeOptions). A bigger datagram is dropped as
// "oversize" before anything else is done with it (authentication would hash it all).
inline std::optional<size_t> KnownMaxMessageBytes(std::string_view channel) {
  auto has = [&](const char* name) { return channel.find(name) != std::string_view::npos; };
  if (has(kTransitionsChannel)) return size_t{4} << 20;  // 200 transitions of 1 KB (the ants) is 200 kB
  if (has(kWeightsChannel)) return size_t{80} << 10;
  if (has(kControlChannel) || has(kStatsChannel)) return size_t{1} << 20;
  if (has(kPlanRequestChannel) || has(kPlanReplyChannel)) return size_t{256} << 10;
  if (has("ROBOT_")) return size_t{64} << 10;
  return std::nullopt;  // a channel of someone else's
}
inline size_t MaxMessageBytes(std::string_view channel) {
  return KnownMaxMessageBytes(channel).value_or(size_t{16} << 20);  // else LCM's own bound applies
}

}  // namespace tdm::wire
