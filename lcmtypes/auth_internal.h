#pragma once
// What auth_bus.cc and auth_keys.cc share; not installed, nothing outside lcmtypes includes it.

#include <sodium.h>

#include <array>
#include <cstdint>

#include "lcmtypes/auth_bus.h"

namespace tdm::wire::auth_internal {

inline bool SodiumReady() {
  static const bool ready = sodium_init() >= 0;
  return ready;
}

// The Ed25519 key pair of a 32-byte seed
inline void KeypairOf(const std::array<uint8_t, kKeyBytes>& seed, std::array<uint8_t, kKeyBytes>* public_key,
                      std::array<uint8_t, 64>* secret_key) {
  crypto_sign_seed_keypair(public_key->data(), secret_key->data(), seed.data());
}

}  // namespace tdm::wire::auth_internal
