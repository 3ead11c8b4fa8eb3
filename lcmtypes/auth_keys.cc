// Keys and roles of the wire's authentication (lcmtypes/auth_bus.h): key files, the role key
// files derived from a run key, the channel table of the roles, the nodes' key flags.
#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <utility>

#include <fmt/format.h>

#include "common/check.h"
#include "lcmtypes/auth_bus.h"
#include "lcmtypes/auth_internal.h"
#include "lcmtypes/channels.h"

namespace tdm::wire {
namespace {

using auth_internal::KeypairOf;
using auth_internal::SodiumReady;

constexpr char kRoleFileMagic[8] = {'T', 'D', 'M', 'R', 'O', 'L', 'E', '1'};
// crypto_kdf subkey ids under the context below: the wire key, then each role's signing seed
constexpr char kKdfContext[crypto_kdf_CONTEXTBYTES + 1] = "tdm_wire";
constexpr uint64_t kWireSubkey = 1;
uint64_t RoleSubkey(Role role) { return 1 + static_cast<uint64_t>(role); }

std::array<uint8_t, kKeyBytes> Subkey(const AuthKey& run_key, uint64_t id) {
  std::array<uint8_t, kKeyBytes> out{};
  crypto_kdf_derive_from_key(out.data(), out.size(), id, kKdfContext, run_key.bytes.data());
  return out;
}

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Checks shared by every key file: a regular file, mode 600 or stricter; its size
Result<off_t> KeyFileSize(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return InvalidArgumentError(
        fmt::format("key file {}: {} (expected a 32-byte key; make one with "
                    "`tdm-keygen {}`)",
                    path, std::strerror(errno), path));
  }
  if (!S_ISREG(st.st_mode)) return InvalidArgumentError(fmt::format("key file {}: not a regular file", path));
  if ((st.st_mode & 077) != 0) {
    return InvalidArgumentError(
        fmt::format("key file {}: mode {:o} lets group or others read it (expected 600: "
                    "chmod 600 {})",
                    path, st.st_mode & 0777, path));
  }
  return st.st_size;
}

Result<std::string> ReadBytes(const std::string& path, size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes(n, '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(n)))
    return InvalidArgumentError(fmt::format("key file {}: cannot read {} bytes", path, n));
  return bytes;
}

// A new file `path` holding `data`, mode 0600, never over an existing one (FailedPrecondition);
// Unavailable if it cannot be written whole (the partial file is removed).
Status WriteSecretFile(const std::string& path, const void* data, size_t size) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    if (errno == EEXIST)
      return FailedPreconditionError(fmt::format("key file {} exists; it is never overwritten", path));
    return UnavailableError(fmt::format("cannot create key file {}: {}", path, std::strerror(errno)));
  }
  const ssize_t written = ::write(fd, data, size);
  const bool ok = written == static_cast<ssize_t>(size) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok) {
    ::unlink(path.c_str());
    return UnavailableError(fmt::format("cannot write key file {}: {}", path, std::strerror(errno)));
  }
  return OkStatus();
}

}  // namespace

// ---- roles

std::string_view RoleName(Role role) {
  switch (role) {
    case Role::kLearner: return "learner";
    case Role::kActor: return "actor";
    case Role::kPlanner: return "planner";
    case Role::kNone: break;
  }
  return "none";
}

std::optional<Role> RoleFromName(std::string_view name) {
  for (Role role : {Role::kLearner, Role::kActor, Role::kPlanner}) {
    if (RoleName(role) == name) return role;
  }
  return std::nullopt;
}

bool RoleMayPublish(Role role, std::string_view channel) {
  if (role == Role::kLearner) return true;
  // the learner's own channels first, whatever else the name holds
  if (EndsWith(channel, kWeightsChannel) || EndsWith(channel, kControlChannel)) return false;
  if (role == Role::kActor && (EndsWith(channel, kTransitionsChannel) || EndsWith(channel, kPlanRequestChannel)))
    return true;
  if (role == Role::kPlanner && EndsWith(channel, kPlanReplyChannel)) return true;
  if (role == Role::kActor || role == Role::kPlanner) {
    return channel.find(kStatsChannel) != std::string_view::npos && !EndsWith(channel, kTransitionsChannel) &&
           !EndsWith(channel, kPlanRequestChannel) && !EndsWith(channel, kPlanReplyChannel);
  }
  return false;
}

AuthKey WireKeyOf(const AuthKey& run_key) {
  TDM_CHECK(SodiumReady(), "libsodium failed to initialise");
  AuthKey wire;
  wire.bytes = Subkey(run_key, kWireSubkey);
  return wire;
}

RoleKey DeriveRoleKey(const AuthKey& run_key, Role role) {
  TDM_CHECK(SodiumReady(), "libsodium failed to initialise");
  TDM_CHECK(role != Role::kNone, "DeriveRoleKey: a role is required");
  RoleKey key;
  key.role = role;
  key.wire = Subkey(run_key, kWireSubkey);
  key.seed = Subkey(run_key, RoleSubkey(role));
  for (Role r : {Role::kLearner, Role::kActor, Role::kPlanner}) {
    std::array<uint8_t, 64> secret{};
    KeypairOf(Subkey(run_key, RoleSubkey(r)), &key.public_keys[static_cast<int>(r) - 1], &secret);
    sodium_memzero(secret.data(), secret.size());
  }
  return key;
}

