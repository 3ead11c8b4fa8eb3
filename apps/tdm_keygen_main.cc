// tdm-keygen: writes a new key for the wire's message authentication (lcmtypes/auth_bus.h).
//   tdm-keygen FILE      32 random bytes, mode 600; refuses to overwrite an existing file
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
      "Writes a new 32-byte random key (mode 600) for --key or --robot-key. Give the run key to every node of\n"
      "the run, the robot key only to the bridge, tdm-robot-sim and tdm-estop. An existing file is never "
      "overwritten.",
      {}, &files, "FILE");
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  if (files.size() != 1) {
    std::fprintf(stderr, "tdm-keygen: %zu arguments (expected exactly one, the key file to write; see --help)\n",
                 files.size());
    return 2;
  }
  const std::string& arg = files[0];
  const tdm::Status written = tdm::wire::WriteNewKeyFile(arg);
  if (!written.ok()) {
    std::fprintf(stderr, "tdm-keygen: %s\n", written.ToString().c_str());
    return written.code() == tdm::StatusCode::kFailedPrecondition ? 2 : 1;
  }
  std::printf("%s\n", arg.c_str());
  return 0;
}
