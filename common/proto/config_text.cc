// Text format -> proto, with every problem named by line:col and field path (config_internal.h).

#include "common/proto/config_internal.h"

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

namespace tdm::common::config_internal {

namespace pb = ::google::protobuf;
using TextFormat = pb::TextFormat;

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
namespace {

void FindFieldPaths(const pb::Descriptor* descriptor, const std::string& prefix, const std::string& name,
                    std::vector<std::string>* paths) {
  for (int i = 0; i < descriptor->field_count(); ++i) {
    const pb::FieldDescriptor* field = descriptor->field(i);
    const std::string path = JoinPath(prefix, field->name());
    if (field->name() == name) paths->push_back(path);
    if (field->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE && !field->is_repeated()) {
      FindFieldPaths(field->message_type(), path, name, paths);
    }
  }
}

}  // namespace

std::string UnknownFieldProblem(const std::string& path, const std::string& name, const pb::Descriptor* parent) {
  std::string problem = fmt::format("{}: unknown field (fields of {}: {})", path, parent->name(), FieldNames(parent));
  std::vector<std::string> candidates;
  FindFieldPaths(proto::ExperimentConfig::descriptor(), "", name, &candidates);
  if (!candidates.empty()) problem += "; did you mean " + Join(candidates, " or ") + "?";
  return problem;
}

namespace {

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

}  // namespace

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
        parsed.problems.push_back(where + ": " + UnknownFieldProblem(JoinPath(prefix, field_name), field_name, parent));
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

}  // namespace tdm::common::config_internal