Status WriteRoleKeyFile(const std::string& path, const RoleKey& key) {
  std::string bytes(kRoleFileMagic, sizeof(kRoleFileMagic));
  bytes.push_back(static_cast<char>(key.role));
  bytes.append(reinterpret_cast<const char*>(key.wire.data()), key.wire.size());
  bytes.append(reinterpret_cast<const char*>(key.seed.data()), key.seed.size());
  for (const auto& pk : key.public_keys) bytes.append(reinterpret_cast<const char*>(pk.data()), pk.size());
  TDM_CHECK(bytes.size() == kRoleKeyFileBytes, "WriteRoleKeyFile: layout");
  const Status written = WriteSecretFile(path, bytes.data(), bytes.size());
  sodium_memzero(bytes.data(), bytes.size());
  return written;
}

Result<NodeKey> ReadNodeKeyFile(const std::string& path) {
  TDM_ASSIGN_OR_RETURN(off_t size, KeyFileSize(path));
  NodeKey out;
  if (size == static_cast<off_t>(kKeyBytes)) {
    TDM_ASSIGN_OR_RETURN(AuthKey key, ReadKeyFile(path));
    out.run_key = key;
    return out;
  }
  if (size != static_cast<off_t>(kRoleKeyFileBytes)) {
    return InvalidArgumentError(
        fmt::format("key file {}: {} bytes (expected a run key of exactly {} bytes or a role key file of {} bytes)",
                    path, size, kKeyBytes, kRoleKeyFileBytes));
  }
  TDM_ASSIGN_OR_RETURN(std::string bytes, ReadBytes(path, kRoleKeyFileBytes));
  if (bytes.compare(0, sizeof(kRoleFileMagic), kRoleFileMagic, sizeof(kRoleFileMagic)) != 0) {
    sodium_memzero(bytes.data(), bytes.size());
    return InvalidArgumentError(fmt::format("key file {}: {} bytes without the role key magic TDMROLE1", path, size));
  }
  RoleKey key;
  key.path = path;
  const uint8_t role = static_cast<uint8_t>(bytes[8]);
  if (role < 1 || role > kNumRoles) {
    sodium_memzero(bytes.data(), bytes.size());
    return InvalidArgumentError(
        fmt::format("key file {}: role {} (expected 1 learner, 2 actor or 3 planner)", path, static_cast<int>(role)));
  }
  key.role = static_cast<Role>(role);
  size_t at = 9;
  auto take = [&](std::array<uint8_t, kKeyBytes>* out) {
    std::memcpy(out->data(), bytes.data() + at, kKeyBytes);
    at += kKeyBytes;
  };
  take(&key.wire);
  take(&key.seed);
  for (auto& pk : key.public_keys) take(&pk);
  sodium_memzero(bytes.data(), bytes.size());
  // the seed must be the role's own: its public key is the one listed for the role
  std::array<uint8_t, kKeyBytes> pk{};
  std::array<uint8_t, 64> sk{};
  KeypairOf(key.seed, &pk, &sk);
  sodium_memzero(sk.data(), sk.size());
  if (sodium_memcmp(pk.data(), key.public_keys[role - 1].data(), kKeyBytes) != 0) {
    return InvalidArgumentError(
        fmt::format("key file {}: the {} seed does not match the {} public key it lists (a damaged or edited file)",
                    path, RoleName(key.role), RoleName(key.role)));
  }
  out.role_key = key;
  return out;
}

// ---- keys

Result<AuthKey> ReadKeyFile(const std::string& path) {
  TDM_ASSIGN_OR_RETURN(off_t size, KeyFileSize(path));
  if (size != static_cast<off_t>(kKeyBytes)) {
    return InvalidArgumentError(
        fmt::format("key file {}: {} bytes (expected exactly {} random bytes)", path, size, kKeyBytes));
  }
  TDM_ASSIGN_OR_RETURN(std::string bytes, ReadBytes(path, kKeyBytes));
  AuthKey key;
  key.path = path;
  std::memcpy(key.bytes.data(), bytes.data(), kKeyBytes);
  sodium_memzero(bytes.data(), bytes.size());
  return key;
}

Status WriteNewKeyFile(const std::string& path) {
  TDM_CHECK(SodiumReady(), "libsodium failed to initialise");
  std::array<uint8_t, kKeyBytes> bytes{};
  randombytes_buf(bytes.data(), bytes.size());
  const Status written = WriteSecretFile(path, bytes.data(), bytes.size());
  sodium_memzero(bytes.data(), bytes.size());
  return written;
}

AuthKey RandomKey() {
  TDM_CHECK(SodiumReady(), "libsodium failed to initialise");
  AuthKey key;
  randombytes_buf(key.bytes.data(), key.bytes.size());
  return key;
}

bool IsRobotChannel(std::string_view channel) { return channel.find("ROBOT_") != std::string_view::npos; }

}  // namespace tdm::wire
