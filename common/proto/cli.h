#pragma once
// The command line every tdm binary shares: --config FILE (repeatable: overlays), --set
// path=value (repeatable), --log-level LEVEL, --print-config, plus binary-specific flags
// declared by the caller; ParseFlags is the same without a config. Parses argv,
// loads and validates the config; on any problem prints it with the usage and returns
// the exit code to use (2), so mains stay a few lines long.

#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "common/config.h"
#include "common/status.h"

namespace tdm::common {

struct CliFlag {
  std::string name;  // "--actors"
  std::string help;  // one line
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

// The same for a tool that takes no config (tdm-eval, tdm-monitor): --help, --version,
// --log-level and the declared flags; every declared flag is in the map, given or default.
// With `positional`, words that are not flags are collected there in order (the usage line
// shows them as `positional_usage`, e.g. "FILE"); without, they are errors.
std::variant<std::map<std::string, std::string>, int> ParseFlags(int argc, char** argv, const std::string& program,
                                                                 const std::string& summary,
                                                                 const std::vector<CliFlag>& flags,
                                                                 std::vector<std::string>* positional = nullptr,
                                                                 const std::string& positional_usage = "",
                                                                 std::vector<std::string>* overrides = nullptr);
// (with `overrides`: --set PATH=VALUE may be given any number of times, collected in order,
// for a tool that applies them to a config of its own, e.g. tdm-eval to the run's)

// A flag's value as a number: the whole text, else InvalidArgument naming the flag, the value
// and what was expected ("--episodes: '5x' (expected an integer)"). No range check (FlagIntegerIn).
Result<int64_t> FlagInteger(const std::map<std::string, std::string>& flags, const std::string& name);
Result<uint64_t> FlagUnsigned(const std::map<std::string, std::string>& flags, const std::string& name);
Result<double> FlagNumber(const std::map<std::string, std::string>& flags, const std::string& name);
// The same, in [lo, hi] (both inclusive): else InvalidArgument naming the flag, the value and
// the range ("--actor-id: 70000 (expected an integer in [0, 1023])").
Result<int64_t> FlagIntegerIn(const std::map<std::string, std::string>& flags, const std::string& name, int64_t lo,
                              int64_t hi);
Result<double> FlagNumberIn(const std::map<std::string, std::string>& flags, const std::string& name, double lo,
                            double hi);

}  // namespace tdm::common
