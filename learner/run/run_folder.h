#pragma once
// A run folder (run.output_dir/run.name) holds a run's results: its checkpoint, replay
// snapshot, progress.csv and config. A new run never replaces one silently: tdm-train,
// tdm-learner and tdm-run refuse a folder that holds a checkpoint unless told to continue it
// (--resume) or to move it aside (--overwrite).

#include <string>

#include "common/status.h"

namespace tdm::learner {

enum class RunFolderUse {
  kNew,        // a new run: refused when the folder holds a run
  kResume,     // continue the run there (the resume checks what it finds)
  kOverwrite,  // a new run: a folder that holds anything is first moved aside to <dir>.<n>
};

// Whether `dir` holds a run: a checkpoint.pb.
bool HoldsRun(const std::string& dir);

// The use a command line asks for: kResume with --resume, kOverwrite with --overwrite (the
// two exclude each other; mains refuse both), else kNew.
inline RunFolderUse RunFolderUseOf(bool resume, bool overwrite) {
  return resume ? RunFolderUse::kResume : overwrite ? RunFolderUse::kOverwrite : RunFolderUse::kNew;
}

// Makes `dir` ready for `use` and creates it. kNew: AlreadyExists naming the folder and both
// choices (--resume, --overwrite) when it holds a run. kOverwrite: a non-empty folder is
// renamed to <dir>.<n>, the first n >= 1 not taken, and the move is logged. Unavailable when
// the folder cannot be made or moved.
Status ClaimRunFolder(const std::string& dir, RunFolderUse use);

}  // namespace tdm::learner
