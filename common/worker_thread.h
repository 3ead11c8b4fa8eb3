#pragma once
// WorkerThread: one persistent thread that runs one task at a time, for splitting an
// update across the machine's two cores without paying thread start-up per call.
// Run() and Wait() are called from one owner thread; the task runs on the worker.
// Destruction waits for the running task and joins.

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

namespace tdm::common {

class WorkerThread {
 public:
  WorkerThread();
  ~WorkerThread();
  WorkerThread(const WorkerThread&) = delete;
  WorkerThread& operator=(const WorkerThread&) = delete;

  // Starts `task` on the worker. Requires the previous task to have been waited for.
  void Run(std::function<void()> task);
  // Blocks until the task started by Run() has returned.
  void Wait();

 private:
  void Loop();

  std::mutex mutex_;
  std::condition_variable cv_;
  std::function<void()> task_;  // guarded by mutex_
  bool has_task_ = false;       // guarded by mutex_
  bool done_ = true;            // guarded by mutex_
  bool stop_ = false;           // guarded by mutex_
  std::thread thread_;
};

}  // namespace tdm::common
