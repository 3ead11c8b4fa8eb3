#include "common/worker_thread.h"

#include <chrono>

#include "common/check.h"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace tdm::common {
namespace {
inline void CpuRelax() {
#if defined(__x86_64__)
  _mm_pause();
#endif
}
}  // namespace

WorkerThread::WorkerThread(int spin_us) : spin_us_(spin_us), thread_([this] { Loop(); }) {}

WorkerThread::~WorkerThread() {
  Wait();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_.store(true, std::memory_order_release);
  }
  cv_.notify_all();
  thread_.join();
}

template <typename Ready>
void WorkerThread::Await(Ready ready) {
  const auto spin_end = std::chrono::steady_clock::now() + std::chrono::microseconds(spin_us_);
  int polls = 0;
  while (!ready()) {
    CpuRelax();
    // read the clock only now and then; it is not free either
    if (++polls % 256 == 0 && std::chrono::steady_clock::now() > spin_end) {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, ready);
      return;
    }
  }
}

void WorkerThread::Run(std::function<void()> task) {
  TDM_CHECK(completed_.load(std::memory_order_acquire) == submitted_.load(std::memory_order_relaxed),
            "WorkerThread::Run while a task is still running");
  task_ = std::move(task);
  {
    // the lock orders this against a worker that is about to sleep, so no wake-up is lost
    std::lock_guard<std::mutex> lock(mutex_);
    submitted_.fetch_add(1, std::memory_order_release);
  }
  cv_.notify_all();
}

void WorkerThread::Wait() {
  const uint64_t target = submitted_.load(std::memory_order_relaxed);
  Await([&] { return completed_.load(std::memory_order_acquire) == target; });
}

void WorkerThread::Loop() {
  uint64_t done = 0;
  for (;;) {
    Await([&] { return submitted_.load(std::memory_order_acquire) > done || stop_.load(std::memory_order_acquire); });
    if (submitted_.load(std::memory_order_acquire) == done) return;  // stop with nothing pending
    task_();
    ++done;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      completed_.store(done, std::memory_order_release);
    }
    cv_.notify_all();
  }
}

}  // namespace tdm::common
