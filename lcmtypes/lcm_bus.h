#pragma once
// LcmBus: the Bus over LCM 1.3.1. Subscriptions are raw (bytes to the handler; decoding is
// the codec's job). HandleFor first moves every message LCM has received into the bus's own
// queue, which holds at most 64 MB (past it a message is dropped and counted as
// ("<channel>", "queue_full"): LCM alone keeps 2000 messages of any size, so a flood of big
// datagrams could take gigabytes), and each subscription at most 16384 waiting messages in LCM;
// then it hands at most 4096 queued messages to their handlers, oldest first. The transitions'
// seqs show any loss as a gap, resent. A handler that throws is caught here (handlers
// are called from C) and counted as ("<channel>", "handler_exception").
// LCM caches every channel name it hears and never forgets one; a flood of new names (past
// 4096 since the last renewal, or 128 in 2 s) makes HandleFor renew the lcm_t, subscriptions
// and all, counted as ("<other channels>", "channel_name_flood").
// For udpm:// URLs without recv_buf_size, Create adds recv_buf_size=8388608 (the kernel
// may clamp it to net.core.rmem_max; LCM then warns). An empty URL means $LCM_DEFAULT_URL,
// else LCM's default udpm://239.255.76.67:7667?ttl=0; url() is the URL actually opened.
// Threading: Publish from any thread; HandleFor from one thread (handlers run there).

#include <memory>
#include <string>
#include <vector>

#include "common/bus.h"
#include "common/drop_counters.h"
#include "common/status.h"

namespace tdm::wire {

class LcmBus : public common::Bus {
 public:
  // Unavailable (with LCM's reason) if the URL cannot be opened, e.g. no multicast route.
  // `drops` must outlive the bus.
  static Result<std::unique_ptr<LcmBus>> Create(const std::string& url, common::DropCounters* drops);
  ~LcmBus() override;

  Status Publish(std::string_view channel, const std::vector<uint8_t>& bytes) override;
  Result<common::Subscription> Subscribe(std::string_view channel, Handler handler) override;
  Result<common::Subscription> SubscribePrefix(std::string_view prefix, Handler handler) override;
  Result<int> HandleFor(std::chrono::milliseconds timeout) override;
  // Every channel whose name LCM's regex `regex` matches whole (lcm-python's subscribe), raw;
  // up to 1024 messages wait in LCM for it. InvalidArgument if LCM cannot compile it.
  Result<common::Subscription> SubscribeRegex(const std::string& regex, Handler handler);

  const std::string& url() const;
  // How often the bus renewed its lcm_t because of a flood of channel names (HandleFor's thread).
  int64_t renewals() const;

 private:
  // `capacity`: LCM's queue for it [messages]; 0 = from the channel's largest message
  Result<common::Subscription> SubscribeMatching(std::string_view channel, const std::string& regex, Handler handler,
                                                 int capacity = 0);
  struct Impl;
  explicit LcmBus(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;  // shared: Subscriptions hold it weakly
};

// An LCM regex (POSIX extended, anchored by LCM) matching every channel name except `names`
// (each of [A-Za-z0-9_]+).
std::string RegexOfEveryNameBut(const std::vector<std::string>& names);

// Adds recv_buf_size to a udpm URL that lacks it; other URLs are returned unchanged.
std::string WithReceiveBuffer(const std::string& url, int bytes = 8 << 20);

}  // namespace tdm::wire
