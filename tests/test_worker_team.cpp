// The worker team behind parallel sweeps: every index exactly once, the same split every run,
// exceptions carried back to the caller and a team of one running on the caller alone.
#include <algorithm>
#include <atomic>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/worker_team.h"

namespace polytile {
namespace {

TEST(WorkerTeam, CoversEveryIndexOnceInTheSameParts) {
  for (int threads : {1, 2, 3, 8}) {
    WorkerTeam team(threads);
    EXPECT_EQ(team.size(), threads);
    for (size_t count : {size_t(0), size_t(1), size_t(5), size_t(1000)}) {
      std::vector<std::atomic<int>> seen(count);
      std::vector<std::pair<size_t, size_t>> parts, again;
      std::mutex mutex;
      auto record = [&](std::vector<std::pair<size_t, size_t>>& into) {
        return [&](size_t begin, size_t end) {
          EXPECT_LT(begin, end);
          for (size_t i = begin; i < end; ++i) ++seen[i];
          const std::lock_guard lock(mutex);
          into.emplace_back(begin, end);
        };
      };
      team.run(count, record(parts));
      for (size_t i = 0; i < count; ++i) EXPECT_EQ(seen[i], 1) << "index " << i;
      team.run(count, record(again));
      std::sort(parts.begin(), parts.end());
      std::sort(again.begin(), again.end());
      EXPECT_EQ(parts, again) << threads << " threads, " << count << " indices";
      EXPECT_LE(parts.size(), size_t(4 * threads));
    }
  }
}

TEST(WorkerTeam, AtMostMaxPartsAndEachPartOnce) {
  WorkerTeam team(3);
  std::vector<std::atomic<int>> calls(8);
  team.run(
      8,
      [&](size_t begin, size_t end) {
        EXPECT_EQ(end, begin + 1);
        ++calls[begin];
      },
      8);
  for (const std::atomic<int>& c : calls) EXPECT_EQ(c, 1);
}

TEST(WorkerTeam, RethrowsAPartsExceptionAndKeepsWorking) {
  WorkerTeam team(2);
  EXPECT_THROW(team.run(100,
                        [](size_t begin, size_t) {
                          if (begin > 0) throw std::runtime_error("a later part");
                        }),
               std::runtime_error);
  std::atomic<size_t> total{0};
  team.run(100, [&](size_t begin, size_t end) { total += end - begin; });
  EXPECT_EQ(total, 100u);
}

TEST(WorkerTeam, ATeamOfOneRunsOnTheCaller) {
  WorkerTeam team(1);
  const std::thread::id caller = std::this_thread::get_id();
  team.run(10, [&](size_t begin, size_t end) {
    EXPECT_EQ(begin, 0u);
    EXPECT_EQ(end, 10u);
    EXPECT_EQ(std::this_thread::get_id(), caller);
  });
  EXPECT_GE(WorkerTeam(0).size(), 1);
}

}  // namespace
}  // namespace polytile
