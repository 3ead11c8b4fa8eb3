#include "common/worker_thread.h"

#include "common/check.h"

namespace tdm::common {

WorkerThread::WorkerThread() : thread_([this] { Loop(); }) {}

WorkerThread::~WorkerThread() {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return done_; });
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void WorkerThread::Run(std::function<void()> task) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    TDM_CHECK(done_, "WorkerThread::Run while a task is still running");
    task_ = std::move(task);
    has_task_ = true;
    done_ = false;
  }
  cv_.notify_all();
}

void WorkerThread::Wait() {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [this] { return done_; });
}

void WorkerThread::Loop() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return has_task_ || stop_; });
      if (stop_) return;
      task = std::move(task_);
      has_task_ = false;
    }
    task();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    cv_.notify_all();
  }
}

}  // namespace tdm::common
