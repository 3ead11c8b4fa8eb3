#pragma once
// TdmEvaluator: the planner's hot loop. For N candidate goals g_i it computes
//   a_i = pi(s_i, g_i, tau)                      (the policy, eq. 9)
//   f_i = f(s_i, a_i, g_i, tau)                  (the critic's goal-space output)
//   p_i = g_i + (f_i - g_i) / (reward_scale * w) (the predicted goal-space state after tau + 1
//                                                  steps; Q = -|f - g| = -scale w |p - g|)
// in blocks of `block` candidates that go through both networks while their activations are
// still in cache (300 x 256 floats = 300 KB per layer), split across 1 or 2 threads.
// When every candidate shares one state (eq. 8 from the current state) the state and tau
// columns of the first layer are folded into its bias once per call, so the first GEMMs
// only multiply the goal (policy) and action+goal (critic) rows.
// Candidates of a tail block are padded by repeating the last candidate; their outputs are
// dropped.
// Not thread-safe: one owner thread calls Evaluate (it owns its worker thread).

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "common/config.h"
#include "common/env_spec.h"
#include "common/mlp.h"
#include "common/worker_thread.h"
#include "planner/bf16_gemm.h"

namespace tdm::planner {

using Clock = std::chrono::steady_clock;

// How the critic output maps back to states (the learner's reward settings).
struct CriticScaling {
  common::CriticStructure structure = common::CriticStructure::kVectorized;
  double reward_scale = 1.0;
  std::vector<double> goal_weights;  // goal_dim entries; empty = all 1
};

enum class Precision {
  kFp32,  // bit-for-bit the training networks' arithmetic (up to summation order)
  kBf16,  // bf16 weights and activations, fp32 accumulation (planner/bf16_gemm.h): faster on
          // AVX-512 BF16 machines, ~1% relative error in f
};

class TdmEvaluator {
 public:
  // `threads` 1 or 2; `block` >= 1 candidates per block (bf16 rounds it up to a multiple of
  // 12). kBf16 needs Bf16GemmAvailable() (checked) and Pack() after every weights change.
  TdmEvaluator(const common::EnvSpec& spec, const CriticScaling& scaling, int threads, int block,
               Precision precision = Precision::kFp32);

  // bf16 only: packs the networks' weights; Evaluate must then get the same networks.
  void Pack(const common::Mlp& policy, const common::Mlp& critic);
  Precision precision() const { return precision_; }
  ~TdmEvaluator();
  TdmEvaluator(const TdmEvaluator&) = delete;
  TdmEvaluator& operator=(const TdmEvaluator&) = delete;

  // states: obs_dim x 1 (shared by all) or obs_dim x N; goals: goal_dim x N; the same tau for
  // all. Writes actions (action_dim x N) and predicted (goal_dim x N). If `deadline` passes,
  // blocks not yet started are skipped: `done_columns` (if not null) gets 1 for evaluated
  // columns and 0 for skipped ones; returns false when any block was skipped.
  bool Evaluate(const common::Mlp& policy, const common::Mlp& critic, const Eigen::MatrixXf& states,
                const Eigen::MatrixXf& goals, int tau, Eigen::MatrixXf* actions, Eigen::MatrixXf* predicted,
                std::optional<Clock::time_point> deadline = std::nullopt, std::vector<char>* done_columns = nullptr);

  // GEMM multiply-adds of Evaluate per candidate with a shared state (for rooflines).
  static int64_t MacsPerCandidate(const common::MlpShape& policy, const common::MlpShape& critic,
                                  const common::EnvSpec& spec, bool shared_state);

  int threads() const { return threads_; }
  int block() const { return block_; }

 private:
  struct Scratch {
    std::vector<Eigen::MatrixXf> policy_layers, critic_layers;  // per layer output, (width x block)
    Eigen::MatrixXf policy_in, critic_in;                       // the varying first-layer rows of a block
    // bf16 path: inputs, hidden activations (ping-pong), fp32 outputs and softplus scratch
    std::vector<uint16_t> in_bf16, hidden_a, hidden_b;
    Eigen::MatrixXf out_f32, act_f32, hidden_f32;
  };
  struct PackedNet {
    Bf16Layer first_shared, first_full;         // layer 0 over the varying rows (shared / per-candidate state)
    std::vector<Bf16Layer> rest;                // layers 1..L-1
    std::vector<std::vector<float>> rest_bias;  // their biases, zero-padded to m_pad
  };
  void BlockBf16(Scratch& scratch, const common::Mlp& policy, const common::Mlp& critic, const Eigen::MatrixXf& states,
                 const Eigen::MatrixXf& goals, int begin, int count, Eigen::MatrixXf* actions,
                 Eigen::MatrixXf* predicted);
  // Runs one packed network; input bf16 (first.k_pad x block); returns fp32 (out_dim x block).
  void NetworkBf16(const common::Mlp& net, const PackedNet& packed, bool shared, const std::vector<float>& bias0,
                   Scratch& scratch, Eigen::MatrixXf* out);
  void RunBlocks(int thread, int num_threads, int num_blocks, const common::Mlp& policy, const common::Mlp& critic,
                 const Eigen::MatrixXf& states, const Eigen::MatrixXf& goals, Eigen::MatrixXf* actions,
                 Eigen::MatrixXf* predicted, std::optional<Clock::time_point> deadline, std::vector<char>* block_done);
  // One network over the varying rows `x` of a block (the first layer uses `bias0` and the
  // weight columns from `first_col`); returns the output (out_dim x block), post activation.
  static const Eigen::MatrixXf& NetworkBlock(const common::Mlp& net, const Eigen::VectorXf& bias0, int first_col,
                                             const Eigen::MatrixXf& x, std::vector<Eigen::MatrixXf>* layers);

  common::EnvSpec spec_;
  Eigen::VectorXf inverse_scale_;  // 1 / (reward_scale * w_j), 0 where that is 0
  int threads_;
  int block_;
  std::unique_ptr<common::WorkerThread> worker_;
  Scratch scratch_[2];
  Eigen::VectorXf policy_bias0_, critic_bias0_;  // first-layer biases with the fixed rows folded in
  Precision precision_;
  PackedNet packed_policy_, packed_critic_;
  bool packed_ = false;
  std::vector<float> policy_bias0_pad_, critic_bias0_pad_;  // padded to the packed first layers
};

}  // namespace tdm::planner
