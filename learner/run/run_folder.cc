#include "learner/run/run_folder.h"

#include <filesystem>
#include <system_error>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "common/log.h"

namespace tdm::learner {

namespace fs = std::filesystem;

bool HoldsRun(const std::string& dir) {
  std::error_code ec;
  return fs::exists(fs::path(dir) / "checkpoint.pb", ec);
}

Status ClaimRunFolder(const std::string& dir, RunFolderUse use) {
  std::error_code ec;
  if (use == RunFolderUse::kNew && HoldsRun(dir)) {
    return AlreadyExistsError(fmt::format(
        "run folder {} holds a run (checkpoint.pb); continue it with --resume, or start afresh with --overwrite "
        "(the old folder is moved aside to {}.<n>), or choose another run.name",
        dir, dir));
  }
  if (use == RunFolderUse::kOverwrite && fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
    std::string aside;
    for (int n = 1;; ++n) {
      aside = fmt::format("{}.{}", dir, n);
      if (!fs::exists(aside, ec)) break;
    }
    fs::rename(dir, aside, ec);
    if (ec) return UnavailableError(fmt::format("cannot move run folder {} aside to {}: {}", dir, aside, ec.message()));
    common::Logger("run-folder")->warn("--overwrite: the old run in {} was moved aside to {}", dir, aside);
  }
  fs::create_directories(dir, ec);
  if (ec) return UnavailableError(fmt::format("cannot create run folder {}: {}", dir, ec.message()));
  return OkStatus();
}

}  // namespace tdm::learner
