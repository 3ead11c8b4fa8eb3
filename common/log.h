#pragma once
// Logging setup. Named spdlog loggers per component ("learner", "actor.3", "train"), one
// pattern (time, level, logger, thread), output to stderr. Include spdlog itself only from
// .cc files; this header exposes just the setup and a typed handle.

#include <memory>
#include <string>

namespace spdlog {
class logger;
}

namespace tdm::common {

// Sets the global level from `level` ("trace".."critical", "off"); an empty string uses
// the TDM_LOG_LEVEL environment variable, else "info". Returns false for an unknown name
// (the level is then left at info). Safe to call more than once.
bool InitLogging(const std::string& level = "");

// The logger named `name`, created on first use with the project pattern. Thread-safe.
std::shared_ptr<spdlog::logger> Logger(const std::string& name);

}  // namespace tdm::common
