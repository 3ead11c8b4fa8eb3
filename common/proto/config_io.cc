// The config pipeline's public face (config_io.h): files and overlays in, the plain struct
// out, and back to text. The work is done by the pieces in config_internal.h.

#include "common/proto/config_io.h"

#include <google/protobuf/text_format.h>
#include <google/protobuf/util/message_differencer.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "common/check.h"
#include "common/config_checks.h"
#include "common/proto/config.pb.h"
#include "common/proto/config_internal.h"

namespace tdm::common {
namespace {

namespace pb = ::google::protobuf;
namespace ci = config_internal;

Result<std::string> ReadFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return NotFoundError(fmt::format("LoadConfigFile: cannot open \"{}\": {}", path, std::strerror(errno)));
  std::ostringstream contents;
  contents << file.rdbuf();
  if (file.bad())
    return NotFoundError(fmt::format("LoadConfigFile: cannot read \"{}\": {}", path, std::strerror(errno)));
  return contents.str();
}

// One or more config texts, each merged onto the ones before it, then the overrides; every
// problem of every stage is listed.
Result<ExperimentConfig> Resolve(const std::vector<std::pair<std::string, std::string>>& sources,
                                 const std::vector<std::string>& overrides,
                                 const std::vector<std::string>& known_tasks) {
  std::string where;
  for (const auto& source : sources) where += (where.empty() ? "" : " + ") + source.first;
  proto::ExperimentConfig merged;
  ci::PresentSet present;
  std::vector<std::string> problems;
  bool complete = true;
  for (const auto& [name, text] : sources) {
    ci::ParsedText parsed = ci::ParseText(text, name);
    for (std::string& line : parsed.problems) problems.push_back(std::move(line));
    // a hard syntax error leaves a partial message: report, but merge nothing more
    if (!parsed.complete) complete = false;
    if (complete) ci::MergeOverlay(parsed.message, parsed.present_repeated, &merged, &present);
  }
  if (!complete) return ProblemsToStatus("config " + where, problems);

  // overrides, in order; each bad one is listed
  for (const std::string& override_text : overrides) {
    std::optional<std::string> problem = ci::ApplyOverride(override_text, &merged, &present);
    if (problem) problems.push_back(std::move(*problem));
  }

  // required fields, then every value
  for (std::string& line : ci::MissingRequired(merged, known_tasks)) problems.push_back(std::move(line));
  ExperimentConfig config = ci::FromProto(merged, present);
  for (std::string& line : ci::ValidationProblems(config, known_tasks)) problems.push_back(std::move(line));

  if (!problems.empty()) return ProblemsToStatus("config " + where, problems);
  return config;
}

}  // namespace

namespace {

// Every written field's path, and whether it equals the default's value, depth first.
void WalkWritten(const google::protobuf::Message& message, const google::protobuf::Message& defaults,
                 const std::string& prefix, const ci::PresentSet& present,
                 std::vector<std::pair<std::string, bool>>* out) {
  const google::protobuf::Descriptor* descriptor = message.GetDescriptor();
  const google::protobuf::Reflection* reflection = message.GetReflection();
  for (int i = 0; i < descriptor->field_count(); ++i) {
    const google::protobuf::FieldDescriptor* field = descriptor->field(i);
    const std::string path = ci::JoinPath(prefix, field->name());
    if (field->is_repeated()) {
      if (present.count(path) == 0) continue;
      const int n = reflection->FieldSize(message, field);
      bool same = n == defaults.GetReflection()->FieldSize(defaults, field);
      for (int k = 0; same && k < n; ++k) {
        std::string a, b;
        google::protobuf::TextFormat::PrintFieldValueToString(message, field, k, &a);
        google::protobuf::TextFormat::PrintFieldValueToString(defaults, field, k, &b);
        same = a == b;
      }
      out->emplace_back(path, same);
    } else if (field->type() == google::protobuf::FieldDescriptor::TYPE_MESSAGE) {
      if (reflection->HasField(message, field)) {
        WalkWritten(reflection->GetMessage(message, field), defaults.GetReflection()->GetMessage(defaults, field), path,
                    present, out);
      }
    } else if (reflection->HasField(message, field)) {
      std::string a, b;
      google::protobuf::TextFormat::PrintFieldValueToString(message, field, -1, &a);
      google::protobuf::TextFormat::PrintFieldValueToString(defaults, field, -1, &b);
      out->emplace_back(path, a == b);
    }
  }
}

Result<std::vector<std::pair<std::string, bool>>> Written(const std::string& text, const std::string& source_name) {
  ci::ParsedText parsed = ci::ParseText(text, source_name);
  if (!parsed.complete || !parsed.problems.empty()) return ProblemsToStatus("config " + source_name, parsed.problems);
  const proto::ExperimentConfig defaults = ci::ToProto(ExperimentConfig{});
  std::vector<std::pair<std::string, bool>> out;
  WalkWritten(parsed.message, defaults, "", parsed.present_repeated, &out);
  return out;
}

// path -> the 1-based line that writes it, from the text's one-field-per-line layout
// ("name {" opens a block, "}" closes it, "name: value" writes a field)
std::map<std::string, std::pair<int, std::string>> FieldLines(const std::string& text) {
  std::map<std::string, std::pair<int, std::string>> lines;
  std::vector<std::string> stack;
  std::istringstream in(text);
  std::string raw;
  for (int number = 1; std::getline(in, raw); ++number) {
    std::string line = raw.substr(0, raw.find('#'));
    size_t at = 0;
    while (at < line.size()) {
      while (at < line.size() && std::isspace(static_cast<unsigned char>(line[at]))) ++at;
      if (at >= line.size()) break;
      if (line[at] == '}') {
        if (!stack.empty()) stack.pop_back();
        ++at;
        continue;
      }
      size_t end = at;
      while (end < line.size() && (std::isalnum(static_cast<unsigned char>(line[end])) || line[end] == '_')) ++end;
      if (end == at) break;  // a value, a list: not a name
      const std::string name = line.substr(at, end - at);
      size_t next = end;
      while (next < line.size() && std::isspace(static_cast<unsigned char>(line[next]))) ++next;
      std::string path;
      for (const std::string& part : stack) path += part + ".";
      path += name;
      if (next < line.size() && line[next] == '{') {
        stack.push_back(name);
        at = next + 1;
      } else {
        lines.emplace(path, std::make_pair(number, raw));
        // one field per line; the blocks it closes ("task { name: \"x\" }"), outside quotes
        bool quoted = false;
        for (size_t k = next; k < line.size(); ++k) {
          if (line[k] == '"' && (k == 0 || line[k - 1] != '\\')) quoted = !quoted;
          if (!quoted && line[k] == '}' && !stack.empty()) stack.pop_back();
        }
        break;
      }
    }
  }
  return lines;
}

}  // namespace

