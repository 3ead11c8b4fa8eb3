#include "common/proto/cli.h"

#include <cstdio>
#include <sstream>
#include <type_traits>

#include <fmt/format.h>

#include <spdlog/spdlog.h>

#include "common/check.h"
#include "common/log.h"
#include "common/proto/config_io.h"

namespace tdm::common {

namespace {

// argv against the shared flags and the declared ones; `with_config` adds --config, --set
// and --print-config. Returns the exit code when the program should exit now.
struct Parsed {
  std::map<std::string, std::string> flags;
  std::vector<std::string> config_paths, overrides;
  bool print_config = false;
};

std::variant<Parsed, int> ParseArgs(int argc, char** argv, const std::string& program, const std::string& summary,
                                    const std::vector<CliFlag>& flags, bool with_config,
                                    std::vector<std::string>* positional = nullptr,
                                    const std::string& positional_usage = "", bool with_overrides = false) {
  std::string usage = "usage: " + program + (positional_usage.empty() ? "" : " " + positional_usage) +
                      (with_config      ? " --config FILE [--config FILE]... [--set field.path=value]... [options]\n"
                       : with_overrides ? " [--set field.path=value]... [options]\n"
                                        : " [options]\n") +
                      summary + "\n";
  if (with_config) {
    usage +=
        "  --config FILE      experiment config, protobuf text format (deploy/configs/*.pbtxt); again\n"
        "                     to overlay another file (deploy/configs/algorithms/*.pbtxt) on it\n"
        "  --set PATH=VALUE   override one config field, e.g. --set run.env_steps=2000\n"
        "  --print-config     print the resolved config (every field) and exit\n";
  }
  if (with_overrides)
    usage += "  --set PATH=VALUE   override one field of the config the tool works on (again for more)\n";
  usage += "  --log-level LEVEL  trace, debug, info (default; or $TDM_LOG_LEVEL), warn, error\n";
  for (const CliFlag& f : flags) {
    usage += "  " + f.name + (f.is_switch ? "" : " VALUE") + "  " + f.help +
             (f.default_value.empty() ? "" : " (default " + f.default_value + ")") + "\n";
  }
  Parsed parsed;
  for (const CliFlag& f : flags) parsed.flags[f.name] = f.default_value;
  std::string log_level;
  const auto fail = [&](const std::string& message) {
    std::fprintf(stderr, "%s: %s\n%s", program.c_str(), message.c_str(), usage.c_str());
    return std::variant<Parsed, int>(kConfigErrorExitCode);
  };
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--help" || arg == "-h") {
      std::fputs(usage.c_str(), stdout);
      return 0;
    }
    if (arg == "--version") {
      std::printf("%s %s\n", program.c_str(), TDM_VERSION);
      return 0;
    }
    if (with_config && arg == "--print-config") {
      parsed.print_config = true;
      continue;
    }
    if (with_config && arg == "--config" && has_value) {
      parsed.config_paths.emplace_back(argv[++i]);
      continue;
    }
    if ((with_config || with_overrides) && arg == "--set" && has_value) {
      parsed.overrides.emplace_back(argv[++i]);
      continue;
    }
    if (arg == "--log-level" && has_value) {
      log_level = argv[++i];
      continue;
    }
    bool known = false;
    for (const CliFlag& f : flags) {
      if (arg != f.name) continue;
      known = true;
      if (f.is_switch) {
        parsed.flags[f.name] = "true";
      } else if (has_value) {
        parsed.flags[f.name] = argv[++i];
      } else {
        return fail("flag " + arg + " needs a value");
      }
    }
    if (!known && positional != nullptr && arg.rfind("-", 0) != 0) {
      positional->push_back(arg);
      continue;
    }
    if (!known) return fail("unknown or incomplete argument '" + arg + "'");
  }
  if (!InitLogging(log_level))
    return fail("--log-level '" + log_level + "' is not a level (expected trace..critical, off)");
  if (with_config && parsed.config_paths.empty()) return fail("--config is required");
  return parsed;
}

template <typename T>
Result<T> FlagValue(const std::map<std::string, std::string>& flags, const std::string& name, const char* expected) {
  const auto it = flags.find(name);
  TDM_CHECK(it != flags.end(), "flag {} was not declared", name);
  const std::string& text = it->second;
  std::istringstream in(text);
  T value{};
  in >> value;
  // the whole text: "5x", "" and "abc" are refused (std::atoi read them as 5, 0 and 0)
  if (text.empty() || in.fail() || !in.eof() || (std::is_unsigned_v<T> && text[0] == '-')) {
    return InvalidArgumentError(fmt::format("{}: '{}' (expected {})", name, text, expected));
  }
  return value;
}

}  // namespace

std::variant<std::map<std::string, std::string>, int> ParseFlags(
    int argc, char** argv, const std::string& program, const std::string& summary, const std::vector<CliFlag>& flags,
    std::vector<std::string>* positional, const std::string& positional_usage, std::vector<std::string>* overrides) {
  auto parsed = ParseArgs(argc, argv, program, summary, flags, /*with_config=*/false, positional, positional_usage,
                          /*with_overrides=*/overrides != nullptr);
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  if (overrides != nullptr) *overrides = std::get<Parsed>(parsed).overrides;
  return std::move(std::get<Parsed>(parsed).flags);
}

Result<int64_t> FlagInteger(const std::map<std::string, std::string>& flags, const std::string& name) {
  return FlagValue<int64_t>(flags, name, "an integer");
}
Result<uint64_t> FlagUnsigned(const std::map<std::string, std::string>& flags, const std::string& name) {
  return FlagValue<uint64_t>(flags, name, "an integer >= 0");
}
Result<double> FlagNumber(const std::map<std::string, std::string>& flags, const std::string& name) {
  return FlagValue<double>(flags, name, "a number");
}
Result<int64_t> FlagIntegerIn(const std::map<std::string, std::string>& flags, const std::string& name, int64_t lo,
                              int64_t hi) {
  TDM_ASSIGN_OR_RETURN(int64_t value, FlagInteger(flags, name));
  if (value < lo || value > hi)
    return InvalidArgumentError(fmt::format("{}: {} (expected an integer in [{}, {}])", name, value, lo, hi));
  return value;
}
Result<double> FlagNumberIn(const std::map<std::string, std::string>& flags, const std::string& name, double lo,
                            double hi) {
  TDM_ASSIGN_OR_RETURN(double value, FlagNumber(flags, name));
  if (!(value >= lo && value <= hi))
    return InvalidArgumentError(fmt::format("{}: {} (expected a number in [{}, {}])", name, value, lo, hi));
  return value;
}

std::variant<CliResult, int> ParseCommandLine(int argc, char** argv, const std::string& program,
                                              const std::string& summary, const std::vector<CliFlag>& flags,
                                              const std::vector<std::string>& known_tasks) {
  auto args = ParseArgs(argc, argv, program, summary, flags, /*with_config=*/true);
  if (const int* code = std::get_if<int>(&args)) return *code;
  Parsed& parsed = std::get<Parsed>(args);
  CliResult result;
  result.flags = std::move(parsed.flags);
  auto config = LoadConfigFiles(parsed.config_paths, parsed.overrides, known_tasks);
  if (!config.ok()) {
    Logger(program)->error("{}", config.status().ToString());
    return kConfigErrorExitCode;
  }
  result.config = std::move(config).value();
  result.config_text = ToText(result.config);
  if (parsed.print_config) {
    std::fputs(result.config_text.c_str(), stdout);
    return 0;
  }
  return result;
}

}  // namespace tdm::common
