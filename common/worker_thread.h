#pragma once
// WorkerThread: one persistent thread that runs one task at a time, for splitting an
// update across the machine's two cores without paying thread start-up per call.
// Run() and Wait() are called from one owner thread; the task runs on the worker.
//
// Hand-offs spin for up to `spin_us` before sleeping on a condition variable: a futex
// wake-up is a large part of a half-update (bench/RESULTS.md section 1 has the numbers).
// Idle for longer than the spin, the worker sleeps and costs nothing.
// Destruction waits for the running task and joins.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>

namespace tdm::common {

class WorkerThread {
 public:
  explicit WorkerThread(int spin_us = 2000);
  ~WorkerThread();
  WorkerThread(const WorkerThread&) = delete;
  WorkerThread& operator=(const WorkerThread&) = delete;

  // Starts `task` on the worker. Requires the previous task to have been waited for.
  void Run(std::function<void()> task);
  // Blocks until the task started by Run() has returned.
  void Wait();

 private:
  void Loop();
  // Spins (then sleeps) until `ready()` holds.
  template <typename Ready>
  void Await(Ready ready);

  const int spin_us_;
  std::function<void()> task_;  // written by Run before submitted_ is released
  std::atomic<uint64_t> submitted_{0};
  std::atomic<uint64_t> completed_{0};
  std::atomic<bool> stop_{false};
  std::mutex mutex_;  // only for sleeping and waking
  std::condition_variable cv_;
  std::thread thread_;
};

}  // namespace tdm::common
