// progress.csv: rows round-trip with the learner's health, and a file written before the
// health columns existed still reads (its health NaN), so older runs resume.
#include "learner/run/progress.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "common/proto/checkpoint.pb.h"
#include "learner/run/checkpoint_io.h"

namespace tdm::learner {
namespace {

class ProgressCsv : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = (std::filesystem::temp_directory_path() / ("tdm_progress_" + std::to_string(::getpid()) + ".csv")).string();
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_;
};

TEST_F(ProgressCsv, RowsRoundTripWithTheirHealth) {
  ASSERT_TRUE(StartProgressCsv(path_).ok());
  EvalRow before;  // no updates yet: health NaN
  before.env_steps = 0;
  EvalRow r;
  r.env_steps = 500;
  r.updates = 2500;
  r.final_distance_mean = 0.25;
  r.q_min = -3.5;
  r.target_mean = -0.75;
  r.critic_grad_norm = 0.125;
  r.policy_grad_norm = 2.5;
  r.pre_tanh_saturated = 0.0625;
  r.actions_at_bound = 0.5;
  r.replay_age_mean = 249.5;
  r.rollout_goal_share = 0.25;
  r.tau_mean = 5.0;
  r.late_distance_mean = 0.375;
  ASSERT_TRUE(AppendProgressCsv(path_, before).ok());
  ASSERT_TRUE(AppendProgressCsv(path_, r).ok());
  auto rows = ReadProgressCsv(path_);
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_TRUE(std::isnan((*rows)[0].q_min));
  EXPECT_TRUE(std::isnan((*rows)[0].tau_mean));
  const EvalRow& b = (*rows)[1];
  EXPECT_EQ(b.env_steps, 500);
  EXPECT_EQ(b.q_min, -3.5);
  EXPECT_EQ(b.target_mean, -0.75);
  EXPECT_EQ(b.critic_grad_norm, 0.125);
  EXPECT_EQ(b.policy_grad_norm, 2.5);
  EXPECT_EQ(b.pre_tanh_saturated, 0.0625);
  EXPECT_EQ(b.actions_at_bound, 0.5);
  EXPECT_EQ(b.replay_age_mean, 249.5);
  EXPECT_EQ(b.rollout_goal_share, 0.25);
  EXPECT_EQ(b.tau_mean, 5.0);
  EXPECT_EQ(b.late_distance_mean, 0.375);
}

TEST_F(ProgressCsv, AFileFromBeforeTheHealthColumnsReadsWithNaNHealth) {
  {
    std::ofstream f(path_);
    f << "env_steps,updates,episodes,eval_final_distance_mean,eval_final_distance_std,critic_loss,policy_loss,q_mean,"
         "updates_per_s,env_steps_per_s,wall_s,replay_size,nonfinite_updates,sim_truncations,rejected_episodes\n"
         "1000,5000,40,0.1,0.05,0.01,0.2,-0.3,900.0,180.0,5.5,1000,0,0,0\n";
  }
  auto rows = ReadProgressCsv(path_);
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ((*rows)[0].updates, 5000);
  EXPECT_TRUE(std::isnan((*rows)[0].q_min));
  EXPECT_TRUE(std::isnan((*rows)[0].rollout_goal_share));
}

// a file with the health columns and no late distance (before docs/learning_health.md §9)
TEST_F(ProgressCsv, AFileFromBeforeTheLateDistanceReadsWithItNaN) {
  {
    std::ofstream f(path_);
    f << "env_steps,updates,episodes,eval_final_distance_mean,eval_final_distance_std,critic_loss,policy_loss,q_mean,"
         "updates_per_s,env_steps_per_s,wall_s,replay_size,nonfinite_updates,sim_truncations,rejected_episodes,"
         "q_min,target_mean,critic_grad_norm,policy_grad_norm,pre_tanh_saturated,actions_at_bound,replay_age_mean,"
         "rollout_goal_share,tau_mean\n"
         "1000,5000,40,0.1,0.05,0.01,0.2,-0.3,900.0,180.0,5.5,1000,0,0,0,-2,-1,0.5,0.25,0.1,0.2,300,0.3,4.5\n";
  }
  auto rows = ReadProgressCsv(path_);
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ((*rows)[0].tau_mean, 4.5);
  EXPECT_TRUE(std::isnan((*rows)[0].late_distance_mean));
  // written back (as a resume does), the row takes today's header, its missing column NaN
  ASSERT_TRUE(WriteProgressCsv(path_, *rows).ok());
  auto again = ReadProgressCsv(path_);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_EQ((*again)[0].tau_mean, 4.5);
  EXPECT_TRUE(std::isnan((*again)[0].late_distance_mean));
}

TEST_F(ProgressCsv, AHeaderOfNoGenerationIsRefused) {
  {
    std::ofstream f(path_);  // the health columns cut short: no tdm ever wrote this
    f << "env_steps,updates,episodes,eval_final_distance_mean,eval_final_distance_std,critic_loss,policy_loss,q_mean,"
         "updates_per_s,env_steps_per_s,wall_s,replay_size,nonfinite_updates,sim_truncations,rejected_episodes,"
         "q_min\n";
  }
  auto rows = ReadProgressCsv(path_);
  ASSERT_FALSE(rows.ok());
  EXPECT_EQ(rows.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(rows.status().message().find("line 1: not a progress header"), std::string::npos)
      << rows.status().ToString();
}

TEST_F(ProgressCsv, ARowWithTheWrongFieldCountIsRefusedNamingTheLine) {
  ASSERT_TRUE(StartProgressCsv(path_).ok());
  {
    std::ofstream f(path_, std::ios::app);
    f << "1000,5000,40,0.1,0.05,0.01,0.2,-0.3,900.0,180.0,5.5,1000,0,0,0\n";  // the old row under the new header
  }
  auto rows = ReadProgressCsv(path_);
  ASSERT_FALSE(rows.ok());
  EXPECT_NE(rows.status().message().find("line 2: 15 fields, expected 25"), std::string::npos)
      << rows.status().ToString();
}

// UpdateAverages: means over the updates since the last row, the smallest Q, the batch mix.
TEST(UpdateAverages, HealthIsTheMeanOverUpdatesAndTheMinOfQ) {
  UpdateAverages averages;
  Batch batch;
  batch.Resize(2, 2, 1, 4);
  batch.action << 1.0f, -1.0f, 0.5f, 0.0f, 0.999f, 0.2f, -0.3f, 0.1f;  // 3 of 8 within 0.001 of a bound
  batch.tau << 0, 2, 4, 6;
  std::vector<GoalProvenance> provenance = {{90, -1}, {80, 85}, {70, -1}, {60, 65}};
  UpdateStats a, b;
  a.q_min = -2.0;
  a.critic_grad_norm = 1.0;
  a.pre_tanh_saturated = 0.25;
  b.q_min = -5.0;
  b.critic_grad_norm = 3.0;
  b.pre_tanh_saturated = 0.75;
  for (const UpdateStats& s : {a, b}) {
    averages.Add(s);
    averages.AddHealth(s, batch, provenance, /*inserted=*/100);
  }
  EvalRow row;
  averages.MoveInto(&row);
  EXPECT_EQ(row.q_min, -5.0);
  EXPECT_EQ(row.critic_grad_norm, 2.0);
  EXPECT_EQ(row.pre_tanh_saturated, 0.5);
  EXPECT_EQ(row.actions_at_bound, 3.0 / 8.0);
  EXPECT_EQ(row.replay_age_mean, (9 + 19 + 29 + 39) / 4.0);
  EXPECT_EQ(row.rollout_goal_share, 0.5);
  EXPECT_EQ(row.tau_mean, 3.0);
  EvalRow next;  // restarted: a row without updates keeps NaN health
  averages.MoveInto(&next);
  EXPECT_TRUE(std::isnan(next.q_min));
}

// A checkpoint's update statistics: every field of the message survives Load and Save, so a
// field added to the proto and to UpdateAverages but not to checkpoint_io.cc's table fails here.
TEST(UpdateAveragesState, EveryFieldRoundTrips) {
  proto::UpdateAveragesState in;
  const google::protobuf::Descriptor& d = *in.GetDescriptor();
  const google::protobuf::Reflection& r = *in.GetReflection();
  for (int i = 0; i < d.field_count(); ++i) {
    const google::protobuf::FieldDescriptor* f = d.field(i);
    if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
      r.SetDouble(&in, f, 0.5 + i);  // a different value in each field
    } else {
      ASSERT_EQ(f->cpp_type(), google::protobuf::FieldDescriptor::CPPTYPE_INT64) << f->name();
      r.SetInt64(&in, f, 100 + i);
    }
  }
  proto::UpdateAveragesState out;
  SaveUpdateAverages(LoadUpdateAverages(in), &out);
  for (int i = 0; i < d.field_count(); ++i) {
    const google::protobuf::FieldDescriptor* f = d.field(i);
    EXPECT_TRUE(r.HasField(out, f)) << f->name() << " is not saved";
    if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
      EXPECT_EQ(r.GetDouble(out, f), 0.5 + i) << f->name();
    } else {
      EXPECT_EQ(r.GetInt64(out, f), 100 + i) << f->name();
    }
  }
}

}  // namespace
}  // namespace tdm::learner
