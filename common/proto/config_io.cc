#include "common/proto/config_io.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/message.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "common/check.h"
#include "common/plan_mode.h"
#include "common/proto/config.pb.h"

namespace tdm::common {
namespace {

namespace pb = ::google::protobuf;
using TextFormat = pb::TextFormat;

// paths of repeated fields written in the file or set by an override (repeated fields have
// no has_ bit, and an empty list is a meaningful value: a linear network)
using PresentSet = std::set<std::string>;

std::string Join(const std::vector<std::string>& items, const std::string& separator) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += separator;
    out += items[i];
  }
  return out;
}

std::string JoinPath(const std::string& prefix, const std::string& name) {
  return prefix.empty() ? name : prefix + "." + name;
}

std::string FieldNames(const pb::Descriptor* descriptor) {
  std::vector<std::string> names;
  for (int i = 0; i < descriptor->field_count(); ++i) names.push_back(descriptor->field(i)->name());
  return Join(names, ", ");
}

std::string EnumNames(const pb::EnumDescriptor* descriptor) {
  std::vector<std::string> names;
  for (int i = 0; i < descriptor->value_count(); ++i) names.push_back(descriptor->value(i)->name());
  return Join(names, ", ");
}

// every path in the schema whose last component is `name` (for "did you mean" hints)
void FindFieldPaths(const pb::Descriptor* descriptor, const std::string& prefix,
                    const std::string& name, std::vector<std::string>* paths) {
  for (int i = 0; i < descriptor->field_count(); ++i) {
    const pb::FieldDescriptor* field = descriptor->field(i);
    const std::string path = JoinPath(prefix, field->name());
    if (field->name() == name) paths->push_back(path);
    if (field->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE && !field->is_repeated()) {
      FindFieldPaths(field->message_type(), path, name, paths);
    }
  }
}

std::string UnknownFieldProblem(const std::string& path, const std::string& name,
                                const pb::Descriptor* parent) {
  std::string problem =
      fmt::format("{}: unknown field (fields of {}: {})", path, parent->name(), FieldNames(parent));
  std::vector<std::string> candidates;
  FindFieldPaths(proto::ExperimentConfig::descriptor(), "", name, &candidates);
  if (!candidates.empty()) problem += "; did you mean " + Join(candidates, " or ") + "?";
  return problem;
}

// ---------------------------------------------------------------------------------------
// parsing

struct ParseMessage {
  int line = 0;    // zero-based, as the tokenizer reports it
  int column = 0;  // zero-based
  std::string text;
  bool warning = false;
};

// gathers every error and warning of one parse
class CollectingErrors : public pb::io::ErrorCollector {
 public:
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    messages_.push_back({line, column, message, false});
  }
  void AddWarning(int line, pb::io::ColumnNumber column, const std::string& message) override {
    messages_.push_back({line, column, message, true});
  }
  const std::vector<ParseMessage>& messages() const { return messages_; }
  bool has_error() const {
    for (const ParseMessage& m : messages_) {
      if (!m.warning) return true;
    }
    return false;
  }

 private:
  std::vector<ParseMessage> messages_;
};

bool LessOrEqual(const TextFormat::ParseLocation& a, const TextFormat::ParseLocation& b) {
  return a.line < b.line || (a.line == b.line && a.column <= b.column);
}

// path of the innermost parsed message that contains (line, column); "" for the root
std::string EnclosingPath(const pb::Descriptor* descriptor, const TextFormat::ParseInfoTree* tree,
                          const TextFormat::ParseLocation& where, const std::string& prefix) {
  for (int i = 0; i < descriptor->field_count(); ++i) {
    const pb::FieldDescriptor* field = descriptor->field(i);
    if (field->cpp_type() != pb::FieldDescriptor::CPPTYPE_MESSAGE || field->is_repeated()) continue;
    const TextFormat::ParseLocationRange range = tree->GetLocationRange(field, -1);
    if (range.start.line < 0) continue;
    // the range excludes its end; the closing brace is the end's previous column
    if (LessOrEqual(range.start, where) && !LessOrEqual(range.end, where)) {
      const TextFormat::ParseInfoTree* nested = tree->GetTreeForNested(field, -1);
      const std::string path = JoinPath(prefix, field->name());
      if (nested == nullptr) return path;
      return EnclosingPath(field->message_type(), nested, where, path);
    }
  }
  return prefix;
}

// collect the paths of repeated fields the text wrote (even as an empty list)
void CollectPresentRepeated(const pb::Descriptor* descriptor, const TextFormat::ParseInfoTree* tree,
                            const std::string& prefix, PresentSet* present) {
  for (int i = 0; i < descriptor->field_count(); ++i) {
    const pb::FieldDescriptor* field = descriptor->field(i);
    const std::string path = JoinPath(prefix, field->name());
    if (field->is_repeated()) {
      if (field->cpp_type() != pb::FieldDescriptor::CPPTYPE_MESSAGE &&
          tree->GetLocationRange(field, 0).start.line >= 0) {
        present->insert(path);
      }
    } else if (field->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      const TextFormat::ParseInfoTree* nested = tree->GetTreeForNested(field, -1);
      if (nested != nullptr) CollectPresentRepeated(field->message_type(), nested, path, present);
    }
  }
}

// the "quoted" parts of a protobuf parser message
std::vector<std::string> QuotedParts(const std::string& text) {
  std::vector<std::string> parts;
  size_t open = text.find('"');
  while (open != std::string::npos) {
    const size_t close = text.find('"', open + 1);
    if (close == std::string::npos) break;
    parts.push_back(text.substr(open + 1, close - open - 1));
    open = text.find('"', close + 1);
  }
  return parts;
}

bool StartsWith(const std::string& text, const char* prefix) { return text.rfind(prefix, 0) == 0; }

// the field at a dotted path through singular messages, or nullptr
const pb::FieldDescriptor* FieldAtPath(const std::string& path) {
  const pb::Descriptor* descriptor = proto::ExperimentConfig::descriptor();
  size_t begin = 0;
  while (descriptor != nullptr) {
    const size_t dot = path.find('.', begin);
    const pb::FieldDescriptor* field =
        descriptor->FindFieldByName(path.substr(begin, dot == std::string::npos ? dot : dot - begin));
    if (field == nullptr || dot == std::string::npos) return field;
    descriptor = field->message_type();
    begin = dot + 1;
  }
  return nullptr;
}

// 'Unknown enumeration value of "L1" for field "loss".' -> 'optim.loss: unknown value "L1"
// (expected one of HUBER, MSE)'. Parsing stopped inside the enclosing message, so it was
// not recorded; the path comes from the schema (every field of that name, when all of them
// are the same enum, e.g. "critic.activation or policy.activation").
std::optional<std::string> UnknownEnumProblem(const std::string& text) {
  const std::vector<std::string> parts = QuotedParts(text);
  if (!StartsWith(text, "Unknown enumeration value of ") || parts.size() != 2) return std::nullopt;
  std::vector<std::string> paths;
  FindFieldPaths(proto::ExperimentConfig::descriptor(), "", parts[1], &paths);
  const pb::EnumDescriptor* enum_type = nullptr;
  for (const std::string& path : paths) {
    const pb::FieldDescriptor* field = FieldAtPath(path);
    if (field == nullptr || field->cpp_type() != pb::FieldDescriptor::CPPTYPE_ENUM) return std::nullopt;
    if (enum_type != nullptr && field->enum_type() != enum_type) return std::nullopt;
    enum_type = field->enum_type();
  }
  if (enum_type == nullptr) return std::nullopt;
  return fmt::format("{}: unknown value \"{}\" (expected one of {})", Join(paths, " or "), parts[0],
                     EnumNames(enum_type));
}

