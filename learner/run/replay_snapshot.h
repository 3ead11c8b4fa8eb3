#pragma once
// Replay snapshots: the learner's whole replay buffer in one binary file, so a restarted
// learner (--resume) can keep its data as well as its networks. Written atomically
// (temp + rename). Format: "TDMREPL1", a header of int64 fields (version, obs/action/goal
// dims, capacity, size, inserted, episodes), then per transition its floats, terminal
// byte and episode bounds, then a CRC-32 of everything before it.

#include <string>

#include "common/status.h"
#include "learner/replay_buffer.h"

namespace tdm::learner {

// Unavailable if the file cannot be written.
Status WriteReplaySnapshot(const std::string& path, const ReplayBuffer& replay);

// NotFound if missing; DataLoss if truncated or the checksum fails; InvalidArgument
// (naming field, got, expected) if dims differ from the buffer's. On error `replay` is unchanged.
Status ReadReplaySnapshot(const std::string& path, ReplayBuffer* replay);

}  // namespace tdm::learner
