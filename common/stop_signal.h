#pragma once
// SIGINT/SIGTERM as a flag the main loops poll, so nodes stop between ticks and write
// their checkpoints instead of dying mid-update. Process-wide by nature (signals are).

namespace tdm::common {

// Installs handlers for SIGINT and SIGTERM that set the stop flag. Call once from main.
void InstallStopSignalHandlers();
// True once SIGINT or SIGTERM arrived.
bool StopRequested();
// The exit code of a process stopped by that signal, as a shell reports it: 128 + the signal
// (130 for SIGINT, 143 for SIGTERM); 0 when none arrived.
int StopExitCode();

}  // namespace tdm::common