struct ParsedText {
  proto::ExperimentConfig message;
  PresentSet present_repeated;
  std::vector<std::string> problems;  // one line each, with source:line:col
  bool complete = false;              // false after a hard parse error: the message is partial
};

ParsedText ParseText(const std::string& text, const std::string& source_name) {
  ParsedText parsed;
  CollectingErrors errors;
  TextFormat::ParseInfoTree tree;
  TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(&tree);
  // unknown fields become warnings and parsing goes on, so every unknown field is listed;
  // we turn each warning into a problem below
  parser.AllowUnknownField(true);
  const bool parsed_ok = parser.ParseFromString(text, &parsed.message);
  parsed.complete = parsed_ok && !errors.has_error();

  // format every message; name unknown fields by their full path
  const pb::DescriptorPool* pool = proto::ExperimentConfig::descriptor()->file()->pool();
  for (const ParseMessage& m : errors.messages()) {
    const std::string where = fmt::format("{}:{}:{}", source_name, m.line + 1, m.column + 1);
    const std::vector<std::string> parts = QuotedParts(m.text);
    if (m.warning && StartsWith(m.text, "Message type ") && parts.size() == 2) {
      // 'Message type "tdm.proto.OptimConfig" has no field named "batchsize".'
      const std::string& field_name = parts[1];
      const pb::Descriptor* parent = pool->FindMessageTypeByName(parts[0]);
      if (parent != nullptr) {
        const std::string prefix = EnclosingPath(proto::ExperimentConfig::descriptor(), &tree,
                                                 TextFormat::ParseLocation(m.line, m.column), "");
        parsed.problems.push_back(
            where + ": " + UnknownFieldProblem(JoinPath(prefix, field_name), field_name, parent));
        continue;
      }
    }
    if (std::optional<std::string> problem = UnknownEnumProblem(m.text)) {
      parsed.problems.push_back(where + ": " + *problem);
      continue;
    }
    parsed.problems.push_back(where + ": " + m.text);
  }
  if (!parsed_ok && errors.messages().empty()) {
    parsed.problems.push_back(source_name + ": text format parse failed");
  }
  if (parsed.complete) {
    CollectPresentRepeated(proto::ExperimentConfig::descriptor(), &tree, "", &parsed.present_repeated);
  }
  return parsed;
}

// ---------------------------------------------------------------------------------------
// overrides

std::string Trim(const std::string& s) {
  const size_t begin = s.find_first_not_of(" \t");
  if (begin == std::string::npos) return "";
  const size_t end = s.find_last_not_of(" \t");
  return s.substr(begin, end - begin + 1);
}

std::optional<int64_t> ParseInt64(const std::string& raw) {
  const std::string s = Trim(raw);
  if (s.empty()) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const long long value = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || end != s.c_str() + s.size()) return std::nullopt;
  return static_cast<int64_t>(value);
}

std::optional<uint64_t> ParseUint64(const std::string& raw) {
  const std::string s = Trim(raw);
  if (s.empty() || s[0] == '-') return std::nullopt;  // strtoull would wrap "-1"
  errno = 0;
  char* end = nullptr;
  const unsigned long long value = std::strtoull(s.c_str(), &end, 10);
  if (errno != 0 || end != s.c_str() + s.size()) return std::nullopt;
  return static_cast<uint64_t>(value);
}

std::optional<double> ParseDouble(const std::string& raw) {
  const std::string s = Trim(raw);
  if (s.empty()) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const double value = std::strtod(s.c_str(), &end);
  if (errno == ERANGE && std::isinf(value)) return std::nullopt;
  if (end != s.c_str() + s.size()) return std::nullopt;
  return value;
}

std::string ExpectedForType(const pb::FieldDescriptor* field) {
  switch (field->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32: return "an integer in [-2147483648, 2147483647]";
    case pb::FieldDescriptor::CPPTYPE_INT64: return "a 64-bit integer";
    case pb::FieldDescriptor::CPPTYPE_UINT32: return "an integer in [0, 4294967295]";
    case pb::FieldDescriptor::CPPTYPE_UINT64: return "an integer in [0, 18446744073709551615]";
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
    case pb::FieldDescriptor::CPPTYPE_FLOAT: return "a number";
    case pb::FieldDescriptor::CPPTYPE_BOOL: return "true or false";
    case pb::FieldDescriptor::CPPTYPE_ENUM: return "one of " + EnumNames(field->enum_type());
    case pb::FieldDescriptor::CPPTYPE_STRING: return "a string";
    case pb::FieldDescriptor::CPPTYPE_MESSAGE: return "a message";
  }
  return "?";
}

