#pragma once
// The fixture the MuJoCo task tests share: any MuJoCo warning fails the test.

#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "actor/mujoco/tasks.h"

namespace tdm::actor {

// MuJoCo fixture: any MuJoCo warning fails the test.
class MujocoTasksTest : public ::testing::Test {
 protected:
  void SetUp() override {
    saved_warning_ = mju_user_warning;
    mju_user_warning = &FailOnWarning;
  }
  void TearDown() override { mju_user_warning = saved_warning_; }

  static std::unique_ptr<MujocoEnv> Make(const std::string& name, int horizon_override = 0) {
    Result<std::unique_ptr<MujocoEnv>> env = MakeTask(name, horizon_override);
    EXPECT_TRUE(env.ok()) << env.status().ToString();
    return env.ok() ? std::move(env).value() : nullptr;
  }

 private:
  static void FailOnWarning(const char* message) { ADD_FAILURE() << "unexpected MuJoCo warning: " << message; }
  void (*saved_warning_)(const char*) = nullptr;
};

inline std::vector<int> Range(int begin, int end) {
  std::vector<int> out;
  for (int i = begin; i < end; ++i) out.push_back(i);
  return out;
}

inline std::filesystem::path MakeTempDir(const std::string& stem) {
  std::string pattern = (std::filesystem::path(::testing::TempDir()) / (stem + "_XXXXXX")).string();
  EXPECT_NE(mkdtemp(pattern.data()), nullptr);
  return std::filesystem::path(pattern);
}

}  // namespace tdm::actor
