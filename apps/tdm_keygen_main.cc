// tdm-keygen: writes a new key for the wire's message authentication (lcmtypes/auth_bus.h).
//   tdm-keygen FILE      32 random bytes, mode 600; refuses to overwrite an existing file
// Exit codes: 0 written, 1 cannot write, 2 bad arguments or the file exists.
#include <cstdio>
#include <string>

#include "lcmtypes/auth_bus.h"

int main(int argc, char** argv) {
  const std::string arg = argc == 2 ? argv[1] : "";
  if (arg == "--version") {
    std::printf("tdm-keygen %s\n", TDM_VERSION);
    return 0;
  }
  if (arg == "--help" || arg == "-h") {
    std::printf(
        "usage: tdm-keygen FILE\nWrites a new 32-byte random key (mode 600) for --key or --robot-key.\n"
        "Give the run key to every node of the run, the robot key only to the bridge, tdm-robot-sim and\n"
        "tdm-estop. An existing file is never overwritten.\n");
    return 0;
  }
  if (arg.empty() || arg[0] == '-') {
    std::fprintf(stderr, "tdm-keygen: %s\nusage: tdm-keygen FILE\n",
                 argc != 2 ? "expected exactly one argument, the key file to write" : ("unknown flag " + arg).c_str());
    return 2;
  }
  const tdm::Status written = tdm::wire::WriteNewKeyFile(arg);
  if (!written.ok()) {
    std::fprintf(stderr, "tdm-keygen: %s\n", written.ToString().c_str());
    return written.code() == tdm::StatusCode::kFailedPrecondition ? 2 : 1;
  }
  std::printf("%s\n", arg.c_str());
  return 0;
}
