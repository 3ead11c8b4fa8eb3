#include "common/proto/cli.h"

#include <cstdio>

#include <spdlog/spdlog.h>

#include "common/log.h"
#include "common/proto/config_io.h"

namespace tdm::common {

std::variant<CliResult, int> ParseCommandLine(int argc, char** argv, const std::string& program,
                                              const std::string& summary, const std::vector<CliFlag>& flags,
                                              const std::vector<std::string>& known_tasks) {
  std::string usage = "usage: " + program + " --config FILE [--config FILE]... [--set field.path=value]... [options]\n" +
                      summary +
                      "\n  --config FILE      experiment config, protobuf text format (deploy/configs/*.pbtxt); again\n"
                      "                     to overlay another file (deploy/configs/algorithms/*.pbtxt) on it\n"
                      "  --set PATH=VALUE   override one config field, e.g. --set run.env_steps=2000\n"
                      "  --log-level LEVEL  trace, debug, info (default; or $TDM_LOG_LEVEL), warn, error\n"
                      "  --print-config     print the resolved config (every field) and exit\n";
  for (const CliFlag& f : flags) {
    usage += "  " + f.name + (f.is_switch ? "" : " VALUE") + "  " + f.help +
             (f.default_value.empty() ? "" : " (default " + f.default_value + ")") + "\n";
  }
  CliResult result;
  for (const CliFlag& f : flags) result.flags[f.name] = f.default_value;
  std::vector<std::string> config_paths;
  std::string log_level;
  bool print_config = false;
  std::vector<std::string> overrides;
  const auto fail = [&](const std::string& message) {
    std::fprintf(stderr, "%s: %s\n%s", program.c_str(), message.c_str(), usage.c_str());
    return std::variant<CliResult, int>(kConfigErrorExitCode);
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
    if (arg == "--print-config") {
      print_config = true;
      continue;
    }
    if (arg == "--config" && has_value) {
      config_paths.emplace_back(argv[++i]);
      continue;
    }
    if (arg == "--set" && has_value) {
      overrides.emplace_back(argv[++i]);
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
        result.flags[f.name] = "true";
      } else if (has_value) {
        result.flags[f.name] = argv[++i];
      } else {
        return fail("flag " + arg + " needs a value");
      }
    }
    if (!known) return fail("unknown or incomplete argument '" + arg + "'");
  }
  if (!InitLogging(log_level)) return fail("--log-level '" + log_level + "' is not a level (expected trace..critical, off)");
  if (config_paths.empty()) return fail("--config is required");
  auto config = LoadConfigFiles(config_paths, overrides, known_tasks);
  if (!config.ok()) {
    Logger(program)->error("{}", config.status().ToString());
    return kConfigErrorExitCode;
  }
  result.config = std::move(config).value();
  result.config_text = ToText(result.config);
  if (print_config) {
    std::fputs(result.config_text.c_str(), stdout);
    return 0;
  }
  return result;
}

}  // namespace tdm::common
