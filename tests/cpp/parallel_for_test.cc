// The persistent pool behind the solvers' parallel loops (cpp/src/parallel_for.h).
#include "parallel_for.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

namespace motionrecon::internal {
namespace {

TEST(ParallelFor, CallsEveryIndexOnce) {
  for (int threads : {1, 2, 3, 8}) {
    for (int count : {0, 1, 2, 7, 1000}) {
      std::vector<std::atomic<int>> calls(count);
      ParallelFor(count, threads, [&](int i) { ++calls[i]; });
      for (int i = 0; i < count; ++i)
        EXPECT_EQ(calls[i].load(), 1) << "threads " << threads << " index " << i;
    }
  }
}

TEST(ParallelFor, SharesTheWorkAndKeepsItsWorkers) {
  std::mutex m;
  std::set<std::thread::id> seen;
  for (int call = 0; call < 50; ++call) {
    ParallelFor(8, 3, [&](int) {
      std::this_thread::sleep_for(std::chrono::microseconds(500));
      std::lock_guard<std::mutex> lock(m);
      seen.insert(std::this_thread::get_id());
    });
  }
  // Sleeping bodies leave the cores free, so the workers do take indices; and the same
  // workers serve every call: at most the caller and the pool's workers, never new threads.
  EXPECT_GE(seen.size(), 2u);
  EXPECT_LE(static_cast<int>(seen.size()), 1 + PoolWorkers());
  EXPECT_LE(PoolWorkers(), ResolveThreads(0) > 8 ? ResolveThreads(0) : 8);
}

TEST(ParallelFor, RethrowsTheFirstErrorAndStaysUsable) {
  std::atomic<int> after{0};
  try {
    ParallelFor(100, 2, [&](int i) {
      if (i == 5) throw std::runtime_error("index five");
    });
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "index five");
  }
  ParallelFor(100, 2, [&](int) { ++after; });
  EXPECT_EQ(after.load(), 100);
}

TEST(ParallelFor, NestedLoopsAndConcurrentCallersFinish) {
  // A body that runs a loop of its own, and two threads that call at once: each caller
  // works on its own loop, so none waits for a worker that is busy elsewhere.
  auto work = [](long* total) {
    std::atomic<long> sum{0};
    ParallelFor(20, 2, [&](int i) { ParallelFor(10, 2, [&](int j) { sum += i * 10 + j; }); });
    *total = sum.load();
  };
  long a = 0, b = 0;
  std::thread other([&] {
    for (int k = 0; k < 50; ++k) work(&b);
  });
  for (int k = 0; k < 50; ++k) work(&a);
  other.join();
  EXPECT_EQ(a, 199L * 200 / 2);
  EXPECT_EQ(b, a);
}

TEST(ParallelForRanges, CoverTheRangeInOrderWithoutOverlap) {
  for (int threads : {1, 2, 5}) {
    for (int count : {1, 3, 4, 17, 100}) {
      std::mutex m;
      std::vector<std::pair<int, int>> ranges;
      ParallelForRanges(count, threads, [&](int b, int e) {
        std::lock_guard<std::mutex> lock(m);
        ranges.push_back({b, e});
      });
      std::sort(ranges.begin(), ranges.end());
      ASSERT_FALSE(ranges.empty());
      EXPECT_LE(static_cast<int>(ranges.size()), threads);
      EXPECT_EQ(ranges.front().first, 0);
      EXPECT_EQ(ranges.back().second, count);
      for (size_t r = 0; r < ranges.size(); ++r) {
        EXPECT_LT(ranges[r].first, ranges[r].second);
        if (r > 0) EXPECT_EQ(ranges[r].first, ranges[r - 1].second);
      }
    }
  }
}

TEST(ParallelForChunks, CoverTheRangeInOrderInChunksOfTheLeastLength) {
  for (int threads : {1, 2, 5}) {
    for (int count : {1, 3, 4, 17, 100}) {
      for (int min_length : {1, 4}) {
        std::mutex m;
        std::vector<std::pair<int, int>> chunks;
        ParallelForChunks(count, threads, min_length, [&](int b, int e) {
          std::lock_guard<std::mutex> lock(m);
          chunks.push_back({b, e});
        });
        std::sort(chunks.begin(), chunks.end());
        ASSERT_FALSE(chunks.empty());
        EXPECT_LE(static_cast<int>(chunks.size()), 4 * threads);
        EXPECT_EQ(chunks.front().first, 0);
        EXPECT_EQ(chunks.back().second, count);
        for (size_t c = 0; c < chunks.size(); ++c) {
          EXPECT_LT(chunks[c].first, chunks[c].second);
          if (c + 1 < chunks.size())
            EXPECT_GE(chunks[c].second - chunks[c].first, min_length);  // (the last may be short)
          if (c > 0) EXPECT_EQ(chunks[c].first, chunks[c - 1].second);
        }
      }
    }
  }
  // More than one chunk a thread, so that the chunks are shared out as the threads come.
  std::atomic<int> calls{0};
  ParallelForChunks(100, 2, 1, [&](int, int) { ++calls; });
  EXPECT_EQ(calls.load(), 8);
}

TEST(ParallelFor, WorksInAForkedChild) {
  std::atomic<int> n{0};
  ParallelFor(64, 2, [&](int) { ++n; });  // the parent's pool exists
  ASSERT_EQ(n.load(), 64);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    alarm(20);  // a hang ends the child by SIGALRM, which the parent reports
    std::atomic<int> k{0};
    ParallelFor(64, 2, [&](int) { ++k; });
    _exit(k.load() == 64 ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "the child ended by signal "
                                 << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(ResolveThreads, ZeroIsEveryCoreAndTheCapHolds) {
  EXPECT_GE(ResolveThreads(0), 1);
  EXPECT_EQ(ResolveThreads(-2), ResolveThreads(0));
  EXPECT_EQ(ResolveThreads(3), 3);
  EXPECT_EQ(ResolveThreads(100000), 256);
}

}  // namespace
}  // namespace motionrecon::internal
