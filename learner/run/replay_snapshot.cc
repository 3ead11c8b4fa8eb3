#include "learner/run/replay_snapshot.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

#include <fmt/format.h>

#include "lcmtypes/codec.h"
#include "learner/run/atomic_file.h"

namespace tdm::learner {
namespace {

constexpr char kMagic[8] = {'T', 'D', 'M', 'R', 'E', 'P', 'L', '1'};
constexpr int64_t kVersion = 1;

class Writer {
 public:
  void Bytes(const void* p, size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    data.insert(data.end(), b, b + n);
  }
  void I64(int64_t v) { Bytes(&v, sizeof v); }
  void Floats(const Eigen::VectorXf& v) { Bytes(v.data(), sizeof(float) * v.size()); }
  std::vector<uint8_t> data;
};

class Reader {
 public:
  Reader(const std::vector<uint8_t>& d, size_t end) : data_(d), end_(end) {}
  bool Bytes(void* p, size_t n) {
    if (pos_ + n > end_) return false;
    std::memcpy(p, data_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  bool I64(int64_t* v) { return Bytes(v, sizeof *v); }
  bool Floats(int n, Eigen::VectorXf* v) {
    v->resize(n);
    return Bytes(v->data(), sizeof(float) * n);
  }

 private:
  const std::vector<uint8_t>& data_;
  size_t end_;
  size_t pos_ = 0;
};

}  // namespace

Status WriteReplaySnapshot(const std::string& path, const ReplayBuffer& replay) {
  const common::EnvSpec& spec = replay.spec();
  Writer w;
  w.Bytes(kMagic, sizeof kMagic);
  for (int64_t v : {kVersion, int64_t{spec.observation_dim}, int64_t{spec.action_dim}, int64_t{spec.goal_dim()},
                    replay.capacity(), replay.size(), replay.total_inserted(), replay.episodes_inserted()}) {
    w.I64(v);
  }
  for (int64_t g = replay.oldest(); g < replay.total_inserted(); ++g) {
    const ReplayBuffer::Raw r = replay.GetRaw(g);
    w.Floats(r.observation);
    w.Floats(r.action);
    w.Floats(r.next_observation);
    w.Floats(r.next_achieved_goal);
    w.Floats(r.rollout_goal);
    const uint8_t terminal = r.terminated ? 1 : 0;
    w.Bytes(&terminal, 1);
    w.I64(r.episode_start);
    w.I64(r.episode_end);
  }
  const uint32_t crc = wire::Crc32(w.data.data(), w.data.size());
  w.Bytes(&crc, sizeof crc);

  const Status written = WriteFileAtomically(path, w.data.data(), w.data.size());
  if (!written.ok()) return UnavailableError("WriteReplaySnapshot: " + written.message());
  return OkStatus();
}

Status ReadReplaySnapshot(const std::string& path, ReplayBuffer* replay) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError(fmt::format("ReadReplaySnapshot: cannot open {}: {}", path, std::strerror(errno)));
  const std::vector<uint8_t> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (data.size() < sizeof kMagic + 8 * 8 + 4 || std::memcmp(data.data(), kMagic, sizeof kMagic) != 0) {
    return DataLossError("ReadReplaySnapshot: " + path + " is not a replay snapshot");
  }
  uint32_t stored_crc;
  std::memcpy(&stored_crc, data.data() + data.size() - 4, 4);
  if (wire::Crc32(data.data(), data.size() - 4) != stored_crc) {
    return DataLossError("ReadReplaySnapshot: " + path + " fails its checksum (truncated or corrupted)");
  }
  Reader r(data, data.size() - 4);
  char magic[8];
  r.Bytes(magic, sizeof magic);
  int64_t version, obs, act, goal, capacity, size, inserted, episodes;
  for (int64_t* v : {&version, &obs, &act, &goal, &capacity, &size, &inserted, &episodes}) r.I64(v);
  const common::EnvSpec& spec = replay->spec();
  if (version != kVersion)
    return InvalidArgumentError(fmt::format("replay snapshot version: {}, expected {}", version, kVersion));
  if (obs != spec.observation_dim || act != spec.action_dim || goal != spec.goal_dim()) {
    return InvalidArgumentError(fmt::format("replay snapshot dims: obs {} action {} goal {}, expected {} {} {}", obs,
                                            act, goal, spec.observation_dim, spec.action_dim, spec.goal_dim()));
  }
  if (size < 0 || size > replay->capacity()) {
    return InvalidArgumentError(
        fmt::format("replay snapshot size: {}, expected 0..{} (this buffer's capacity)", size, replay->capacity()));
  }
  std::vector<ReplayBuffer::Raw> transitions(static_cast<size_t>(size));
  for (auto& t : transitions) {
    uint8_t terminal = 0;
    const bool ok = r.Floats(static_cast<int>(obs), &t.observation) && r.Floats(static_cast<int>(act), &t.action) &&
                    r.Floats(static_cast<int>(obs), &t.next_observation) &&
                    r.Floats(static_cast<int>(goal), &t.next_achieved_goal) &&
                    r.Floats(static_cast<int>(goal), &t.rollout_goal) && r.Bytes(&terminal, 1) &&
                    r.I64(&t.episode_start) && r.I64(&t.episode_end);
    if (!ok) return DataLossError("ReadReplaySnapshot: " + path + " ends inside a transition");
    t.terminated = terminal != 0;
  }
  return replay->Restore(inserted, episodes, transitions);
}

}  // namespace tdm::learner
