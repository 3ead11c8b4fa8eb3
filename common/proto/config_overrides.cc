// "--set path.to.field=value" onto the config proto (config_internal.h).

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
namespace {

namespace pb = ::google::protobuf;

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
    case pb::FieldDescriptor::CPPTYPE_MESSAGE: return false;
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

}  // namespace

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
          return fmt::format(
              "{}: {}: element \"{}\" of \"{}\" is not valid (expected a comma-separated list, "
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

namespace {

void CopyScalar(const pb::Message& from, const pb::FieldDescriptor* field, pb::Message* to) {
  const pb::Reflection* r = from.GetReflection();
  const pb::Reflection* w = to->GetReflection();
  switch (field->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32: w->SetInt32(to, field, r->GetInt32(from, field)); return;
    case pb::FieldDescriptor::CPPTYPE_INT64: w->SetInt64(to, field, r->GetInt64(from, field)); return;
    case pb::FieldDescriptor::CPPTYPE_UINT32: w->SetUInt32(to, field, r->GetUInt32(from, field)); return;
    case pb::FieldDescriptor::CPPTYPE_UINT64: w->SetUInt64(to, field, r->GetUInt64(from, field)); return;
    case pb::FieldDescriptor::CPPTYPE_DOUBLE: w->SetDouble(to, field, r->GetDouble(from, field)); return;
    case pb::FieldDescriptor::CPPTYPE_FLOAT: w->SetFloat(to, field, r->GetFloat(from, field)); return;
    case pb::FieldDescriptor::CPPTYPE_BOOL: w->SetBool(to, field, r->GetBool(from, field)); return;
    case pb::FieldDescriptor::CPPTYPE_ENUM: w->SetEnum(to, field, r->GetEnum(from, field)); return;
    case pb::FieldDescriptor::CPPTYPE_STRING: w->SetString(to, field, r->GetString(from, field)); return;
    case pb::FieldDescriptor::CPPTYPE_MESSAGE: break;
  }
  TDM_CHECK(false, "CopyScalar: {} is a message", field->full_name());
}

void MergeMessage(const pb::Message& overlay, const PresentSet& overlay_present, const std::string& prefix,
                  pb::Message* base, PresentSet* base_present) {
  const pb::Descriptor* descriptor = overlay.GetDescriptor();
  const pb::Reflection* from = overlay.GetReflection();
  const pb::Reflection* to = base->GetReflection();
  for (int i = 0; i < descriptor->field_count(); ++i) {
    const pb::FieldDescriptor* field = descriptor->field(i);
    const std::string path = JoinPath(prefix, field->name());
    if (field->is_repeated()) {
      // written in the overlay (even as []): replaces the list whole, as an override does
      if (overlay_present.count(path) == 0) continue;
      to->ClearField(base, field);
      for (int k = 0; k < from->FieldSize(overlay, field); ++k) {
        switch (field->cpp_type()) {
          case pb::FieldDescriptor::CPPTYPE_INT32:
            to->AddInt32(base, field, from->GetRepeatedInt32(overlay, field, k));
            break;
          default:
            TDM_CHECK(false, "MergeOverlay: repeated field {} of type {} is not handled", path, field->cpp_type_name());
        }
      }
      base_present->insert(path);
    } else if (from->HasField(overlay, field)) {
      if (field->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        MergeMessage(from->GetMessage(overlay, field), overlay_present, path, to->MutableMessage(base, field),
                     base_present);
      } else {
        CopyScalar(overlay, field, base);
      }
    }
  }
}

}  // namespace

void MergeOverlay(const proto::ExperimentConfig& overlay, const PresentSet& overlay_present,
                  proto::ExperimentConfig* base, PresentSet* base_present) {
  MergeMessage(overlay, overlay_present, "", base, base_present);
}

}  // namespace tdm::common::config_internal
