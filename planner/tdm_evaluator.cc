#include "planner/tdm_evaluator.h"

#include <algorithm>
#include <atomic>

#include "common/check.h"
#include "common/elementwise.h"
#include "common/gemm.h"

namespace tdm::planner {

using common::Mlp;
using Eigen::MatrixXf;
using Eigen::VectorXf;

TdmEvaluator::TdmEvaluator(const common::EnvSpec& spec, const CriticScaling& scaling, int threads, int block,
                           Precision precision)
    : spec_(spec), threads_(threads), block_(block), precision_(precision) {
  TDM_CHECK(threads == 1 || threads == 2, "TdmEvaluator: threads is {}, expected 1 or 2", threads);
  TDM_CHECK(block >= 1, "TdmEvaluator: block is {}, expected >= 1", block);
  if (precision == Precision::kBf16) {
    TDM_CHECK(Bf16GemmAvailable(), "TdmEvaluator: bf16 precision needs a CPU with AVX-512 BF16");
    block_ = (block + kBf16Columns - 1) / kBf16Columns * kBf16Columns;
  }
  const int g = spec.goal_dim();
  TDM_CHECK(scaling.goal_weights.empty() || static_cast<int>(scaling.goal_weights.size()) == g,
            "TdmEvaluator: {} goal weights, expected {}", scaling.goal_weights.size(), g);
  inverse_scale_.resize(g);
  for (int j = 0; j < g; ++j) {
    const double w = scaling.goal_weights.empty() ? 1.0 : scaling.goal_weights[j];
    const double s = scaling.reward_scale * w;
    inverse_scale_[j] = s > 0 ? static_cast<float>(1.0 / s) : 0.0f;
  }
  if (threads == 2) worker_ = std::make_unique<common::WorkerThread>();
}

TdmEvaluator::~TdmEvaluator() = default;

int64_t TdmEvaluator::MacsPerCandidate(const common::MlpShape& policy, const common::MlpShape& critic,
                                       const common::EnvSpec& spec, bool shared_state) {
  int64_t macs = policy.ForwardMacsPerSample() + critic.ForwardMacsPerSample();
  if (shared_state) {
    // the state and tau columns of both first layers are folded into their biases
    const int folded = spec.observation_dim + 1;
    macs -= static_cast<int64_t>(folded) * policy.out_dim(0) + static_cast<int64_t>(folded) * critic.out_dim(0);
  }
  return macs;
}

const MatrixXf& TdmEvaluator::NetworkBlock(const Mlp& net, const VectorXf& bias0, int first_col, const MatrixXf& x,
                                           std::vector<MatrixXf>* layers) {
  const common::MlpShape& shape = net.shape();
  const int num_layers = shape.num_layers();
  const int n = static_cast<int>(x.cols());
  layers->resize(num_layers);
  const MatrixXf* input = &x;
  for (int l = 0; l < num_layers; ++l) {
    MatrixXf& out = (*layers)[l];
    out.resize(shape.out_dim(l), n);  // no-op after the first block
    const bool hidden = l + 1 < num_layers;
    common::GemmArgs gemm;
    gemm.m = shape.out_dim(l);
    gemm.n = n;
    gemm.k = static_cast<int>(input->rows());
    gemm.a = net.weight(l).data() + (l == 0 ? static_cast<int64_t>(first_col) * gemm.m : 0);
    gemm.lda = gemm.m;
    gemm.b = input->data();
    gemm.ldb = gemm.k;
    gemm.c = out.data();
    gemm.ldc = gemm.m;
    gemm.bias = l == 0 ? bias0.data() : net.bias(l).data();
    const bool normed = hidden && shape.layer_norm;
    const bool relu = hidden && shape.activation == common::Activation::kRelu;
    gemm.epilogue = relu && !normed ? common::GemmEpilogue::kBiasRelu : common::GemmEpilogue::kBias;
    common::Gemm(gemm);
    if (normed) common::LayerNormColumns(&out, nullptr);
    if (normed && relu) {
      out = out.cwiseMax(0.0f);
    } else if (hidden && shape.activation == common::Activation::kSoftplus) {
      common::Elementwise().softplus_forward(out.data(), out.size());
    } else if (!hidden && shape.output_activation == common::OutputActivation::kTanh) {
      common::Elementwise().tanh_forward(out.data(), out.size(), out.data());
    }
    input = &out;
  }
  return layers->back();
}

void TdmEvaluator::RunBlocks(int thread, int num_threads, int num_blocks, const Mlp& policy, const Mlp& critic,
                             const MatrixXf& states, const MatrixXf& goals, MatrixXf* actions, MatrixXf* predicted,
                             std::optional<Clock::time_point> deadline, std::vector<char>* block_done) {
  const int o = spec_.observation_dim, g = spec_.goal_dim(), a = spec_.action_dim;
  const bool shared = states.cols() == 1;
  const int n_total = static_cast<int>(goals.cols());
  Scratch& scratch = scratch_[thread];
  // varying first-layer rows: shared state -> [g] and [a; g]; per-candidate -> [s; g], [s; a; g]
  const int policy_rows = shared ? g : o + g;
  const int critic_rows = shared ? a + g : o + a + g;
  scratch.policy_in.resize(policy_rows, block_);
  scratch.critic_in.resize(critic_rows, block_);
  for (int b = thread; b < num_blocks; b += num_threads) {
    if (deadline && Clock::now() >= *deadline) break;
    const int begin = b * block_;
    const int count = std::min(block_, n_total - begin);
    if (precision_ == Precision::kBf16) {
      BlockBf16(scratch, policy, critic, states, goals, begin, count, actions, predicted);
      (*block_done)[b] = 1;
      continue;
    }
    for (int c = 0; c < block_; ++c) {
      const int src = begin + std::min(c, count - 1);  // pad the tail with the last candidate
      if (shared) {
        scratch.policy_in.col(c) = goals.col(src);
      } else {
        scratch.policy_in.col(c).head(o) = states.col(src);
        scratch.policy_in.col(c).tail(g) = goals.col(src);
      }
    }
    const MatrixXf& act =
        NetworkBlock(policy, policy_bias0_, shared ? o : 0, scratch.policy_in, &scratch.policy_layers);
    const int a_row = shared ? 0 : o;
    for (int c = 0; c < block_; ++c) {
      if (!shared) scratch.critic_in.col(c).head(o) = scratch.policy_in.col(c).head(o);
      scratch.critic_in.col(c).segment(a_row, a) = act.col(c);
      scratch.critic_in.col(c).tail(g) = scratch.policy_in.col(c).tail(g);
    }
    const MatrixXf& f = NetworkBlock(critic, critic_bias0_, shared ? o : 0, scratch.critic_in, &scratch.critic_layers);
    actions->middleCols(begin, count) = act.leftCols(count);
    // p = g + (f - g) / (scale w)
    predicted->middleCols(begin, count) =
        goals.middleCols(begin, count) +
        ((f.leftCols(count) - goals.middleCols(begin, count)).array().colwise() * inverse_scale_.array()).matrix();
    (*block_done)[b] = 1;
  }
}

namespace {

std::vector<float> PaddedBias(const Eigen::VectorXf& bias, int m_pad) {
  std::vector<float> out(m_pad, 0.0f);
  for (int i = 0; i < bias.size(); ++i) out[i] = bias[i];
  return out;
}

}  // namespace

void TdmEvaluator::Pack(const Mlp& policy, const Mlp& critic) {
  if (precision_ != Precision::kBf16) return;
  const int o = spec_.observation_dim, g = spec_.goal_dim(), a = spec_.action_dim;
  auto pack = [&](const Mlp& net, int shared_rows, int full_rows, PackedNet* out) {
    const int m0 = net.shape().out_dim(0);
    out->first_shared = PackBf16(net.weight(0).data() + static_cast<int64_t>(o) * m0, m0, m0, shared_rows);
    out->first_full = PackBf16(net.weight(0).data(), m0, m0, full_rows);
    out->rest.clear();
    out->rest_bias.clear();
    int prev_pad = out->first_full.m_pad;
    for (int l = 1; l < net.num_layers(); ++l) {
      const int m = net.shape().out_dim(l), k = net.shape().in_dim(l);
      out->rest.push_back(PackBf16(net.weight(l).data(), m, m, k, prev_pad));
      out->rest_bias.push_back(PaddedBias(net.bias(l), out->rest.back().m_pad));
      prev_pad = out->rest.back().m_pad;
    }
  };
  pack(policy, g, o + g, &packed_policy_);
  pack(critic, a + g, o + a + g, &packed_critic_);
  packed_ = true;
}

void TdmEvaluator::NetworkBf16(const Mlp& net, const PackedNet& packed, bool shared, const std::vector<float>& bias0,
                               Scratch& scratch, MatrixXf* out) {
  const int layers = net.num_layers();
  const int n = block_;
  const uint16_t* x = scratch.in_bf16.data();
  for (int l = 0; l < layers; ++l) {
    const Bf16Layer& layer = l == 0 ? (shared ? packed.first_shared : packed.first_full) : packed.rest[l - 1];
    const float* bias = l == 0 ? bias0.data() : packed.rest_bias[l - 1].data();
    if (l + 1 == layers) {
      out->resize(layer.m, n);
      Bf16ForwardF32(layer, x, n, bias, Bf16Epilogue::kBias, out->data(), layer.m);
      if (net.shape().output_activation == common::OutputActivation::kTanh) {
        common::Elementwise().tanh_forward(out->data(), out->size(), out->data());
      }
      return;
    }
    std::vector<uint16_t>& buf = (l % 2 == 0) ? scratch.hidden_a : scratch.hidden_b;
    buf.resize(static_cast<size_t>(layer.m_pad) * n);
    if (net.shape().activation == common::Activation::kRelu) {
      Bf16Forward(layer, x, n, bias, Bf16Epilogue::kBiasRelu, buf.data());
    } else {
      // softplus in fp32, then back to bf16; padded rows stay 0 for the next layer's zero columns
      scratch.hidden_f32.setZero(layer.m_pad, n);
      Bf16ForwardF32(layer, x, n, bias, Bf16Epilogue::kBias, scratch.hidden_f32.data(), layer.m_pad);
      MatrixXf& h = scratch.hidden_f32;
      common::Elementwise().softplus_forward(h.data(), h.size());
      h.bottomRows(layer.m_pad - layer.m).setZero();
      ToBf16(h.data(), buf.data(), h.size());
    }
    x = buf.data();
  }
}

void TdmEvaluator::BlockBf16(Scratch& scratch, const Mlp& policy, const Mlp& critic, const MatrixXf& states,
                             const MatrixXf& goals, int begin, int count, MatrixXf* actions, MatrixXf* predicted) {
  const int o = spec_.observation_dim, g = spec_.goal_dim(), a = spec_.action_dim;
  const bool shared = states.cols() == 1;
  const int n = block_;
  // policy input rows: [g] (shared state) or [s; g]
  const Bf16Layer& p0 = shared ? packed_policy_.first_shared : packed_policy_.first_full;
  scratch.in_bf16.assign(static_cast<size_t>(p0.k_pad) * n, 0);
  for (int c = 0; c < n; ++c) {
    const int src = begin + std::min(c, count - 1);
    uint16_t* col = scratch.in_bf16.data() + static_cast<size_t>(c) * p0.k_pad;
    int r = 0;
    if (!shared) {
      for (int d = 0; d < o; ++d) col[r++] = ToBf16(states(d, src));
    }
    for (int d = 0; d < g; ++d) col[r++] = ToBf16(goals(d, src));
  }
  NetworkBf16(policy, packed_policy_, shared, policy_bias0_pad_, scratch, &scratch.act_f32);
  // critic input rows: [a; g] or [s; a; g]
  const Bf16Layer& c0 = shared ? packed_critic_.first_shared : packed_critic_.first_full;
  scratch.in_bf16.assign(static_cast<size_t>(c0.k_pad) * n, 0);
  for (int c = 0; c < n; ++c) {
    const int src = begin + std::min(c, count - 1);
    uint16_t* col = scratch.in_bf16.data() + static_cast<size_t>(c) * c0.k_pad;
    int r = 0;
    if (!shared) {
      for (int d = 0; d < o; ++d) col[r++] = ToBf16(states(d, src));
    }
    for (int d = 0; d < a; ++d) col[r++] = ToBf16(scratch.act_f32(d, c));
    for (int d = 0; d < g; ++d) col[r++] = ToBf16(goals(d, src));
  }
  NetworkBf16(critic, packed_critic_, shared, critic_bias0_pad_, scratch, &scratch.out_f32);
  actions->middleCols(begin, count) = scratch.act_f32.leftCols(count);
  predicted->middleCols(begin, count) =
      goals.middleCols(begin, count) +
      ((scratch.out_f32.leftCols(count) - goals.middleCols(begin, count)).array().colwise() * inverse_scale_.array())
          .matrix();
}

bool TdmEvaluator::Evaluate(const Mlp& policy, const Mlp& critic, const MatrixXf& states, const MatrixXf& goals,
                            int tau, MatrixXf* actions, MatrixXf* predicted, std::optional<Clock::time_point> deadline,
                            std::vector<char>* done_columns) {
  const int o = spec_.observation_dim, g = spec_.goal_dim(), a = spec_.action_dim;
  const int n = static_cast<int>(goals.cols());
  TDM_CHECK(goals.rows() == g && states.rows() == o && (states.cols() == 1 || states.cols() == n),
            "TdmEvaluator: states {}x{} goals {}x{}, expected {}x(1 or N) and {}xN", states.rows(), states.cols(),
            goals.rows(), goals.cols(), o, g);
  TDM_CHECK(policy.shape().input_dim == o + g + 1 && policy.shape().output_dim == a &&
                critic.shape().input_dim == o + a + g + 1 && critic.shape().output_dim == g,
            "TdmEvaluator: networks {}->{} and {}->{} do not fit obs {} action {} goal {}", policy.shape().input_dim,
            policy.shape().output_dim, critic.shape().input_dim, critic.shape().output_dim, o, a, g);
  actions->resize(a, n);
  predicted->resize(g, n);
  const float tau_f = static_cast<float>(tau);
  // fold the constant first-layer columns into the biases: tau always, the state when shared
  policy_bias0_ = policy.bias(0) + policy.weight(0).col(o + g) * tau_f;
  critic_bias0_ = critic.bias(0) + critic.weight(0).col(o + a + g) * tau_f;
  if (states.cols() == 1) {
    policy_bias0_ += policy.weight(0).leftCols(o) * states.col(0);
    critic_bias0_ += critic.weight(0).leftCols(o) * states.col(0);
  }
  if (precision_ == Precision::kBf16) {
    TDM_CHECK(packed_, "TdmEvaluator: bf16 precision needs Pack() after the weights change");
    const bool shared = states.cols() == 1;
    policy_bias0_pad_ =
        PaddedBias(policy_bias0_, (shared ? packed_policy_.first_shared : packed_policy_.first_full).m_pad);
    critic_bias0_pad_ =
        PaddedBias(critic_bias0_, (shared ? packed_critic_.first_shared : packed_critic_.first_full).m_pad);
  }
  // the tau column is excluded from the per-candidate GEMMs: with a per-candidate state the
  // varying rows are [s; g] / [s; a; g] = the first o + g / o + a + g columns
  const int num_blocks = (n + block_ - 1) / block_;
  std::vector<char> block_done(num_blocks, 0);
  const int num_threads = (threads_ == 2 && num_blocks > 1) ? 2 : 1;
  if (num_threads == 2) {
    worker_->Run(
        [&] { RunBlocks(1, 2, num_blocks, policy, critic, states, goals, actions, predicted, deadline, &block_done); });
  }
  RunBlocks(0, num_threads, num_blocks, policy, critic, states, goals, actions, predicted, deadline, &block_done);
  if (num_threads == 2) worker_->Wait();
  bool all = true;
  for (char d : block_done) all = all && d;
  if (done_columns) {
    done_columns->assign(n, 0);
    for (int b = 0; b < num_blocks; ++b) {
      if (!block_done[b]) continue;
      const int end = std::min(n, (b + 1) * block_);
      for (int c = b * block_; c < end; ++c) (*done_columns)[c] = 1;
    }
  }
  return all;
}

}  // namespace tdm::planner
