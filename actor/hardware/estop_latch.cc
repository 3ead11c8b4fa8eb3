#include "actor/hardware/estop_latch.h"

#include <algorithm>

#include <fmt/format.h>

#include "actor/hardware/robot_model.h"

namespace tdm::actor {

EstopLatch::Outcome EstopLatch::Apply(const lcmt_robot_estop& message, bool fresh, const std::string& stale_why,
                                      int64_t now_us, std::string* why) {
  if (message.engaged) {
    const int64_t stamped = std::min(message.utime, now_us + robot::kMaxFutureUs);
    engaged_since_us_ = std::max(engaged_since_us_, stamped);
    const bool was = engaged_;
    engaged_ = true;
    reason_ = fmt::format("{} by {}", message.reason, message.sender);
    return was ? Outcome::kAlreadyEngaged : Outcome::kEngaged;
  }
  if (!fresh) {
    *why = fmt::format("release from {} refused: not fresh ({})", message.sender, stale_why);
    return Outcome::kRefused;
  }
  if (message.utime <= engaged_since_us_) {
    *why = fmt::format(
        "release from {} refused: stamped {:.3f} s before the stop it would release (utime {} <= {}); send it "
        "again (or check the clocks)",
        message.sender, (engaged_since_us_ - message.utime) * 1e-6, message.utime, engaged_since_us_);
    return Outcome::kRefused;
  }
  if (!engaged_) return Outcome::kAlreadyReleased;
  engaged_ = false;
  reason_.clear();
  return Outcome::kReleased;
}

}  // namespace tdm::actor
