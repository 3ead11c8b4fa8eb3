#include "common/stop_signal.h"

#include <atomic>
#include <csignal>

namespace tdm::common {
namespace {
std::atomic<int> g_stop_signal{0};  // the one global: set from a signal handler (the first signal)
void OnStopSignal(int signal) {
  int none = 0;
  g_stop_signal.compare_exchange_strong(none, signal);
}
}  // namespace

void InstallStopSignalHandlers() {
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
}

bool StopRequested() { return g_stop_signal.load() != 0; }

int StopExitCode() {
  const int signal = g_stop_signal.load();
  return signal == 0 ? 0 : 128 + signal;
}

}  // namespace tdm::common
