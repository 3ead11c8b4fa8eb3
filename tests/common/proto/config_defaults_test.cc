// Task and overlay files say only what differs from the defaults (common/config.h), and the
// check behind it (RestatedDefaults) finds what it should.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/config.h"
#include "common/proto/config_io.h"

namespace tdm::common {
namespace {

std::string DeployConfig(const std::string& name) { return std::string(TDM_SOURCE_DIR) + "/deploy/configs/" + name; }

// Task and overlay files say only what differs from common/config.h's defaults: a line that
// writes a field with its default value must say why in its comment, with the word "default"
// ("= default, pinned: ..."). An overlay's line may restate a default that some task file
// changes (the overlay puts it back). A changed default then reaches every task.
TEST(ConfigIo, TaskAndOverlayFilesSayOnlyWhatDiffers) {
  auto read = [](const std::string& path) {
    std::ifstream in(path);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  std::vector<std::string> tasks, overlays;
  for (const auto& entry : std::filesystem::directory_iterator(DeployConfig(""))) {
    if (entry.path().extension() == ".pbtxt") tasks.push_back(entry.path().string());
  }
  for (const auto& entry : std::filesystem::directory_iterator(DeployConfig("algorithms"))) {
    if (entry.path().extension() == ".pbtxt") overlays.push_back(entry.path().string());
  }
  ASSERT_GE(tasks.size(), 7u);
  ASSERT_GE(overlays.size(), 5u);
  // the fields some task file sets to a value of its own: an overlay may put those back
  std::set<std::string> changed_by_tasks;
  for (const std::string& task : tasks) {
    auto written = WrittenFields(read(task), task);
    ASSERT_TRUE(written.ok()) << written.status().ToString();
    auto restated = RestatedDefaults(read(task), task);
    ASSERT_TRUE(restated.ok());
    std::set<std::string> same;
    for (const RestatedDefault& r : *restated) same.insert(r.path);
    for (const std::string& path : *written) {
      if (same.count(path) == 0) changed_by_tasks.insert(path);
    }
  }
  int unexplained = 0;
  for (const std::string& file : tasks) {
    auto restated = RestatedDefaults(read(file), file);
    ASSERT_TRUE(restated.ok()) << restated.status().ToString();
    for (const RestatedDefault& r : *restated) {
      const std::string comment =
          r.line_text.find('#') == std::string::npos ? "" : r.line_text.substr(r.line_text.find('#'));
      if (comment.find("default") == std::string::npos) {
        ++unexplained;
        ADD_FAILURE() << file << ":" << r.line << ": " << r.path << " is set to its default without a comment "
                      << "saying why (\"default\"): " << r.line_text;
      }
    }
  }
  for (const std::string& file : overlays) {
    auto restated = RestatedDefaults(read(file), file);
    ASSERT_TRUE(restated.ok()) << restated.status().ToString();
    for (const RestatedDefault& r : *restated) {
      if (changed_by_tasks.count(r.path) > 0) continue;  // puts back what a task changed
      const std::string comment =
          r.line_text.find('#') == std::string::npos ? "" : r.line_text.substr(r.line_text.find('#'));
      if (comment.find("default") == std::string::npos) {
        ++unexplained;
        ADD_FAILURE() << file << ":" << r.line << ": " << r.path << " is set to its default, which no task "
                      << "changes, without a comment saying why (\"default\"): " << r.line_text;
      }
    }
  }
  EXPECT_EQ(unexplained, 0);
}

// The check finds what it should: a restated default with its line, and nothing else.
TEST(ConfigIo, RestatedDefaultsNameTheFieldAndItsLine) {
  const std::string text =
      "task { name: \"point2d\" }\n"
      "optim {\n"
      "  batch_size: 128  # the default\n"
      "  critic_lr: 0.002\n"
      "}\n"
      "critic { hidden: [300, 300] }\n";
  auto restated = RestatedDefaults(text, "t.pbtxt");
  ASSERT_TRUE(restated.ok()) << restated.status().ToString();
  std::vector<std::string> paths;
  for (const RestatedDefault& r : *restated) paths.push_back(r.path + "@" + std::to_string(r.line));
  ExperimentConfig defaults;
  const bool hidden_default = defaults.critic.hidden == std::vector<int>{300, 300};
  std::vector<std::string> expected = {"optim.batch_size@3"};
  if (hidden_default) expected.push_back("critic.hidden@6");
  std::sort(paths.begin(), paths.end());
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(paths, expected);
  EXPECT_FALSE(RestatedDefaults("optim { batch_size: }", "bad.pbtxt").ok());
}

}  // namespace
}  // namespace tdm::common