// sets (or, for a repeated field, adds) one value of `field` from `value`; false if it does
// not parse as the field's type
bool SetValue(const pb::FieldDescriptor* field, const std::string& value, pb::Message* message) {
  const pb::Reflection* reflection = message->GetReflection();
  const bool repeated = field->is_repeated();
  switch (field->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32: {
      const std::optional<int64_t> v = ParseInt64(value);
      if (!v || *v < std::numeric_limits<int32_t>::min() || *v > std::numeric_limits<int32_t>::max()) {
        return false;
      }
      const auto narrow = static_cast<int32_t>(*v);
      repeated ? reflection->AddInt32(message, field, narrow) : reflection->SetInt32(message, field, narrow);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_INT64: {
      const std::optional<int64_t> v = ParseInt64(value);
      if (!v) return false;
      repeated ? reflection->AddInt64(message, field, *v) : reflection->SetInt64(message, field, *v);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_UINT32: {
      const std::optional<uint64_t> v = ParseUint64(value);
      if (!v || *v > std::numeric_limits<uint32_t>::max()) return false;
      const auto narrow = static_cast<uint32_t>(*v);
      repeated ? reflection->AddUInt32(message, field, narrow) : reflection->SetUInt32(message, field, narrow);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_UINT64: {
      const std::optional<uint64_t> v = ParseUint64(value);
      if (!v) return false;
      repeated ? reflection->AddUInt64(message, field, *v) : reflection->SetUInt64(message, field, *v);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_DOUBLE: {
      const std::optional<double> v = ParseDouble(value);
      if (!v) return false;
      repeated ? reflection->AddDouble(message, field, *v) : reflection->SetDouble(message, field, *v);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_FLOAT: {
      const std::optional<double> v = ParseDouble(value);
      if (!v) return false;
      const auto narrow = static_cast<float>(*v);
      repeated ? reflection->AddFloat(message, field, narrow) : reflection->SetFloat(message, field, narrow);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_BOOL: {
      const std::string s = Trim(value);
      if (s != "true" && s != "false") return false;
      repeated ? reflection->AddBool(message, field, s == "true") : reflection->SetBool(message, field, s == "true");
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_ENUM: {
      const pb::EnumValueDescriptor* v = field->enum_type()->FindValueByName(Trim(value));
      if (v == nullptr) return false;
      repeated ? reflection->AddEnum(message, field, v) : reflection->SetEnum(message, field, v);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_STRING:
      // taken verbatim: the value may legitimately contain spaces or '='
      repeated ? reflection->AddString(message, field, value) : reflection->SetString(message, field, value);
      return true;
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      return false;
  }
  return false;
}

// the elements of a repeated override value: "1,2", "[1, 2]", "" and "[]" (empty list)
std::vector<std::string> SplitList(const std::string& raw) {
  std::string s = Trim(raw);
  if (s.size() >= 2 && s.front() == '[' && s.back() == ']') s = Trim(s.substr(1, s.size() - 2));
  std::vector<std::string> items;
  if (s.empty()) return items;
  size_t begin = 0;
  while (true) {
    const size_t comma = s.find(',', begin);
    items.push_back(s.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin));
    if (comma == std::string::npos) break;
    begin = comma + 1;
  }
  return items;
}

// applies one "path.to.field=value"; returns the problem, or nullopt when applied
std::optional<std::string> ApplyOverride(const std::string& override_text, proto::ExperimentConfig* root,
                                         PresentSet* present_repeated) {
  const std::string label = "override \"" + override_text + "\"";
  const size_t equals = override_text.find('=');
  if (equals == std::string::npos) {
    return label + ": missing '=' (expected path.to.field=value, e.g. optim.batch_size=64)";
  }
  const std::string path = Trim(override_text.substr(0, equals));
  const std::string value = override_text.substr(equals + 1);
  if (path.empty()) return label + ": empty field path (expected path.to.field=value)";

  // walk the path through singular message fields
  std::vector<std::string> parts;
  {
    size_t begin = 0;
    while (true) {
      const size_t dot = path.find('.', begin);
      parts.push_back(path.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin));
      if (dot == std::string::npos) break;
      begin = dot + 1;
    }
  }
  pb::Message* message = root;
  std::string walked;
  for (size_t i = 0; i < parts.size(); ++i) {
    const pb::Descriptor* descriptor = message->GetDescriptor();
    const pb::FieldDescriptor* field = descriptor->FindFieldByName(parts[i]);
    const std::string here = JoinPath(walked, parts[i]);
    if (field == nullptr) return label + ": " + UnknownFieldProblem(here, parts[i], descriptor);
    const bool last = i + 1 == parts.size();
    const bool is_message = field->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE;
    if (!last) {
      if (!is_message || field->is_repeated()) {
        return fmt::format("{}: {} is a {} field, not a message (expected {} = value)", label, here,
                           field->cpp_type_name(), here);
      }
      message = message->GetReflection()->MutableMessage(message, field);
      walked = here;
      continue;
    }
    if (is_message) {
      return fmt::format("{}: {} is a message (expected {}.<field>=value, <field> one of: {})", label, here, here,
                         FieldNames(field->message_type()));
    }
    // repeated: replace the whole list
    if (field->is_repeated()) {
      message->GetReflection()->ClearField(message, field);
      for (const std::string& item : SplitList(value)) {
        if (!SetValue(field, item, message)) {
          return fmt::format("{}: {}: element \"{}\" of \"{}\" is not valid (expected a comma-separated list, "
                             "each element {})",
                             label, here, Trim(item), value, ExpectedForType(field));
        }
      }
      present_repeated->insert(here);
      return std::nullopt;
    }
    if (!SetValue(field, value, message)) {
      return fmt::format("{}: {}: \"{}\" is not valid (expected {})", label, here, value, ExpectedForType(field));
    }
    return std::nullopt;
  }
  return label + ": empty field path";
}

// ---------------------------------------------------------------------------------------
// proto <-> plain struct

Activation FromProto(proto::NetworkConfig::Activation a) {
  switch (a) {
    case proto::NetworkConfig::RELU: return Activation::kRelu;
    case proto::NetworkConfig::SOFTPLUS: return Activation::kSoftplus;
  }
  TDM_CHECK(false, "unhandled NetworkConfig.Activation {}", static_cast<int>(a));
  return Activation::kRelu;
}
proto::NetworkConfig::Activation ToProto(Activation a) {
  switch (a) {
    case Activation::kRelu: return proto::NetworkConfig::RELU;
    case Activation::kSoftplus: return proto::NetworkConfig::SOFTPLUS;
  }
  TDM_CHECK(false, "ToText: activation {} is not a valid Activation", static_cast<int>(a));
  return proto::NetworkConfig::RELU;
}

Algorithm FromProto(proto::ExperimentConfig::Algorithm a) {
  switch (a) {
    case proto::ExperimentConfig::TDM: return Algorithm::kTdm;
    case proto::ExperimentConfig::DDPG: return Algorithm::kDdpg;
    case proto::ExperimentConfig::DDPG_SPARSE: return Algorithm::kDdpgSparse;
    case proto::ExperimentConfig::HER: return Algorithm::kHer;
    case proto::ExperimentConfig::MODEL_BASED: return Algorithm::kModelBased;
  }
  TDM_CHECK(false, "unhandled ExperimentConfig.Algorithm {}", static_cast<int>(a));
  return Algorithm::kTdm;
}
proto::ExperimentConfig::Algorithm ToProto(Algorithm a) {
  switch (a) {
    case Algorithm::kTdm: return proto::ExperimentConfig::TDM;
    case Algorithm::kDdpg: return proto::ExperimentConfig::DDPG;
    case Algorithm::kDdpgSparse: return proto::ExperimentConfig::DDPG_SPARSE;
    case Algorithm::kHer: return proto::ExperimentConfig::HER;
    case Algorithm::kModelBased: return proto::ExperimentConfig::MODEL_BASED;
  }
  TDM_CHECK(false, "ToText: algorithm {} is not a valid Algorithm", static_cast<int>(a));
  return proto::ExperimentConfig::TDM;
}

CriticStructure FromProto(proto::ExperimentConfig::CriticStructure s) {
  switch (s) {
    case proto::ExperimentConfig::VECTORIZED: return CriticStructure::kVectorized;
    case proto::ExperimentConfig::SCALAR: return CriticStructure::kScalar;
  }
  TDM_CHECK(false, "unhandled ExperimentConfig.CriticStructure {}", static_cast<int>(s));
  return CriticStructure::kVectorized;
}
proto::ExperimentConfig::CriticStructure ToProto(CriticStructure s) {
  switch (s) {
    case CriticStructure::kVectorized: return proto::ExperimentConfig::VECTORIZED;
    case CriticStructure::kScalar: return proto::ExperimentConfig::SCALAR;
  }
  TDM_CHECK(false, "ToText: critic_structure {} is not a valid CriticStructure", static_cast<int>(s));
  return proto::ExperimentConfig::VECTORIZED;
}

GoalStrategy FromProto(proto::RelabelConfig::GoalStrategy s) {
  switch (s) {
    case proto::RelabelConfig::FUTURE: return GoalStrategy::kFuture;
    case proto::RelabelConfig::BUFFER: return GoalStrategy::kBuffer;
    case proto::RelabelConfig::ROLLOUT: return GoalStrategy::kRollout;
  }
  TDM_CHECK(false, "unhandled RelabelConfig.GoalStrategy {}", static_cast<int>(s));
  return GoalStrategy::kFuture;
}
proto::RelabelConfig::GoalStrategy ToProto(GoalStrategy s) {
  switch (s) {
    case GoalStrategy::kFuture: return proto::RelabelConfig::FUTURE;
    case GoalStrategy::kBuffer: return proto::RelabelConfig::BUFFER;
    case GoalStrategy::kRollout: return proto::RelabelConfig::ROLLOUT;
  }
  TDM_CHECK(false, "ToText: relabel.strategy {} is not a valid GoalStrategy", static_cast<int>(s));
  return proto::RelabelConfig::FUTURE;
}

CriticLoss FromProto(proto::OptimConfig::CriticLoss l) {
  switch (l) {
    case proto::OptimConfig::HUBER: return CriticLoss::kHuber;
    case proto::OptimConfig::MSE: return CriticLoss::kMse;
  }
  TDM_CHECK(false, "unhandled OptimConfig.CriticLoss {}", static_cast<int>(l));
  return CriticLoss::kHuber;
}
proto::OptimConfig::CriticLoss ToProto(CriticLoss l) {
  switch (l) {
    case CriticLoss::kHuber: return proto::OptimConfig::HUBER;
    case CriticLoss::kMse: return proto::OptimConfig::MSE;
  }
  TDM_CHECK(false, "ToText: optim.loss {} is not a valid CriticLoss", static_cast<int>(l));
  return proto::OptimConfig::HUBER;
}

TargetUpdate FromProto(proto::OptimConfig::TargetUpdate t) {
  switch (t) {
    case proto::OptimConfig::POLYAK: return TargetUpdate::kPolyak;
    case proto::OptimConfig::HARD: return TargetUpdate::kHard;
  }
  TDM_CHECK(false, "unhandled OptimConfig.TargetUpdate {}", static_cast<int>(t));
  return TargetUpdate::kPolyak;
}
proto::OptimConfig::TargetUpdate ToProto(TargetUpdate t) {
  switch (t) {
    case TargetUpdate::kPolyak: return proto::OptimConfig::POLYAK;
    case TargetUpdate::kHard: return proto::OptimConfig::HARD;
  }
  TDM_CHECK(false, "ToText: optim.target_update {} is not a valid TargetUpdate", static_cast<int>(t));
  return proto::OptimConfig::POLYAK;
}

PlanMode FromProto(proto::PlanMode m) {
  switch (m) {
    case proto::DIRECT: return PlanMode::kDirect;
    case proto::GOAL_SAMPLING: return PlanMode::kGoalSampling;
    case proto::MULTI_STEP: return PlanMode::kMultiStep;
    case proto::MODEL_BASED: return PlanMode::kModelBased;
    case proto::PUSHER_STAGES: return PlanMode::kPusherStages;
  }
  TDM_CHECK(false, "unhandled PlanMode {}", static_cast<int>(m));
  return PlanMode::kDirect;
}
proto::PlanMode ToProto(PlanMode m) {
  switch (m) {
    case PlanMode::kDirect: return proto::DIRECT;
    case PlanMode::kGoalSampling: return proto::GOAL_SAMPLING;
    case PlanMode::kMultiStep: return proto::MULTI_STEP;
    case PlanMode::kModelBased: return proto::MODEL_BASED;
    case PlanMode::kPusherStages: return proto::PUSHER_STAGES;
  }
  TDM_CHECK(false, "ToText: plan mode {} is not a valid PlanMode", static_cast<int>(m));
  return proto::DIRECT;
}

void FromProto(const proto::ControlConfig& p, ControlConfig* c) {
  if (p.has_mode()) c->mode = FromProto(p.mode());
  if (p.has_use_planner_service()) c->use_planner_service = p.use_planner_service();
  if (p.has_plan_timeout_ms()) c->plan_timeout_ms = p.plan_timeout_ms();
  if (p.has_use_cem()) c->use_cem = p.use_cem();
  if (p.has_num_candidates()) c->num_candidates = p.num_candidates();
  if (p.has_segment_steps()) c->segment_steps = p.segment_steps();
  if (p.has_best_effort()) c->best_effort = p.best_effort();
  if (p.has_num_planners()) c->num_planners = p.num_planners();
}
void ToProto(const ControlConfig& c, proto::ControlConfig* p) {
  p->set_mode(ToProto(c.mode));
  p->set_use_planner_service(c.use_planner_service);
  p->set_plan_timeout_ms(c.plan_timeout_ms);
  p->set_use_cem(c.use_cem);
  p->set_num_candidates(c.num_candidates);
  p->set_segment_steps(c.segment_steps);
  p->set_best_effort(c.best_effort);
  p->set_num_planners(c.num_planners);
}
void FromProto(const proto::PlannerConfig& p, PlannerConfig* c) {
  if (p.has_threads()) c->threads = p.threads();
  if (p.has_num_candidates()) c->num_candidates = p.num_candidates();
  if (p.has_cem_iterations()) c->cem_iterations = p.cem_iterations();
  if (p.has_cem_population()) c->cem_population = p.cem_population();
  if (p.has_cem_elite_fraction()) c->cem_elite_fraction = p.cem_elite_fraction();
  if (p.has_segment_steps()) c->segment_steps = p.segment_steps();
  if (p.has_intermediate_margin()) c->intermediate_margin = p.intermediate_margin();
  if (p.has_constraint_weight()) c->constraint_weight = p.constraint_weight();
  if (p.has_model_sequences()) c->model_sequences = p.model_sequences();
  if (p.has_model_horizon()) c->model_horizon = p.model_horizon();
  if (p.has_precision()) {
    c->precision = p.precision() == proto::PlannerConfig::BF16 ? PlannerPrecision::kBf16 : PlannerPrecision::kFp32;
  }
}
void ToProto(const PlannerConfig& c, proto::PlannerConfig* p) {
  p->set_threads(c.threads);
  p->set_num_candidates(c.num_candidates);
  p->set_cem_iterations(c.cem_iterations);
  p->set_cem_population(c.cem_population);
  p->set_cem_elite_fraction(c.cem_elite_fraction);
  p->set_segment_steps(c.segment_steps);
  p->set_intermediate_margin(c.intermediate_margin);
  p->set_constraint_weight(c.constraint_weight);
  p->set_model_sequences(c.model_sequences);
  p->set_model_horizon(c.model_horizon);
  p->set_precision(c.precision == PlannerPrecision::kBf16 ? proto::PlannerConfig::BF16 : proto::PlannerConfig::FP32);
}

void FromProto(const proto::RobotConfig& p, RobotConfig* c) {
  if (p.has_use_bridge()) c->use_bridge = p.use_bridge();
  if (p.has_channel_prefix()) c->channel_prefix = p.channel_prefix();
  if (p.has_lcm_url()) c->lcm_url = p.lcm_url();
  if (p.has_status_timeout_ms()) c->status_timeout_ms = p.status_timeout_ms();
  if (p.has_max_weights_lag()) c->max_weights_lag = p.max_weights_lag();
  if (p.has_max_weights_age_s()) c->max_weights_age_s = p.max_weights_age_s();
  if (p.has_torque_scale()) c->torque_scale = p.torque_scale();
  if (p.has_joint_limit_margin()) c->joint_limit_margin = p.joint_limit_margin();
  if (p.has_max_joint_velocity()) c->max_joint_velocity = p.max_joint_velocity();
  if (p.has_reset_kp()) c->reset_kp = p.reset_kp();
  if (p.has_reset_kd()) c->reset_kd = p.reset_kd();
  if (p.has_reset_position_tolerance()) c->reset_position_tolerance = p.reset_position_tolerance();
  if (p.has_reset_velocity_tolerance()) c->reset_velocity_tolerance = p.reset_velocity_tolerance();
  if (p.has_reset_timeout_s()) c->reset_timeout_s = p.reset_timeout_s();
  if (p.has_sim_rate_hz()) c->sim_rate_hz = p.sim_rate_hz();
  if (p.has_command_expiry_ms()) c->command_expiry_ms = p.command_expiry_ms();
  if (p.has_expiry_action()) {
    c->expiry_action = p.expiry_action() == proto::RobotConfig::ZERO_TORQUE ? ExpiryAction::kZeroTorque
                                                                              : ExpiryAction::kHold;
  }
  if (p.has_sim_heartbeat_ms()) c->sim_heartbeat_ms = p.sim_heartbeat_ms();
}
void ToProto(const RobotConfig& c, proto::RobotConfig* p) {
  p->set_use_bridge(c.use_bridge);
  p->set_channel_prefix(c.channel_prefix);
  p->set_lcm_url(c.lcm_url);
  p->set_status_timeout_ms(c.status_timeout_ms);
  p->set_max_weights_lag(c.max_weights_lag);
  p->set_max_weights_age_s(c.max_weights_age_s);
  p->set_torque_scale(c.torque_scale);
  p->set_joint_limit_margin(c.joint_limit_margin);
  p->set_max_joint_velocity(c.max_joint_velocity);
  p->set_reset_kp(c.reset_kp);
  p->set_reset_kd(c.reset_kd);
  p->set_reset_position_tolerance(c.reset_position_tolerance);
  p->set_reset_velocity_tolerance(c.reset_velocity_tolerance);
  p->set_reset_timeout_s(c.reset_timeout_s);
  p->set_sim_rate_hz(c.sim_rate_hz);
  p->set_command_expiry_ms(c.command_expiry_ms);
  p->set_expiry_action(c.expiry_action == ExpiryAction::kZeroTorque ? proto::RobotConfig::ZERO_TORQUE
                                                                     : proto::RobotConfig::HOLD);
  p->set_sim_heartbeat_ms(c.sim_heartbeat_ms);
}

// absent fields keep the struct's defaults (common/config.h)
void FromProto(const proto::NetworkConfig& p, const std::string& path, const PresentSet& present,
               NetworkConfig* c) {
  if (present.count(path + ".hidden") > 0) c->hidden.assign(p.hidden().begin(), p.hidden().end());
  if (p.has_activation()) c->activation = FromProto(p.activation());
}

ExperimentConfig FromProto(const proto::ExperimentConfig& p, const PresentSet& present) {
  ExperimentConfig c;
  if (p.task().has_name()) c.task.name = p.task().name();
  if (p.task().has_horizon()) c.task.horizon = p.task().horizon();
  if (p.has_algorithm()) c.algorithm = FromProto(p.algorithm());
  if (p.has_critic_structure()) c.critic_structure = FromProto(p.critic_structure());
  FromProto(p.critic(), "critic", present, &c.critic);
  FromProto(p.policy(), "policy", present, &c.policy);
  if (p.replay().has_capacity()) c.replay.capacity = p.replay().capacity();

  const proto::RelabelConfig& r = p.relabel();
  if (r.has_strategy()) c.relabel.strategy = FromProto(r.strategy());
  if (r.has_rollout_goal_fraction()) c.relabel.rollout_goal_fraction = r.rollout_goal_fraction();
  if (r.has_tau_max()) c.relabel.tau_max = r.tau_max();

  const proto::OptimConfig& o = p.optim();
  if (o.has_batch_size()) c.optim.batch_size = o.batch_size();
  if (o.has_critic_lr()) c.optim.critic_lr = o.critic_lr();
  if (o.has_policy_lr()) c.optim.policy_lr = o.policy_lr();
  if (o.has_adam_beta1()) c.optim.adam_beta1 = o.adam_beta1();
  if (o.has_adam_beta2()) c.optim.adam_beta2 = o.adam_beta2();
  if (o.has_adam_eps()) c.optim.adam_eps = o.adam_eps();
  if (o.has_reward_scale()) c.optim.reward_scale = o.reward_scale();
  if (o.has_discount()) c.optim.discount = o.discount();
  if (o.has_loss()) c.optim.loss = FromProto(o.loss());
  if (o.has_huber_delta()) c.optim.huber_delta = o.huber_delta();
  if (o.has_target_update()) c.optim.target_update = FromProto(o.target_update());
  if (o.has_polyak()) c.optim.polyak = o.polyak();
  if (o.has_hard_update_period()) c.optim.hard_update_period = o.hard_update_period();
  if (o.has_sparse_reward_threshold()) c.optim.sparse_reward_threshold = o.sparse_reward_threshold();
  if (o.has_dynamics_normalization_episodes()) {
    c.optim.dynamics_normalization_episodes = o.dynamics_normalization_episodes();
  }
  if (o.has_policy_pre_activation_weight()) {
    c.optim.policy_pre_activation_weight = o.policy_pre_activation_weight();
  }

  if (p.has_updates_per_env_step()) c.updates_per_env_step = p.updates_per_env_step();
  if (p.exploration().has_ou_theta()) c.exploration.ou_theta = p.exploration().ou_theta();
  if (p.exploration().has_ou_sigma()) c.exploration.ou_sigma = p.exploration().ou_sigma();
  if (p.eval().has_every_env_steps()) c.eval.every_env_steps = p.eval().every_env_steps();
  if (p.eval().has_episodes()) c.eval.episodes = p.eval().episodes();
  if (p.has_seed()) c.seed = p.seed();

  const proto::RunConfig& run = p.run();
  if (run.has_name()) c.run.name = run.name();
  if (run.has_output_dir()) c.run.output_dir = run.output_dir();
  if (run.has_env_steps()) c.run.env_steps = run.env_steps();
  if (run.has_checkpoint_every_env_steps()) c.run.checkpoint_every_env_steps = run.checkpoint_every_env_steps();
  if (run.has_progress_every_s()) c.run.progress_every_s = run.progress_every_s();
  if (run.has_threads()) c.run.threads = run.threads();
  FromProto(p.control(), &c.control);
  FromProto(p.eval_control(), &c.eval_control);
  FromProto(p.planner(), &c.planner);
  FromProto(p.robot(), &c.robot);
  return c;
}

void ToProto(const NetworkConfig& c, proto::NetworkConfig* p) {
  for (int width : c.hidden) p->add_hidden(width);
  p->set_activation(ToProto(c.activation));
}

// every field set, so the printed text spells everything out
proto::ExperimentConfig ToProto(const ExperimentConfig& c) {
  proto::ExperimentConfig p;
  p.mutable_task()->set_name(c.task.name);
  p.mutable_task()->set_horizon(c.task.horizon);
  p.set_algorithm(ToProto(c.algorithm));
  p.set_critic_structure(ToProto(c.critic_structure));
  ToProto(c.critic, p.mutable_critic());
  ToProto(c.policy, p.mutable_policy());
  p.mutable_replay()->set_capacity(c.replay.capacity);

  proto::RelabelConfig* r = p.mutable_relabel();
  r->set_strategy(ToProto(c.relabel.strategy));
  r->set_rollout_goal_fraction(c.relabel.rollout_goal_fraction);
  r->set_tau_max(c.relabel.tau_max);

  proto::OptimConfig* o = p.mutable_optim();
  o->set_batch_size(c.optim.batch_size);
  o->set_critic_lr(c.optim.critic_lr);
  o->set_policy_lr(c.optim.policy_lr);
  o->set_adam_beta1(c.optim.adam_beta1);
  o->set_adam_beta2(c.optim.adam_beta2);
  o->set_adam_eps(c.optim.adam_eps);
  o->set_reward_scale(c.optim.reward_scale);
  o->set_discount(c.optim.discount);
  o->set_loss(ToProto(c.optim.loss));
  o->set_huber_delta(c.optim.huber_delta);
  o->set_target_update(ToProto(c.optim.target_update));
  o->set_polyak(c.optim.polyak);
  o->set_hard_update_period(c.optim.hard_update_period);
  o->set_policy_pre_activation_weight(c.optim.policy_pre_activation_weight);
  o->set_sparse_reward_threshold(c.optim.sparse_reward_threshold);
  o->set_dynamics_normalization_episodes(c.optim.dynamics_normalization_episodes);

  p.set_updates_per_env_step(c.updates_per_env_step);
  p.mutable_exploration()->set_ou_theta(c.exploration.ou_theta);
  p.mutable_exploration()->set_ou_sigma(c.exploration.ou_sigma);
  p.mutable_eval()->set_every_env_steps(c.eval.every_env_steps);
  p.mutable_eval()->set_episodes(c.eval.episodes);
  p.set_seed(c.seed);

  proto::RunConfig* run = p.mutable_run();
  run->set_name(c.run.name);
  run->set_output_dir(c.run.output_dir);
  run->set_env_steps(c.run.env_steps);
  run->set_checkpoint_every_env_steps(c.run.checkpoint_every_env_steps);
  run->set_progress_every_s(c.run.progress_every_s);
  run->set_threads(c.run.threads);
  ToProto(c.control, p.mutable_control());
  ToProto(c.eval_control, p.mutable_eval_control());
  ToProto(c.planner, p.mutable_planner());
  ToProto(c.robot, p.mutable_robot());
  return p;
}

// ---------------------------------------------------------------------------------------
// required fields and validation

std::vector<std::string> MissingRequired(const proto::ExperimentConfig& p,
                                         const std::vector<std::string>& known_tasks) {
  std::vector<std::string> problems;
  if (!p.task().has_name()) {
    problems.push_back(known_tasks.empty()
                           ? std::string("task.name: missing (required; expected a registered task name)")
                           : "task.name: missing (required; expected one of " + Join(known_tasks, ", ") + ")");
  }
  if (!p.has_seed()) problems.push_back("seed: missing (required; expected an integer in [0, 2^64))");
  if (!p.run().has_name()) problems.push_back("run.name: missing (required; expected a run folder name)");
  if (!p.run().has_env_steps()) problems.push_back("run.env_steps: missing (required; expected > 0)");
  return problems;
}

// collects "path: value (expected ...)" lines
class Problems {
 public:
  template <typename T>
  void Expect(bool ok, const std::string& path, const T& value, const std::string& expected) {
    if (!ok) lines_.push_back(fmt::format("{}: {} (expected {})", path, value, expected));
  }
  void Add(std::string line) { lines_.push_back(std::move(line)); }
  std::vector<std::string>& lines() { return lines_; }

 private:
  std::vector<std::string> lines_;
};

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

bool IsSafeFolderName(const std::string& name) {
  if (name.empty() || name.size() > 128 || name[0] == '.') return false;
  for (char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                    ch == '.' || ch == '_' || ch == '-';
    if (!ok) return false;
  }
  return true;
}

void CheckNetwork(const NetworkConfig& net, const std::string& path, Problems* problems) {
  constexpr int kMaxWidth = 1 << 16;
  for (size_t i = 0; i < net.hidden.size(); ++i) {
    const int width = net.hidden[i];
    problems->Expect(width > 0 && width <= kMaxWidth, fmt::format("{}.hidden[{}]", path, i), width,
                     fmt::format("a width in [1, {}]", kMaxWidth));
  }
  const int activation = static_cast<int>(net.activation);
  problems->Expect(net.activation == Activation::kRelu || net.activation == Activation::kSoftplus,
                   path + ".activation", activation, "RELU or SOFTPLUS");
}

std::vector<std::string> ValidationProblems(const ExperimentConfig& c, const std::vector<std::string>& known_tasks) {
  Problems p;
  // NaN fails every range test below: each test is written as "value is inside"

  // task
  if (c.task.name.empty()) {
    p.Add("task.name: \"\" (expected a registered task name)");
  } else if (!known_tasks.empty()) {
    bool known = false;
    for (const std::string& task : known_tasks) known = known || task == c.task.name;
    p.Expect(known, "task.name", Quoted(c.task.name), "one of " + Join(known_tasks, ", "));
  }
  p.Expect(c.task.horizon >= 0, "task.horizon", c.task.horizon, ">= 0; 0 = the task's own");

  // algorithm and networks
  p.Expect(c.optim.dynamics_normalization_episodes >= 1, "optim.dynamics_normalization_episodes",
           c.optim.dynamics_normalization_episodes, ">= 1");
  p.Expect(c.optim.sparse_reward_threshold > 0 && std::isfinite(c.optim.sparse_reward_threshold), "optim.sparse_reward_threshold", c.optim.sparse_reward_threshold, "> 0, finite");
  if (!IsTdm(c.algorithm)) {
    // baselines have no horizon: the tau input stays 0; they plan with nothing but the policy
    p.Expect(c.relabel.tau_max == 0, "relabel.tau_max", c.relabel.tau_max,
             "0 for a baseline (DDPG, DDPG_SPARSE, HER have no horizon input)");
    const bool model_based = c.algorithm == Algorithm::kModelBased;
    const PlanMode mode = model_based ? PlanMode::kModelBased : PlanMode::kDirect;
    const char* expected = model_based ? "model_based for MODEL_BASED (MPC through the learned dynamics)"
                                       : "DIRECT for a baseline (the planner needs a TDM critic)";
    p.Expect(c.control.mode == mode, "control.mode", PlanModeName(c.control.mode), expected);
    p.Expect(c.eval_control.mode == mode, "eval_control.mode", PlanModeName(c.eval_control.mode), expected);
    p.Expect(!c.control.use_planner_service, "control.use_planner_service", "true",
             "false for a baseline (it plans in process)");
  }
  p.Expect(c.critic_structure == CriticStructure::kVectorized || c.critic_structure == CriticStructure::kScalar,
           "critic_structure", static_cast<int>(c.critic_structure), "VECTORIZED or SCALAR");
  CheckNetwork(c.critic, "critic", &p);
  CheckNetwork(c.policy, "policy", &p);

  // replay and relabelling
  p.Expect(c.replay.capacity > 0, "replay.capacity", c.replay.capacity, "> 0");
  if (c.replay.capacity > 0 && c.optim.batch_size > 0) {
    p.Expect(c.replay.capacity >= c.optim.batch_size, "replay.capacity", c.replay.capacity,
             fmt::format(">= optim.batch_size = {}", c.optim.batch_size));
  }
  p.Expect(c.relabel.strategy == GoalStrategy::kFuture || c.relabel.strategy == GoalStrategy::kBuffer ||
               c.relabel.strategy == GoalStrategy::kRollout,
           "relabel.strategy", static_cast<int>(c.relabel.strategy), "FUTURE, BUFFER or ROLLOUT");
  p.Expect(c.relabel.rollout_goal_fraction >= 0.0 && c.relabel.rollout_goal_fraction <= 1.0,
           "relabel.rollout_goal_fraction", c.relabel.rollout_goal_fraction, "in [0, 1]");
  p.Expect(c.relabel.tau_max >= 0, "relabel.tau_max", c.relabel.tau_max, ">= 0");

  // optimisation
  const OptimConfig& o = c.optim;
  p.Expect(o.batch_size > 0, "optim.batch_size", o.batch_size, "> 0");
  p.Expect(o.critic_lr > 0.0 && o.critic_lr <= 1.0, "optim.critic_lr", o.critic_lr, "in (0, 1]");
  p.Expect(o.policy_lr > 0.0 && o.policy_lr <= 1.0, "optim.policy_lr", o.policy_lr, "in (0, 1]");
  p.Expect(o.adam_beta1 >= 0.0 && o.adam_beta1 < 1.0, "optim.adam_beta1", o.adam_beta1, "in [0, 1)");
  p.Expect(o.adam_beta2 >= 0.0 && o.adam_beta2 < 1.0, "optim.adam_beta2", o.adam_beta2, "in [0, 1)");
  p.Expect(o.adam_eps > 0.0 && std::isfinite(o.adam_eps), "optim.adam_eps", o.adam_eps, "> 0, finite");
  p.Expect(o.reward_scale > 0.0 && std::isfinite(o.reward_scale), "optim.reward_scale", o.reward_scale,
           "> 0, finite");
  p.Expect(o.discount > 0.0 && o.discount <= 1.0, "optim.discount", o.discount, "in (0, 1]");
  p.Expect(o.loss == CriticLoss::kHuber || o.loss == CriticLoss::kMse, "optim.loss", static_cast<int>(o.loss),
           "HUBER or MSE");
  p.Expect(o.huber_delta > 0.0 && std::isfinite(o.huber_delta), "optim.huber_delta", o.huber_delta, "> 0, finite");
  p.Expect(o.target_update == TargetUpdate::kPolyak || o.target_update == TargetUpdate::kHard, "optim.target_update",
           static_cast<int>(o.target_update), "POLYAK or HARD");
  p.Expect(o.polyak >= 0.0 && o.polyak < 1.0, "optim.polyak", o.polyak, "in [0, 1)");
  p.Expect(o.hard_update_period > 0, "optim.hard_update_period", o.hard_update_period, "> 0");
  p.Expect(o.policy_pre_activation_weight >= 0.0 && std::isfinite(o.policy_pre_activation_weight),
           "optim.policy_pre_activation_weight", o.policy_pre_activation_weight, ">= 0, finite");
  p.Expect(c.updates_per_env_step > 0, "updates_per_env_step", c.updates_per_env_step, "> 0");

  // exploration and evaluation
  p.Expect(c.exploration.ou_theta >= 0.0 && c.exploration.ou_theta <= 1.0, "exploration.ou_theta",
           c.exploration.ou_theta, "in [0, 1]");
  p.Expect(c.exploration.ou_sigma >= 0.0 && std::isfinite(c.exploration.ou_sigma), "exploration.ou_sigma",
           c.exploration.ou_sigma, ">= 0, finite");
  p.Expect(c.eval.every_env_steps >= 0, "eval.every_env_steps", c.eval.every_env_steps, ">= 0; 0 = never");
  if (c.eval.every_env_steps > 0) {
    p.Expect(c.eval.episodes >= 1, "eval.episodes", c.eval.episodes,
             fmt::format(">= 1 when eval.every_env_steps = {} > 0", c.eval.every_env_steps));
  } else {
    p.Expect(c.eval.episodes >= 0, "eval.episodes", c.eval.episodes, ">= 0");
  }

  // run
  p.Expect(IsSafeFolderName(c.run.name), "run.name", Quoted(c.run.name),
           "1-128 characters from [A-Za-z0-9._-], not starting with '.'");
  p.Expect(!c.run.output_dir.empty(), "run.output_dir", Quoted(c.run.output_dir), "a non-empty path");
  p.Expect(c.run.env_steps > 0, "run.env_steps", c.run.env_steps, "> 0");
  p.Expect(c.run.checkpoint_every_env_steps >= 0, "run.checkpoint_every_env_steps", c.run.checkpoint_every_env_steps,
           ">= 0; 0 = only at the end");
  p.Expect(c.run.progress_every_s > 0.0 && std::isfinite(c.run.progress_every_s), "run.progress_every_s",
           c.run.progress_every_s, "> 0 s, finite");
  p.Expect(c.run.threads == 1 || c.run.threads == 2, "run.threads", c.run.threads, "1 or 2");

  // action sources and the planner
  for (const auto& [path, control] : {std::pair<std::string, const ControlConfig*>{"control", &c.control},
                                      {"eval_control", &c.eval_control}}) {
    p.Expect(control->plan_timeout_ms > 0 && std::isfinite(control->plan_timeout_ms), path + ".plan_timeout_ms",
             control->plan_timeout_ms, "> 0 ms, finite");
    p.Expect(control->num_candidates >= 0 && control->num_candidates <= 1000000, path + ".num_candidates",
             control->num_candidates, "in [0, 1000000]; 0 = the planner's default");
    p.Expect(control->segment_steps >= 0, path + ".segment_steps", control->segment_steps,
             ">= 0; 0 = the planner's default");
    p.Expect(control->num_planners >= 0 && control->num_planners <= 1024, path + ".num_planners",
             control->num_planners, "in [0, 1024]; 0 = any planner");
  }
  p.Expect(!c.eval_control.use_planner_service, "eval_control.use_planner_service", "true",
           "false: evaluation plans in process");
  const PlannerConfig& pl = c.planner;
  p.Expect(pl.threads == 1 || pl.threads == 2, "planner.threads", pl.threads, "1 or 2");
  p.Expect(pl.num_candidates >= 1 && pl.num_candidates <= 1000000, "planner.num_candidates", pl.num_candidates,
           "in [1, 1000000]");
  p.Expect(pl.cem_iterations >= 0 && pl.cem_iterations <= 100, "planner.cem_iterations", pl.cem_iterations,
           "in [0, 100]");
  p.Expect(pl.cem_population >= 2 && pl.cem_population <= 1000000, "planner.cem_population", pl.cem_population,
           "in [2, 1000000]");
  p.Expect(pl.cem_elite_fraction > 0 && pl.cem_elite_fraction <= 1, "planner.cem_elite_fraction",
           pl.cem_elite_fraction, "in (0, 1]");
  p.Expect(pl.segment_steps >= 1, "planner.segment_steps", pl.segment_steps, ">= 1");
  p.Expect(pl.intermediate_margin >= 0 && std::isfinite(pl.intermediate_margin), "planner.intermediate_margin",
           pl.intermediate_margin, ">= 0, finite");
  p.Expect(pl.constraint_weight >= 0 && std::isfinite(pl.constraint_weight), "planner.constraint_weight",
           pl.constraint_weight, ">= 0, finite");
  p.Expect(pl.model_sequences >= 1 && pl.model_sequences <= 1000000, "planner.model_sequences", pl.model_sequences,
           "in [1, 1000000]");
  p.Expect(pl.model_horizon >= 1 && pl.model_horizon <= 1000, "planner.model_horizon", pl.model_horizon,
           "in [1, 1000]");

  // the hardware bridge and the robot stand-in
  const RobotConfig& ro = c.robot;
  auto positive = [&p](double v, const char* field, const char* unit) {
    p.Expect(v > 0 && std::isfinite(v), field, v, fmt::format("> 0 {}, finite", unit));
  };
  auto non_negative = [&p](double v, const char* field, const char* unit) {
    p.Expect(v >= 0 && std::isfinite(v), field, v, fmt::format(">= 0 {}, finite", unit));
  };
  p.Expect(std::all_of(ro.channel_prefix.begin(), ro.channel_prefix.end(),
                       [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_'; }) &&
               ro.channel_prefix.size() <= 64,
           "robot.channel_prefix", Quoted(ro.channel_prefix), "at most 64 characters from [A-Za-z0-9_]");
  positive(ro.status_timeout_ms, "robot.status_timeout_ms", "ms");
  p.Expect(ro.max_weights_lag >= 0, "robot.max_weights_lag", ro.max_weights_lag, ">= 0 versions");
  positive(ro.max_weights_age_s, "robot.max_weights_age_s", "s");
  p.Expect(ro.torque_scale > 0 && ro.torque_scale <= 1, "robot.torque_scale", ro.torque_scale, "in (0, 1]");
  non_negative(ro.joint_limit_margin, "robot.joint_limit_margin", "rad");
  positive(ro.max_joint_velocity, "robot.max_joint_velocity", "rad/s");
  non_negative(ro.reset_kp, "robot.reset_kp", "1/s^2");
  non_negative(ro.reset_kd, "robot.reset_kd", "1/s");
  positive(ro.reset_position_tolerance, "robot.reset_position_tolerance", "rad");
  positive(ro.reset_velocity_tolerance, "robot.reset_velocity_tolerance", "rad/s");
  positive(ro.reset_timeout_s, "robot.reset_timeout_s", "s");
  p.Expect(ro.sim_rate_hz >= 0 && ro.sim_rate_hz <= 2000, "robot.sim_rate_hz", ro.sim_rate_hz,
           "in [0, 2000] Hz; 0 = lock-step");
  positive(ro.command_expiry_ms, "robot.command_expiry_ms", "ms");
  positive(ro.sim_heartbeat_ms, "robot.sim_heartbeat_ms", "ms");
  p.Expect(!(ro.use_bridge && c.control.use_planner_service && c.control.plan_timeout_ms >= ro.status_timeout_ms),
           "control.plan_timeout_ms", c.control.plan_timeout_ms,
           fmt::format("< robot.status_timeout_ms = {} with the bridge", ro.status_timeout_ms));
  return std::move(p.lines());
}

Status ProblemsStatus(const std::string& where, const std::vector<std::string>& problems) {
  std::string message = fmt::format("{}: {} problem{}:", where, problems.size(), problems.size() == 1 ? "" : "s");
  for (const std::string& line : problems) message += "\n  " + line;
  return InvalidArgumentError(std::move(message));
}

}  // namespace

Result<ExperimentConfig> ParseConfigText(const std::string& text, const std::vector<std::string>& overrides,
                                         const std::vector<std::string>& known_tasks,
                                         const std::string& source_name) {
  // parse; a hard syntax error leaves a partial message, so stop there
  ParsedText parsed = ParseText(text, source_name);
  std::vector<std::string> problems = std::move(parsed.problems);
  if (!parsed.complete) return ProblemsStatus("config " + source_name, problems);

  // overrides, in order; each bad one is listed
  for (const std::string& override_text : overrides) {
    std::optional<std::string> problem = ApplyOverride(override_text, &parsed.message, &parsed.present_repeated);
    if (problem) problems.push_back(std::move(*problem));
  }

  // required fields, then every value
  for (std::string& line : MissingRequired(parsed.message, known_tasks)) problems.push_back(std::move(line));
  ExperimentConfig config = FromProto(parsed.message, parsed.present_repeated);
  for (std::string& line : ValidationProblems(config, known_tasks)) problems.push_back(std::move(line));

  if (!problems.empty()) return ProblemsStatus("config " + source_name, problems);
  return config;
}

Result<ExperimentConfig> LoadConfigFile(const std::string& path, const std::vector<std::string>& overrides,
                                        const std::vector<std::string>& known_tasks) {
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    return NotFoundError(fmt::format("LoadConfigFile: cannot open \"{}\": {}", path, std::strerror(errno)));
  }
  std::ostringstream contents;
  contents << file.rdbuf();
  if (file.bad()) {
    return NotFoundError(fmt::format("LoadConfigFile: cannot read \"{}\": {}", path, std::strerror(errno)));
  }
  return ParseConfigText(contents.str(), overrides, known_tasks, path);
}

Status Validate(const ExperimentConfig& config, const std::vector<std::string>& known_tasks) {
  const std::vector<std::string> problems = ValidationProblems(config, known_tasks);
  if (problems.empty()) return OkStatus();
  return ProblemsStatus("config", problems);
}

std::string ToText(const ExperimentConfig& config) {
  TextFormat::Printer printer;
  printer.SetUseShortRepeatedPrimitives(true);
  std::string body;
  TDM_CHECK(printer.PrintToString(ToProto(config), &body), "ToText: printing the config failed");

  // the printer omits empty repeated fields; spell out a linear network as `hidden: []`
  for (const auto& [name, net] : {std::pair<const char*, const NetworkConfig*>{"critic", &config.critic},
                                  std::pair<const char*, const NetworkConfig*>{"policy", &config.policy}}) {
    if (!net->hidden.empty()) continue;
    const std::string opening = std::string(name) + " {\n";
    // a top-level block starts a line at column 0
    size_t at = body.compare(0, opening.size(), opening) == 0 ? 0 : body.find("\n" + opening);
    TDM_CHECK(at != std::string::npos, "ToText: no '{}' block in the printed config", name);
    if (at != 0) ++at;
    body.insert(at + opening.size(), "  hidden: []\n");
  }
  return "# tdm experiment config, fully resolved: every field spelled out (common/proto/config.proto)\n" + body;
}

namespace {
bool SameControl(const ControlConfig& a, const ControlConfig& b) {
  return a.mode == b.mode && a.use_planner_service == b.use_planner_service &&
         a.plan_timeout_ms == b.plan_timeout_ms && a.use_cem == b.use_cem && a.num_candidates == b.num_candidates &&
         a.segment_steps == b.segment_steps && a.best_effort == b.best_effort && a.num_planners == b.num_planners;
}
bool SameRobot(const RobotConfig& a, const RobotConfig& b) {
  return a.use_bridge == b.use_bridge && a.channel_prefix == b.channel_prefix && a.lcm_url == b.lcm_url &&
         a.status_timeout_ms == b.status_timeout_ms && a.max_weights_lag == b.max_weights_lag &&
         a.max_weights_age_s == b.max_weights_age_s && a.torque_scale == b.torque_scale &&
         a.joint_limit_margin == b.joint_limit_margin && a.max_joint_velocity == b.max_joint_velocity &&
         a.reset_kp == b.reset_kp && a.reset_kd == b.reset_kd &&
         a.reset_position_tolerance == b.reset_position_tolerance &&
         a.reset_velocity_tolerance == b.reset_velocity_tolerance && a.reset_timeout_s == b.reset_timeout_s &&
         a.sim_rate_hz == b.sim_rate_hz && a.command_expiry_ms == b.command_expiry_ms &&
         a.expiry_action == b.expiry_action && a.sim_heartbeat_ms == b.sim_heartbeat_ms;
}
bool SamePlanner(const PlannerConfig& a, const PlannerConfig& b) {
  return a.threads == b.threads && a.num_candidates == b.num_candidates && a.cem_iterations == b.cem_iterations &&
         a.cem_population == b.cem_population && a.cem_elite_fraction == b.cem_elite_fraction &&
         a.segment_steps == b.segment_steps && a.intermediate_margin == b.intermediate_margin &&
         a.constraint_weight == b.constraint_weight && a.model_sequences == b.model_sequences &&
         a.model_horizon == b.model_horizon && a.precision == b.precision;
}
}  // namespace

bool SameConfig(const ExperimentConfig& a, const ExperimentConfig& b) {
  auto same_net = [](const NetworkConfig& x, const NetworkConfig& y) {
    return x.hidden == y.hidden && x.activation == y.activation;
  };
  const OptimConfig& o = a.optim;
  const OptimConfig& q = b.optim;
  return a.task.name == b.task.name && a.task.horizon == b.task.horizon && a.algorithm == b.algorithm &&
         a.critic_structure == b.critic_structure && same_net(a.critic, b.critic) && same_net(a.policy, b.policy) &&
         a.replay.capacity == b.replay.capacity && a.relabel.strategy == b.relabel.strategy &&
         a.relabel.rollout_goal_fraction == b.relabel.rollout_goal_fraction &&
         a.relabel.tau_max == b.relabel.tau_max && o.batch_size == q.batch_size && o.critic_lr == q.critic_lr &&
         o.policy_lr == q.policy_lr && o.adam_beta1 == q.adam_beta1 && o.adam_beta2 == q.adam_beta2 &&
         o.adam_eps == q.adam_eps && o.reward_scale == q.reward_scale && o.discount == q.discount &&
         o.loss == q.loss && o.huber_delta == q.huber_delta && o.target_update == q.target_update &&
         o.polyak == q.polyak && o.hard_update_period == q.hard_update_period &&
         o.policy_pre_activation_weight == q.policy_pre_activation_weight &&
         o.sparse_reward_threshold == q.sparse_reward_threshold &&
         o.dynamics_normalization_episodes == q.dynamics_normalization_episodes &&
         a.updates_per_env_step == b.updates_per_env_step && a.exploration.ou_theta == b.exploration.ou_theta &&
         a.exploration.ou_sigma == b.exploration.ou_sigma && a.eval.every_env_steps == b.eval.every_env_steps &&
         a.eval.episodes == b.eval.episodes && a.seed == b.seed && a.run.name == b.run.name &&
         a.run.output_dir == b.run.output_dir && a.run.env_steps == b.run.env_steps &&
         a.run.checkpoint_every_env_steps == b.run.checkpoint_every_env_steps &&
         a.run.progress_every_s == b.run.progress_every_s && a.run.threads == b.run.threads &&
         SameControl(a.control, b.control) && SameControl(a.eval_control, b.eval_control) &&
         SamePlanner(a.planner, b.planner) && SameRobot(a.robot, b.robot);
}

}  // namespace tdm::common
