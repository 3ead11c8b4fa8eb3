#include "lcmtypes/auth_flags.h"

#include <fmt/format.h>

namespace tdm::wire {

std::vector<common::CliFlag> AuthCliFlags(bool robot_key_flag) {
  std::vector<common::CliFlag> flags = {
      {"--key",
       "key file (mode 600) authenticating every TDM_* message: the run key (32 bytes, any role), or this "
       "role's key file (tdm-keygen --role)",
       ""},
      {"--insecure", "run without keys: messages are neither signed nor checked (said in every stats message)", "",
       true}};
  if (robot_key_flag) {
    flags.push_back({"--robot-key", "robot key file authenticating the robot channels (commands, status, e-stop)", ""});
  }
  return flags;
}

std::vector<common::CliFlag> WithAuthFlags(std::vector<common::CliFlag> flags, bool robot_key_flag) {
  for (common::CliFlag& flag : AuthCliFlags(robot_key_flag)) flags.push_back(std::move(flag));
  return flags;
}

Result<AuthOptions> AuthOptionsFromFlags(const std::map<std::string, std::string>& flags, const std::string& binary,
                                         Role node_role, bool need_run_key, bool need_robot_key) {
  const std::string& role = binary;
  auto get = [&flags](const char* name) {
    auto it = flags.find(name);
    return it == flags.end() ? std::string() : it->second;
  };
  AuthOptions options;
  options.role = node_role;
  options.insecure = get("--insecure") == "true";
  const std::string key = get("--key"), robot_key = get("--robot-key");
  if (options.insecure) {
    if (!key.empty() || !robot_key.empty()) {
      return InvalidArgumentError(role + ": --insecure with a key (expected one or the other)");
    }
    return options;
  }
  if (need_run_key && key.empty()) {
    return InvalidArgumentError(role +
                                ": --key: none given (expected --key FILE with the run's 32-byte key, as "
                                "launch.sh makes in its log folder, or tdm-keygen FILE; or --insecure to run "
                                "unauthenticated)");
  }
  if (!key.empty()) {
    TDM_ASSIGN_OR_RETURN(NodeKey node_key, ReadNodeKeyFile(key));
    options.run_key = node_key.run_key;
    options.role_key = node_key.role_key;
    if (node_key.role_key && node_key.role_key->role != node_role) {
      return InvalidArgumentError(fmt::format(
          "{}: --key {} holds the {} role's key (expected the run key or the {} role's key file: a role key "
          "signs as its own role only)",
          role, key, RoleName(node_key.role_key->role), RoleName(node_role)));
    }
  }
  if (need_robot_key && robot_key.empty()) {
    return InvalidArgumentError(role +
                                ": --robot-key: none given (expected --robot-key FILE: the robot channels "
                                "take their own key, held by the bridge, tdm-robot-sim and tdm-estop; or "
                                "--insecure)");
  }
  if (!robot_key.empty()) {
    TDM_ASSIGN_OR_RETURN(AuthKey robot, ReadKeyFile(robot_key));
    options.robot_key = robot;
  }
  return options;
}

}  // namespace tdm::wire
