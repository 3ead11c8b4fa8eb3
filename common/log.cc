#include "common/log.h"

#include <cstdio>
#include <cstdlib>
#include <mutex>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace tdm::common {
namespace {
constexpr const char* kPattern = "%Y-%m-%d %H:%M:%S.%e %^%L%$ [%n] [t%t] %v";
std::mutex g_mutex;  // guards logger creation
}  // namespace

bool InitLogging(const std::string& level) {
  std::string name = level;
  if (name.empty()) {
    const char* env = std::getenv("TDM_LOG_LEVEL");
    name = env ? env : "info";
  }
  spdlog::set_pattern(kPattern);
  auto parsed = spdlog::level::from_str(name);
  // from_str maps unknown names to "off"; treat that as an error unless asked for
  bool ok = parsed != spdlog::level::off || name == "off";
  spdlog::set_level(ok ? parsed : spdlog::level::info);
  return ok;
}

std::shared_ptr<spdlog::logger> Logger(const std::string& name) {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (auto existing = spdlog::get(name)) return existing;
  auto logger = spdlog::stderr_color_mt(name);
  logger->set_pattern(kPattern);
  logger->set_level(spdlog::get_level());
  return logger;
}

}  // namespace tdm::common

namespace tdm::internal {
[[noreturn]] void CheckFailed(const char* file, int line, const char* condition, const std::string& message) {
  // straight to stderr: the default spdlog logger may write elsewhere, and this must be seen
  common::Logger("check")->critical("{}:{}: check failed: {}: {}", file, line, condition, message);
  common::Logger("check")->flush();
  std::abort();
}
}  // namespace tdm::internal
