// tdm-keygen: writes a new key for the wire's message authentication (lcmtypes/auth_bus.h).
//   tdm-keygen FILE                              the run key: 32 random bytes, mode 600
//   tdm-keygen --role ROLE --from RUN_KEY FILE   a role key file (actor or planner) from it
// An existing file is never overwritten.
// Exit codes: 0 written, 1 cannot write, 2 bad arguments or the file exists.
#include <cstdio>
#include <string>
#include <variant>
#include <vector>

#include "common/proto/cli.h"
#include "lcmtypes/auth_bus.h"

int main(int argc, char** argv) {
  std::vector<std::string> files;
  auto parsed = tdm::common::ParseFlags(
      argc, argv, "tdm-keygen",
      "Writes a new key file (mode 600) for --key or --robot-key; an existing file is never overwritten.\n"
      "  tdm-keygen FILE                             a run key (32 random bytes): the learner's; it can sign as\n"
      "                                              any role. Give it to no other host.\n"
      "  tdm-keygen --role actor --from RUN_KEY FILE   a role key file for actor (or planner) hosts: they can\n"
      "                                              publish only their role's messages (transitions and plan\n"
      "                                              requests, or plan replies) and check everyone's.\n"
      "The robot key (tdm-keygen FILE as well) goes only to the bridge, tdm-robot-sim and tdm-estop.",
      {{"--role", "write a role key file for this role (actor or planner) instead of a new run key", ""},
       {"--from", "the run key the role key file is derived from (with --role)", ""}},
      &files, "FILE");
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const auto& flags = std::get<std::map<std::string, std::string>>(parsed);
  if (files.size() != 1) {
    std::fprintf(stderr, "tdm-keygen: %zu arguments (expected exactly one, the key file to write; see --help)\n",
                 files.size());
    return 2;
  }
  const std::string& path = files[0];
  const std::string role_name = flags.at("--role"), from = flags.at("--from");
  tdm::Status written;
  if (role_name.empty()) {
    if (!from.empty()) {
      std::fprintf(stderr, "tdm-keygen: --from %s without --role (expected both or neither)\n", from.c_str());
      return 2;
    }
    written = tdm::wire::WriteNewKeyFile(path);
  } else {
    const std::optional<tdm::wire::Role> role = tdm::wire::RoleFromName(role_name);
    if (!role || *role == tdm::wire::Role::kLearner) {
      std::fprintf(stderr, "tdm-keygen: --role %s (expected actor or planner; the learner holds the run key itself)\n",
                   role_name.c_str());
      return 2;
    }
    if (from.empty()) {
      std::fprintf(stderr, "tdm-keygen: --role %s without --from RUN_KEY (expected the run key to derive from)\n",
                   role_name.c_str());
      return 2;
    }
    auto run_key = tdm::wire::ReadKeyFile(from);
    if (!run_key.ok()) {
      std::fprintf(stderr, "tdm-keygen: --from: %s\n", run_key.status().ToString().c_str());
      return 2;
    }
    written = tdm::wire::WriteRoleKeyFile(path, tdm::wire::DeriveRoleKey(*run_key, *role));
  }
  if (!written.ok()) {
    std::fprintf(stderr, "tdm-keygen: %s\n", written.ToString().c_str());
    return written.code() == tdm::StatusCode::kFailedPrecondition ? 2 : 1;
  }
  std::printf("%s\n", path.c_str());
  return 0;
}
