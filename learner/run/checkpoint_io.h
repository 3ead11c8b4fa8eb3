#pragma once
// Checkpoint files for TdmLearner (common/proto/checkpoint.proto). Writes are atomic: the
// file is written to "<path>.tmp", flushed, then renamed over <path>, so a crash leaves
// either the old or the new checkpoint, never half of one.

#include <cstdint>
#include <string>
#include <vector>

#include "common/config.h"
#include "common/status.h"
#include "learner/dynamics_learner.h"
#include "learner/run/progress.h"
#include "learner/tdm_learner.h"

namespace tdm::proto {
class UpdateAveragesState;
}  // namespace tdm::proto

namespace tdm::learner {

// Version 2 marks a checkpoint whose networks were trained on normalised inputs (it holds an
// input_normalization): a reader that predates it refuses the file instead of running those
// networks on raw inputs. Files without one keep version 1, which every reader accepts.
inline constexpr int kCheckpointFormatVersion = 1;
inline constexpr int kCheckpointFormatVersionNormalized = 2;

// Counters and RNG states that travel with the networks.
struct CheckpointExtras {
  std::string config_text;
  int64_t env_steps = 0;
  int64_t episodes = 0;
  std::string learner_rng_state, rollout_rng_state, eval_rng_state;
  std::string explore_planner_rng_state, eval_planner_rng_state;  // "" = no such planner
  int64_t replay_inserted = 0;  // the replay snapshot written with it (total inserted); 0 = none
  int64_t sim_truncations = 0;
  int64_t rejected_episodes = 0;
  int64_t open_episode_steps = 0;
  std::vector<double> ou_noise_state;  // the rollout's exploration noise ("" = none saved)
  // the update statistics since the last progress row (empty in older checkpoints)
  UpdateAverages update_averages;
  // read back only: the spec's model_fingerprint when the checkpoint was written ("" = none)
  std::string model_fingerprint;
};

// Writes the learner's networks, targets, Adam moments and counters plus `extras`, and the
// model-based baseline's `dynamics` model when given (its normalisation must be set).
// Unavailable (with the OS error) if the file cannot be written.
Status WriteCheckpoint(const std::string& path, const TdmLearner& learner, const CheckpointExtras& extras,
                       const DynamicsLearner* dynamics = nullptr);

// The update statistics to and from their checkpoint field, every field of the message (one
// table in checkpoint_io.cc names them). Load does not check the values; ReadCheckpoint does.
void SaveUpdateAverages(const UpdateAverages& in, proto::UpdateAveragesState* out);
UpdateAverages LoadUpdateAverages(const proto::UpdateAveragesState& in);

// A serialised Checkpoint with the checksum trailer every checkpoint file ends in (for tools
// and tests that write one; ReadCheckpoint refuses a file without it).
std::string WithChecksum(std::string message);

// Restores into `learner` (built for the same spec and network shapes), and into `dynamics`
// when given; a file's input normalisation is set on the learner too. DataLoss if the file
// does not parse or lacks its checksum trailer; InvalidArgument (naming the field, got and
// expected) if a value is out of what a run could hold (non-finite, |value| > 1e4, counters
// no run reaches: env steps past 1e10, more updates than I per env step, ...), if shapes, sizes, the
// task or the format version differ, if `dynamics` is given and the file holds none, or if
// the file holds an input normalisation exactly when the learner expects none (its config's
// optim.input_normalization_episodes is 0 and it has none) or the values are unusable. On
// error `learner` and `dynamics` are unchanged.
Status ReadCheckpoint(const std::string& path, TdmLearner* learner, CheckpointExtras* extras,
                      DynamicsLearner* dynamics = nullptr);

// Whether a run may continue from a checkpoint written under `checkpoint_config_text` with
// `config`: they must agree except in what may change between the legs of a run
// (run.env_steps, run.threads, run.progress_every_s, run.output_dir). InvalidArgument naming
// the first differing line of the resolved config otherwise.
Status CheckResumeConfig(const std::string& checkpoint_config_text, const common::ExperimentConfig& config);

// Whether a run may continue on `spec`'s model from the checkpoint at `checkpoint_path`, written
// on the model `checkpoint_fingerprint`. InvalidArgument naming both fingerprints when they
// differ; OK when they agree, and OK with a logged warning that the model goes unchecked when
// either is "" (a checkpoint from before fingerprints, or an env with none).
Status CheckResumeModel(const std::string& checkpoint_path, const std::string& checkpoint_fingerprint,
                        const common::EnvSpec& spec);

// Whether the replay restored from `snapshot_path` (total_inserted `restored_inserted`, or -1
// when there is no snapshot file) is the one written with a checkpoint that recorded
// `checkpoint_inserted` (0 = written without one). DataLoss naming both counts otherwise.
Status CheckResumeReplay(const std::string& snapshot_path, int64_t restored_inserted, int64_t checkpoint_inserted);

// Replay snapshots are named by their insert count, <run_dir>/replay.<inserted>.snapshot, so
// the snapshot a checkpoint on disk refers to is never overwritten before the checkpoint
// that replaces it is on disk. A save writes the new snapshot, then the checkpoint, then
// RemoveStaleSnapshots; a crash at any point leaves a checkpoint and its own snapshot.
std::string ReplaySnapshotPath(const std::string& run_dir, int64_t inserted);

// The snapshot a checkpoint that recorded `inserted` resumes from: ReplaySnapshotPath when
// that file exists, else <run_dir>/replay.snapshot (the one name of runs written before
// snapshots were numbered; CheckResumeReplay still checks its count).
std::string ResumeSnapshotPath(const std::string& run_dir, int64_t inserted);

// Whether a file name is a replay snapshot's: replay.<inserted>.snapshot, or the old
// unnumbered replay.snapshot.
bool IsReplaySnapshotName(const std::string& name);

// Deletes <run_dir>'s replay snapshots (numbered, and the old unnumbered name) except
// `keep`. Returns how many could not be removed (each logged); they only cost disk.
int RemoveStaleSnapshots(const std::string& run_dir, const std::string& keep);

}  // namespace tdm::learner
