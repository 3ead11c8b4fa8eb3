#pragma once
// The pieces of config_io.cc's pipeline, one file each, shared only inside common/proto:
//   config_text.cc       text format -> proto, every problem with line:col and field path
//   config_overrides.cc  "--set path=value" onto the proto
//   config_archive.cc    proto <-> plain struct, through the structs' Serialize (common/config.h)
//   config_validate.cc   required fields and every value's range
// Not installed; nothing outside common/proto includes it.

#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/config.h"
#include "common/proto/config.pb.h"
#include "common/status.h"

namespace google::protobuf {
class Descriptor;
class EnumDescriptor;
}  // namespace google::protobuf

namespace tdm::common::config_internal {

// Paths of repeated fields written in a file or set by an override. Repeated fields have no
// has_ bit, and an empty list is a meaningful value (a linear network), so presence is kept
// beside the message.
using PresentSet = std::set<std::string>;

std::string Join(const std::vector<std::string>& items, const std::string& separator);
std::string JoinPath(const std::string& prefix, const std::string& name);
std::string FieldNames(const google::protobuf::Descriptor* descriptor);
std::string EnumNames(const google::protobuf::EnumDescriptor* descriptor);
// "<path>: unknown field (fields of <Message>: ...)", with "did you mean" paths elsewhere
std::string UnknownFieldProblem(const std::string& path, const std::string& name,
                                const google::protobuf::Descriptor* parent);

struct ParsedText {
  proto::ExperimentConfig message;
  PresentSet present_repeated;
  std::vector<std::string> problems;  // one line each, with source:line:col
  bool complete = false;              // false after a hard parse error: the message is partial
};
ParsedText ParseText(const std::string& text, const std::string& source_name);

// Applies one "path.to.field=value"; returns the problem, or nullopt when applied.
std::optional<std::string> ApplyOverride(const std::string& override_text, proto::ExperimentConfig* root,
                                         PresentSet* present_repeated);

// Writes every field of `overlay` that is set (and every repeated field in `overlay_present`)
// onto `base`, with the override rules: scalars and enums replaced, lists replaced whole.
void MergeOverlay(const proto::ExperimentConfig& overlay, const PresentSet& overlay_present,
                  proto::ExperimentConfig* base, PresentSet* base_present);

// Absent fields keep the struct's defaults (common/config.h).
ExperimentConfig FromProto(const proto::ExperimentConfig& message, const PresentSet& present_repeated);
// Every field set, so printed text spells everything out. Aborts (TDM_CHECK) on an enum
// holding a number that is not one of its enumerators.
proto::ExperimentConfig ToProto(const ExperimentConfig& config);

std::vector<std::string> MissingRequired(const proto::ExperimentConfig& message,
                                         const std::vector<std::string>& known_tasks);
std::vector<std::string> ValidationProblems(const ExperimentConfig& config,
                                            const std::vector<std::string>& known_tasks);

}  // namespace tdm::common::config_internal
