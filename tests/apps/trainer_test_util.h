#pragma once
// What the trainer tests share: the point2d deploy config in a folder of the test's own, a
// Trainer over the real MuJoCo task, and the fixture that removes the folder.

#include <unistd.h>
#include <filesystem>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "actor/mujoco/tasks.h"
#include "apps/trainer.h"
#include "common/proto/config_io.h"

namespace tdm::apps::trainer_testing {

inline common::ExperimentConfig Point2dConfig(const std::string& out_dir, const std::string& name) {
  auto config = common::LoadConfigFile(std::string(TDM_SOURCE_DIR) + "/deploy/configs/point2d.pbtxt",
                                       {"run.output_dir=" + out_dir, "run.name=" + name}, actor::TaskNames());
  EXPECT_TRUE(config.ok()) << config.status().ToString();
  return *config;
}

inline std::unique_ptr<Trainer> MakeTrainer(const common::ExperimentConfig& config) {
  auto env = actor::MakeTask(config.task);
  auto eval_env = actor::MakeTask(config.task);
  EXPECT_TRUE(env.ok() && eval_env.ok());
  auto trainer = Trainer::Create(config, common::ToText(config), std::move(env).value(), std::move(eval_env).value());
  EXPECT_TRUE(trainer.ok()) << trainer.status().ToString();
  return std::move(trainer).value();
}

class TrainerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("tdm_trainer_test_" + std::to_string(::getpid()));
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

}  // namespace tdm::apps::trainer_testing
