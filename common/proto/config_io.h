#pragma once
// Reading, overriding, validating and writing experiment configs.
//
// A config file is protobuf text format against common/proto/config.proto (read its header
// comment for the file rules: required fields, defaults, enum spelling). The pipeline, run
// once in a main():
//
//   text --parse--> tdm.proto.ExperimentConfig --overrides--> (same)
//        --convert--> common::ExperimentConfig --Validate()--> used by the components
//
// Every stage collects all of its problems; a failure returns one InvalidArgument Status
// listing every problem on its own line ("optim.batch_size: -3 (expected > 0)"). The caller
// logs the Status and exits with kConfigErrorExitCode.
//
// This header does not include protobuf; only common/proto/config_io.cc does. All functions
// are pure (no globals, no logging) and thread-safe. None throws.

#include <string>
#include <vector>

#include "common/config.h"
#include "common/status.h"

namespace tdm::common {

// Exit code of a main() whose config was rejected (bad file, override or value).
inline constexpr int kConfigErrorExitCode = 2;
inline int ExitCodeForConfigError() { return kConfigErrorExitCode; }

// Exit code of a main() whose run folder refused to open (learner/run/training_run.h Open):
// kConfigErrorExitCode where the command does not fit the folder, which the user fixes by
// changing the command (a new run where one is, AlreadyExists; a --resume whose config or task
// model differs from the checkpoint's, InvalidArgument); 1 for every other failure (a file that
// cannot be read or written, a checkpoint without its replay snapshot).
inline int ExitCodeForOpenFailure(const Status& status) {
  return status.code() == StatusCode::kAlreadyExists || status.code() == StatusCode::kInvalidArgument
             ? kConfigErrorExitCode
             : 1;
}

// Reads the text-format config at `path`, applies `overrides` in order, converts to the plain
// struct and validates it against `known_tasks` (see Validate).
// `overrides` are command-line strings "path.to.field=value":
//   optim.batch_size=64   run.name=foo   optim.loss=MSE   critic.hidden=400,400
//   critic.hidden=        (empty list: a linear network; "[]" and "[400, 400]" also work)
// Scalars and enums are replaced; repeated fields are replaced whole, never appended.
// Errors (StatusCode):
//   kNotFound         the file cannot be read (message names the path and the OS error);
//   kInvalidArgument  everything else, all problems at once, one per line: parse errors and
//                     unknown fields ("<path>:<line>:<col>: optim.batchsize: unknown field
//                     (OptimConfig has: ...)"), bad override paths and values, missing
//                     required fields, and every Validate() problem.
Result<ExperimentConfig> LoadConfigFile(const std::string& path, const std::vector<std::string>& overrides,
                                        const std::vector<std::string>& known_tasks);

// Several config files, each merged onto the ones before it with the rules of `overrides`
// (a field a later file writes replaces the earlier value; lists are replaced whole), then
// `overrides`, then the checks: a task file and an algorithm's small overlay make one config.
// Required fields may come from any file. Errors as LoadConfigFile; messages name each file.
Result<ExperimentConfig> LoadConfigFiles(const std::vector<std::string>& paths,
                                         const std::vector<std::string>& overrides,
                                         const std::vector<std::string>& known_tasks);

// Like LoadConfigFile, for config text already in memory. `source_name` only labels the
// line:col positions in error messages.
Result<ExperimentConfig> ParseConfigText(const std::string& text, const std::vector<std::string>& overrides,
                                         const std::vector<std::string>& known_tasks,
                                         const std::string& source_name = "<config>");

// Checks every field of `config` and returns OK or one InvalidArgument Status whose message
// lists every problem, one line each: "<field path>: <bad value> (expected <what>)".
// `task.name` must be one of `known_tasks`; an empty `known_tasks` skips only that
// membership check (for tools without a task registry), the name must still be non-empty.
// The checks are the ranges documented in config.proto.
Status Validate(const ExperimentConfig& config, const std::vector<std::string>& known_tasks);

// The full resolved config as text format, every field spelled out (including defaults and
// empty lists as `hidden: []`), with a header comment. ParseConfigText(ToText(c), {}, ...)
// yields a config equal to `c` (doubles are printed with round-trip precision). Write this
// to the run folder so the config actually used is never hidden. Any config may be printed,
// valid or not, except that every enum field must hold one of its declared enumerators (a
// cast-in value is a programmer error: TDM_CHECK aborts).
std::string ToText(const ExperimentConfig& config);

// A field a config text writes with the value it has anyway (its default in common/config.h),
// and the text's line that writes it (1-based; 0 if not found by name).
struct RestatedDefault {
  std::string path;  // "optim.batch_size"
  int line = 0;
  std::string line_text;
};
// Every such field of one config text, alone (no overlays, overrides or checks), except the
// required ones (task.name, seed, run.name, run.env_steps: written whatever their value); for
// the check that task and overlay files say only what differs. InvalidArgument if it does not parse.
Result<std::vector<RestatedDefault>> RestatedDefaults(const std::string& text, const std::string& source_name);
// The paths of every field a config text writes (lists included), alone; InvalidArgument if
// it does not parse.
Result<std::vector<std::string>> WrittenFields(const std::string& text, const std::string& source_name);

// Field-by-field equality (doubles compared exactly); for round-trip checks and tests.
bool SameConfig(const ExperimentConfig& a, const ExperimentConfig& b);

// The config-file spelling of an algorithm: "TDM", "DDPG", "DDPG_SPARSE", "HER", "MODEL_BASED".
std::string AlgorithmName(Algorithm algorithm);
// The same for a critic structure: "VECTORIZED", "SCALAR", "NORM".
std::string CriticStructureName(CriticStructure structure);

}  // namespace tdm::common
