#include "core/worker_team.h"

#include <algorithm>
#include <utility>

namespace polytile {

WorkerTeam::WorkerTeam(int threads) {
  const int size = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
  helpers_.reserve(size_t(size - 1));
  for (int i = 1; i < size; ++i) helpers_.emplace_back([this] { helperLoop(); });
}

WorkerTeam::~WorkerTeam() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  for (std::thread& helper : helpers_) helper.join();
}

void WorkerTeam::claimParts() {
  for (;;) {
    const size_t part = next_part_.fetch_add(1, std::memory_order_relaxed);
    if (part >= parts_) return;
    try {
      (*body_)(count_ * part / parts_, count_ * (part + 1) / parts_);
    } catch (...) {
      const std::lock_guard lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
  }
}

void WorkerTeam::helperLoop() {
  uint64_t last_job = 0;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || (open_ && job_ != last_job); });
      if (stopping_) return;
      last_job = job_;
      ++inside_;
    }
    claimParts();
    {
      const std::lock_guard lock(mutex_);
      if (--inside_ == 0) left_.notify_all();
    }
  }
}

void WorkerTeam::run(size_t count, const std::function<void(size_t begin, size_t end)>& body,
                     size_t max_parts) {
  if (count == 0) return;
  if (helpers_.empty()) {
    body(0, count);
    return;
  }
  const size_t parts = std::min(count, max_parts > 0 ? max_parts : 4 * size_t(size()));
  {
    const std::lock_guard lock(mutex_);
    body_ = &body;
    count_ = count;
    parts_ = parts;
    next_part_.store(0, std::memory_order_relaxed);
    error_ = nullptr;
    ++job_;
    open_ = true;
  }
  wake_.notify_all();
  claimParts();
  std::exception_ptr error;
  {
    // Every part is claimed; close the job to late helpers and wait for those inside.
    std::unique_lock lock(mutex_);
    open_ = false;
    left_.wait(lock, [&] { return inside_ == 0; });
    error = std::exchange(error_, nullptr);
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace polytile
