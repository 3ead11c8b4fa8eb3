#pragma once
// Files that a crash may not leave half-written (checkpoints, replay snapshots): written to
// <path>.tmp, flushed to the disk (fsync), renamed over <path>, and the folder synced, so after
// a crash or a power cut <path> is the old file or the new one, never a mix.

#include <cstddef>
#include <string>

#include "common/status.h"

namespace tdm::learner {

// Unavailable naming the step and the OS error (a full disk says so) when any step fails;
// the old <path> is then untouched and <path>.tmp removed.
Status WriteFileAtomically(const std::string& path, const void* data, size_t size);

}  // namespace tdm::learner
