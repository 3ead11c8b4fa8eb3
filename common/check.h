#pragma once
// TDM_CHECK: always-on invariant checks for programmer errors (never for bad input).
// On failure it logs at critical level with file:line and aborts. TDM_DCHECK runs in
// debug builds only, for expensive checks.

#include <string>

#include <fmt/format.h>

namespace tdm::internal {
[[noreturn]] void CheckFailed(const char* file, int line, const char* condition, const std::string& message);
}  // namespace tdm::internal

#define TDM_CHECK(cond, ...)                                                                        \
  do {                                                                                              \
    if (!(cond)) ::tdm::internal::CheckFailed(__FILE__, __LINE__, #cond, fmt::format(__VA_ARGS__)); \
  } while (0)

#ifdef NDEBUG
#define TDM_DCHECK(cond, ...) \
  do {                        \
  } while (0)
#else
#define TDM_DCHECK(cond, ...) TDM_CHECK(cond, __VA_ARGS__)
#endif
