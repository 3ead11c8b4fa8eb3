#pragma once
// Every LCM channel name, in one place. A run may put a prefix in front of all of them
// (config / --channel-prefix) so runs sharing a multicast group stay apart.

namespace tdm::wire {

inline constexpr const char* kTransitionsChannel = "TDM_TRANSITIONS";
inline constexpr const char* kWeightsChannel = "TDM_WEIGHTS";
inline constexpr const char* kControlChannel = "TDM_CONTROL";
inline constexpr const char* kStatsChannel = "TDM_STATS";
inline constexpr const char* kPlanRequestChannel = "TDM_PLAN_REQUEST";
inline constexpr const char* kPlanReplyChannel = "TDM_PLAN_REPLY";
// robot channels take the robot prefix (Drake iiwa/Franka style), e.g. "ARM0_ROBOT_COMMAND"
inline constexpr const char* kRobotCommandChannel = "ROBOT_COMMAND";
inline constexpr const char* kRobotStatusChannel = "ROBOT_STATUS";
inline constexpr const char* kRobotEstopChannel = "ROBOT_ESTOP";

}  // namespace tdm::wire
