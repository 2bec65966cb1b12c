#pragma once
// A fixed team of threads that runs one job at a time over an index range: for loops run many
// times over (sweeps) whose jobs are too short to pay a thread start each. The caller works
// too and never waits for a helper that has not started on the job: parts are claimed one at
// a time, so on a busy machine the caller simply does more of them.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace polytile {

class WorkerTeam {
 public:
  // `threads` in total, the caller included; 0 = std::thread::hardware_concurrency. With 1
  // every job runs on the caller alone.
  explicit WorkerTeam(int threads);
  ~WorkerTeam();
  WorkerTeam(const WorkerTeam&) = delete;
  WorkerTeam& operator=(const WorkerTeam&) = delete;

  int size() const { return int(helpers_.size()) + 1; }

  // Calls body(begin, end) on contiguous parts of [0, count) (at most `max_parts` of them,
  // 0 = a few per thread), in any order and on any thread, and returns when all are done. The
  // first exception a part throws is rethrown here once the others have finished.
  void run(size_t count, const std::function<void(size_t begin, size_t end)>& body,
           size_t max_parts = 0);

 private:
  void claimParts();
  void helperLoop();

  std::vector<std::thread> helpers_;
  std::mutex mutex_;
  std::condition_variable wake_, left_;
  // The job, written under mutex_ while no helper is in it.
  const std::function<void(size_t, size_t)>* body_ = nullptr;
  size_t count_ = 0, parts_ = 0;
  std::atomic<size_t> next_part_{0};
  uint64_t job_ = 0;          // under mutex_: the number of the latest job
  bool open_ = false;         // under mutex_: helpers may join job_
  bool stopping_ = false;     // under mutex_
  int inside_ = 0;            // under mutex_: helpers in the current job
  std::exception_ptr error_;  // under mutex_
};

}  // namespace polytile
