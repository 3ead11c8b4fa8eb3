#include "common/stop_signal.h"

#include <atomic>
#include <csignal>

namespace tdm::common {
namespace {
std::atomic<bool> g_stop_requested{false};  // the one global: set from a signal handler
void OnStopSignal(int) { g_stop_requested.store(true); }
}  // namespace

void InstallStopSignalHandlers() {
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
}

bool StopRequested() { return g_stop_requested.load(); }

}  // namespace tdm::common
