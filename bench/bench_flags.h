#pragma once
// The bench binaries' command lines, through the parser the apps use (common/proto/cli.h):
// --help lists a binary's flags with their defaults, and an unknown flag, a flag without its
// value or a value that is not a number in range ends the program with exit code 2 and a
// message naming the flag, the value and what was expected. Benches used to read their flags
// with atoi, which turned "--repeats 5x" into 5 and "--seconds two" into 0.

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "common/proto/cli.h"
#include "common/status.h"

namespace tdm::bench {

class BenchFlags {
 public:
  // Parses argv against `flags`. Returns the flags, or the exit code when the program should
  // stop now (0 after --help, 2 on an error, already reported on stderr).
  static std::variant<BenchFlags, int> Parse(int argc, char** argv, const std::string& program,
                                             const std::string& summary, const std::vector<common::CliFlag>& flags) {
    auto parsed = common::ParseFlags(argc, argv, program, summary, flags);
    if (const int* code = std::get_if<int>(&parsed)) return *code;
    return BenchFlags(program, std::move(std::get<0>(parsed)));
  }

  // The flag's value, an integer in [lo, hi].
  int64_t Int(const std::string& name, int64_t lo, int64_t hi) const {
    const Result<int64_t> v = common::FlagInteger(values_, name);
    if (!v.ok()) Fail(v.status().message());
    if (*v < lo || *v > hi) Fail(Range(name, std::to_string(*v), std::to_string(lo), std::to_string(hi)));
    return *v;
  }
  // The flag's value, a number in [lo, hi].
  double Number(const std::string& name, double lo, double hi) const {
    const Result<double> v = common::FlagNumber(values_, name);
    if (!v.ok()) Fail(v.status().message());
    if (!(*v >= lo && *v <= hi)) Fail(Range(name, values_.at(name), Short(lo), Short(hi)));
    return *v;
  }
  // The flag's text as given (or its default).
  const std::string& Text(const std::string& name) const { return values_.at(name); }
  // The flag's text, which must be one of `allowed` ("" reads as "empty" in the message).
  const std::string& Choice(const std::string& name, const std::vector<std::string>& allowed) const {
    const std::string& text = values_.at(name);
    if (std::find(allowed.begin(), allowed.end(), text) == allowed.end()) Fail(NotOneOf(name, text, allowed));
    return text;
  }
  // A comma-separated list, each item one of `allowed`.
  std::vector<std::string> ChoiceList(const std::string& name, const std::vector<std::string>& allowed) const {
    std::vector<std::string> items = Items(name);
    for (const std::string& item : items) {
      if (std::find(allowed.begin(), allowed.end(), item) == allowed.end())
        Fail(NotOneOf(name, values_.at(name), allowed) + ", comma-separated");
    }
    return items;
  }
  // A comma-separated list of integers, each in [lo, hi] ("1,2").
  std::vector<int> IntList(const std::string& name, int lo, int hi) const {
    std::vector<int> out;
    for (const std::string& item : Items(name)) {
      const Result<int64_t> v = common::FlagInteger({{name, item}}, name);
      if (!v.ok() || *v < lo || *v > hi) {
        Fail(name + ": '" + values_.at(name) + "' (expected comma-separated integers in [" + std::to_string(lo) + ", " +
             std::to_string(hi) + "])");
      }
      out.push_back(static_cast<int>(*v));
    }
    return out;
  }
  // A comma-separated list of numbers, each in [lo, hi] ("5000,10000").
  std::vector<double> NumberList(const std::string& name, double lo, double hi) const {
    std::vector<double> out;
    for (const std::string& item : Items(name)) {
      const Result<double> v = common::FlagNumber({{name, item}}, name);
      if (!v.ok() || !(*v >= lo && *v <= hi)) {
        Fail(name + ": '" + values_.at(name) + "' (expected comma-separated numbers in [" + Short(lo) + ", " +
             Short(hi) + "])");
      }
      out.push_back(*v);
    }
    return out;
  }

 private:
  BenchFlags(std::string program, std::map<std::string, std::string> values)
      : program_(std::move(program)), values_(std::move(values)) {}

  std::vector<std::string> Items(const std::string& name) const {
    std::vector<std::string> items;
    const std::string& text = values_.at(name);
    for (size_t begin = 0; begin <= text.size();) {
      const size_t end = std::min(text.find(',', begin), text.size());
      items.push_back(text.substr(begin, end - begin));
      begin = end + 1;
    }
    return items;
  }
  static std::string Short(double x) {
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "%g", x);
    return buffer;
  }
  static std::string NotOneOf(const std::string& name, const std::string& value,
                              const std::vector<std::string>& allowed) {
    std::string list;
    for (size_t i = 0; i < allowed.size(); ++i) {
      list += (i == 0 ? "" : i + 1 == allowed.size() ? " or " : ", ") + (allowed[i].empty() ? "empty" : allowed[i]);
    }
    return name + ": '" + value + "' (expected " + list + ")";
  }
  static std::string Range(const std::string& name, const std::string& value, const std::string& lo,
                           const std::string& hi) {
    return name + ": '" + value + "' (expected in [" + lo + ", " + hi + "])";
  }
  [[noreturn]] void Fail(const std::string& message) const {
    std::fprintf(stderr, "%s: %s\n", program_.c_str(), message.c_str());
    std::exit(2);
  }

  std::string program_;
  std::map<std::string, std::string> values_;
};

}  // namespace tdm::bench
