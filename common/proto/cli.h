#pragma once
// The command line every tdm binary shares: --config FILE, --set path=value (repeatable),
// --log-level LEVEL, plus binary-specific flags declared by the caller. Parses argv,
// loads and validates the config; on any problem prints it with the usage and returns
// the exit code to use (2), so mains stay a few lines long.

#include <map>
#include <optional>
#include <variant>
#include <string>
#include <vector>

#include "common/config.h"

namespace tdm::common {

struct CliFlag {
  std::string name;      // "--actors"
  std::string help;      // one line
  std::string default_value;
  bool is_switch = false;  // takes no value ("true" when given)
};

struct CliResult {
  ExperimentConfig config;
  std::string config_text;                   // the resolved config (ToText)
  std::map<std::string, std::string> flags;  // every declared flag, given or default
};

// Parses the command line. Returns the parsed result, or the process exit code when the
// program should exit now (0 after --help, 2 on an error, already reported on stderr).
std::variant<CliResult, int> ParseCommandLine(int argc, char** argv, const std::string& program,
                                              const std::string& summary, const std::vector<CliFlag>& flags,
                                              const std::vector<std::string>& known_tasks);

}  // namespace tdm::common