Result<std::vector<RestatedDefault>> RestatedDefaults(const std::string& text, const std::string& source_name) {
  TDM_ASSIGN_OR_RETURN(auto written, Written(text, source_name));
  const auto lines = FieldLines(text);
  std::vector<RestatedDefault> out;
  // the required fields (config_validate.cc MissingRequired) must be written whatever their value
  static const std::set<std::string> kRequired = {"task.name", "seed", "run.name", "run.env_steps"};
  for (const auto& [path, same] : written) {
    if (!same || kRequired.count(path) > 0) continue;
    RestatedDefault restated;
    restated.path = path;
    if (auto it = lines.find(path); it != lines.end()) {
      restated.line = it->second.first;
      restated.line_text = it->second.second;
    }
    out.push_back(std::move(restated));
  }
  return out;
}

Result<std::vector<std::string>> WrittenFields(const std::string& text, const std::string& source_name) {
  TDM_ASSIGN_OR_RETURN(auto written, Written(text, source_name));
  std::vector<std::string> out;
  for (const auto& entry : written) out.push_back(entry.first);
  return out;
}

Result<ExperimentConfig> ParseConfigText(const std::string& text, const std::vector<std::string>& overrides,
                                         const std::vector<std::string>& known_tasks, const std::string& source_name) {
  return Resolve({{source_name, text}}, overrides, known_tasks);
}

Result<ExperimentConfig> LoadConfigFile(const std::string& path, const std::vector<std::string>& overrides,
                                        const std::vector<std::string>& known_tasks) {
  return LoadConfigFiles({path}, overrides, known_tasks);
}

Result<ExperimentConfig> LoadConfigFiles(const std::vector<std::string>& paths,
                                         const std::vector<std::string>& overrides,
                                         const std::vector<std::string>& known_tasks) {
  if (paths.empty()) return InvalidArgumentError("LoadConfigFiles: no config file (expected at least one)");
  std::vector<std::pair<std::string, std::string>> sources;
  for (const std::string& path : paths) {
    Result<std::string> text = ReadFile(path);
    if (!text.ok()) return text.status();
    sources.emplace_back(path, std::move(text).value());
  }
  return Resolve(sources, overrides, known_tasks);
}

Status Validate(const ExperimentConfig& config, const std::vector<std::string>& known_tasks) {
  const std::vector<std::string> problems = ci::ValidationProblems(config, known_tasks);
  if (problems.empty()) return OkStatus();
  return ProblemsToStatus("config", problems);
}

std::string ToText(const ExperimentConfig& config) {
  pb::TextFormat::Printer printer;
  printer.SetUseShortRepeatedPrimitives(true);
  std::string body;
  TDM_CHECK(printer.PrintToString(ci::ToProto(config), &body), "ToText: printing the config failed");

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

bool SameConfig(const ExperimentConfig& a, const ExperimentConfig& b) {
  // every field is set on both sides, and doubles compare exactly (NaN equals nothing)
  return pb::util::MessageDifferencer::Equals(ci::ToProto(a), ci::ToProto(b));
}

std::string AlgorithmName(Algorithm algorithm) {
  const pb::EnumValueDescriptor* value =
      proto::ExperimentConfig::Algorithm_descriptor()->FindValueByNumber(static_cast<int>(algorithm));
  return value == nullptr ? fmt::format("Algorithm({})", static_cast<int>(algorithm)) : value->name();
}

std::string CriticStructureName(CriticStructure structure) {
  const pb::EnumValueDescriptor* value =
      proto::ExperimentConfig::CriticStructure_descriptor()->FindValueByNumber(static_cast<int>(structure));
  return value == nullptr ? fmt::format("CriticStructure({})", static_cast<int>(structure)) : value->name();
}

}  // namespace tdm::common
