// tdm-flood (test tool): floods an LCM URL with datagrams no node should keep, as fast as it
// can, for a number of seconds, and prints how many it sent.
//   tdm-flood URL MODE SECONDS [MAX_DATAGRAMS]
// (MAX_DATAGRAMS > 0 stops it earlier, after that many: the same flood on a fast machine and a
// slow one)
// MODE: big       1 MB datagrams on TDM_TRANSITIONS (within that channel's size bound) ending in
//                 a well-formed but forged auth trailer, so every one must be hashed to be refused
//       mid       60 kB datagrams on TDM_WEIGHTS, forged the same way
//       channels  small datagrams on random channel names (TDM_STATS_<random> and others)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "common/drop_counters.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/lcm_bus.h"

namespace {

// random bytes, then a trailer with the v2 layout's fixed fields right and a random tag
std::vector<uint8_t> Forged(size_t size, std::mt19937_64& rng) {
  std::vector<uint8_t> bytes(size);
  for (auto& b : bytes) b = static_cast<uint8_t>(rng());
  const size_t tag = size - 16;
  bytes[tag - 4] = 'T';
  bytes[tag - 3] = 'D';
  bytes[tag - 2] = 'M';
  bytes[tag - 1] = 'A';
  bytes[tag - 5] = 2;  // version
  bytes[tag - 6] = 2;  // role: actor
  bytes[tag - 7] = 8;  // sender length
  return bytes;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4 && argc != 5) {
    std::fprintf(stderr, "usage: tdm-flood URL big|mid|channels SECONDS [MAX_DATAGRAMS]\n");
    return 2;
  }
  const std::string url = argv[1], mode = argv[2];
  const double seconds = std::atof(argv[3]);
  const long max_datagrams = argc == 5 ? std::atol(argv[4]) : 0;
  if (mode != "big" && mode != "mid" && mode != "channels") {
    std::fprintf(stderr, "tdm-flood: mode %s (expected big, mid or channels)\n", mode.c_str());
    return 2;
  }
  tdm::common::DropCounters drops;
  auto bus = tdm::wire::LcmBus::Create(url, &drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "tdm-flood: %s\n", bus.status().ToString().c_str());
    return 1;
  }
  std::mt19937_64 rng(7);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  long sent = 0, failed = 0;
  double bytes_sent = 0;
  // a few distinct payloads, reused (making 1 MB of random bytes per message would be the bottleneck)
  std::vector<std::vector<uint8_t>> payloads;
  const size_t size = mode == "big" ? (size_t{1} << 20) : mode == "mid" ? 60000 : 200;
  for (int i = 0; i < 8; ++i) payloads.push_back(Forged(size, rng));
  const char* channel = mode == "big" ? tdm::wire::kTransitionsChannel : tdm::wire::kWeightsChannel;
  const char* letters = "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_";
  while (std::chrono::steady_clock::now() < end && (max_datagrams <= 0 || sent < max_datagrams)) {
    std::vector<uint8_t>& payload = payloads[sent % payloads.size()];
    payload[0] = static_cast<uint8_t>(sent);  // every datagram different
    std::string name = channel;
    if (mode == "channels") {
      name = (rng() % 2 == 0) ? std::string(tdm::wire::kStatsChannel) : std::string("X");
      for (int i = 0; i < 20; ++i) name += letters[rng() % 37];
    }
    if ((*bus)->Publish(name, payload).ok()) {
      ++sent;
      bytes_sent += static_cast<double>(payload.size());
    } else {
      ++failed;
    }
  }
  std::printf("tdm-flood %s: %ld datagrams (%.0f MB) in %.0f s, %ld failed\n", mode.c_str(), sent, bytes_sent / 1e6,
              seconds, failed);
  return 0;
}
