#include "parallel_for.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <new>
#include <system_error>
#include <thread>
#include <vector>

#if defined(__unix__) || defined(__APPLE__)
#include <pthread.h>
#endif

namespace motionrecon::internal {
namespace {

constexpr int kMaxThreads = 256;

// One loop: its indices, how many calls have finished, and the first error. Shared
// between the caller and the workers that join it; a worker that starts after the
// caller has returned finds no index left and touches nothing else.
struct Loop {
  const std::function<void(int)>* body = nullptr;
  int count = 0;
  std::atomic<int> next{0};
  std::atomic<int> finished{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex mutex;  // guards error and the wake-up of the caller
  std::condition_variable done;

  // Claims and runs indices until none are left; true if this thread finished the last.
  bool Work() {
    int ran = 0;
    for (int i = next.fetch_add(1); i < count; i = next.fetch_add(1)) {
      if (!failed.load(std::memory_order_relaxed)) {
        try {
          (*body)(i);
        } catch (...) {
          std::lock_guard<std::mutex> lock(mutex);
          if (!error) error = std::current_exception();
          failed = true;
        }
      }
      ++ran;
    }
    return ran > 0 && finished.fetch_add(ran) + ran == count;
  }
};

class Pool {
 public:
  // Makes sure at least `helpers` workers exist (as many as can be started).
  void Reserve(int helpers) {
    std::lock_guard<std::mutex> lock(mutex_);
    while (static_cast<int>(workers_.size()) < helpers) {
      try {
        workers_.emplace_back([this] { Run(); });
      } catch (const std::system_error&) {
        break;  // no more threads to be had: fewer helpers, same result
      }
    }
  }

  // Queues the loop for up to `helpers` workers (no more than there are, so that a pool
  // that could start no thread keeps no entries). A failure to queue (memory) leaves
  // the entries queued so far, which only ever take indices the caller would otherwise
  // run itself: the caller's loop stays correct.
  void Submit(const std::shared_ptr<Loop>& loop, int helpers) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      helpers = std::min(helpers, static_cast<int>(workers_.size()));
      try {
        for (int k = 0; k < helpers; ++k) {
          queue_.push_back(loop);
          queued_.fetch_add(1, std::memory_order_release);
        }
      } catch (const std::bad_alloc&) {
        // fewer helpers; the caller works through the rest
      }
    }
    if (helpers <= 0) return;
    if (helpers == 1) {
      wake_.notify_one();
    } else {
      wake_.notify_all();
    }
  }

  int Workers() {
    std::lock_guard<std::mutex> lock(mutex_);
    return static_cast<int>(workers_.size());
  }

  // The process's pool. It is never destroyed: its workers wait for work until the
  // process exits, so no static destructor joins threads during interpreter shutdown.
  static Pool& Get() {
    static std::once_flag once;
    std::call_once(once, [] {
#if defined(__unix__) || defined(__APPLE__)
      // A forked child has the pool's memory but not its threads (and maybe a mutex
      // held by one of them): it starts a pool of its own, leaving the old one unused.
      pthread_atfork(nullptr, nullptr, [] { instance_ = new Pool; });
#endif
      instance_ = new Pool;
    });
    return *instance_;
  }

 private:
  void Run() {
    for (;;) {
      // Before sleeping, watch for the next loop a while: a solver's parallel sections
      // follow each other within tens to hundreds of microseconds, and a wake-up through
      // the condition variable costs about as much as a section's half.
      const auto until = std::chrono::steady_clock::now() + SpinTime();
      while (queued_.load(std::memory_order_acquire) == 0 && std::chrono::steady_clock::now() < until) {
        Pause();
      }
      std::shared_ptr<Loop> loop;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [this] { return !queue_.empty(); });
        loop = std::move(queue_.front());
        queue_.pop_front();
        queued_.fetch_sub(1, std::memory_order_relaxed);
      }
      if (loop->Work()) {
        std::lock_guard<std::mutex> lock(loop->mutex);
        loop->done.notify_all();
      }
    }
  }

 public:
  // How long a worker watches for the next loop, and a caller for its helpers' last
  // indices, before sleeping: longer than most gaps between a solver's sections, short
  // enough that an idle pool soon stops using a core. (A 51-frame whole-clip solve on 2
  // threads: no faster than on one when both sleep at once; 1.4x with 50-500 us.)
  // (None on one core: the thread it waits for could not run meanwhile.)
  static std::chrono::microseconds SpinTime() {
    static const std::chrono::microseconds spin(std::thread::hardware_concurrency() > 1 ? 200 : 0);
    return spin;
  }
  static void Pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }

 private:
  static inline Pool* instance_ = nullptr;
  std::atomic<int> queued_{0};  // entries in queue_, read without the mutex by spinning workers
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::shared_ptr<Loop>> queue_;
  std::vector<std::thread> workers_;
};

}  // namespace

int ResolveThreads(int num_threads) {
  if (num_threads <= 0) num_threads = static_cast<int>(std::thread::hardware_concurrency());
  return std::clamp(num_threads, 1, kMaxThreads);
}

void ParallelFor(int count, int num_threads, const std::function<void(int)>& body) {
  if (count <= 0) return;
  const int threads = std::min(ResolveThreads(num_threads), count);
  if (threads == 1) {
    for (int i = 0; i < count; ++i) body(i);
    return;
  }
  auto loop = std::make_shared<Loop>();
  loop->body = &body;
  loop->count = count;
  Pool& pool = Pool::Get();
  pool.Reserve(threads - 1);
  pool.Submit(loop, threads - 1);
  if (!loop->Work()) {
    // The helpers' last indices are usually done within microseconds: watch before sleeping.
    const auto until = std::chrono::steady_clock::now() + Pool::SpinTime();
    while (loop->finished.load(std::memory_order_acquire) != count &&
           std::chrono::steady_clock::now() < until) {
      Pool::Pause();
    }
    std::unique_lock<std::mutex> lock(loop->mutex);
    loop->done.wait(lock, [&] { return loop->finished.load() == count; });
  }
  if (loop->error) std::rethrow_exception(loop->error);
}

void ParallelForRanges(int count, int num_threads, const std::function<void(int, int)>& body) {
  if (count <= 0) return;
  const int ranges = std::min(ResolveThreads(num_threads), count);
  const int length = (count + ranges - 1) / ranges;
  const int used = (count + length - 1) / length;
  ParallelFor(used, used, [&](int r) { body(r * length, std::min(count, (r + 1) * length)); });
}

void ParallelForChunks(int count, int num_threads, int min_length,
                       const std::function<void(int, int)>& body) {
  if (count <= 0) return;
  const int threads = ResolveThreads(num_threads);
  const int length = std::max({1, min_length, (count + 4 * threads - 1) / (4 * threads)});
  const int chunks = (count + length - 1) / length;
  ParallelFor(chunks, threads, [&](int c) { body(c * length, std::min(count, (c + 1) * length)); });
}

int PoolWorkers() { return Pool::Get().Workers(); }

}  // namespace motionrecon::internal
