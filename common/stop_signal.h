#pragma once
// SIGINT/SIGTERM as a flag the main loops poll, so nodes stop between ticks and write
// their checkpoints instead of dying mid-update. Process-wide by nature (signals are).

namespace tdm::common {

// Installs handlers for SIGINT and SIGTERM that set the stop flag. Call once from main.
void InstallStopSignalHandlers();
// True once SIGINT or SIGTERM arrived.
bool StopRequested();

}  // namespace tdm::common
