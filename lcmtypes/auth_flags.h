#pragma once
// The command-line side of the signed bus: the flags every node takes (--key FILE, --robot-key
// FILE, --insecure) and the AuthOptions they make (lcmtypes/auth_bus.h).

#include <map>
#include <string>
#include <vector>

#include "common/proto/cli.h"
#include "common/status.h"
#include "lcmtypes/auth_bus.h"

namespace tdm::wire {

// The flags every node takes for this: --key FILE, --robot-key FILE, --insecure.
std::vector<common::CliFlag> AuthCliFlags(bool robot_key_flag);
// `flags` followed by AuthCliFlags(robot_key_flag).
std::vector<common::CliFlag> WithAuthFlags(std::vector<common::CliFlag> flags, bool robot_key_flag);
// AuthOptions from those flags. InvalidArgument (exit 2) when a key the node needs is missing
// and --insecure is not given (`binary` names the binary in the message), when --insecure is
// given with a key, when a key file is bad, or when --key is a role key file of another role
// than `role` (the learner needs the run key itself). `need_run_key`: the node talks on TDM_*
// channels; `need_robot_key`: on robot channels.
Result<AuthOptions> AuthOptionsFromFlags(const std::map<std::string, std::string>& flags, const std::string& binary,
                                         Role role, bool need_run_key, bool need_robot_key);

}  // namespace tdm::wire
