#include "core/parallel.h"

#include <algorithm>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace hairref {

#ifdef HAIRREF_TSAN
namespace {
int tsanThreads = 0;           // ThreadLimit's count while one is alive (0: all cores)
thread_local bool inLoop = false;  // a loop inside a loop runs on its caller's thread
}  // namespace

void parallelChunks(size_t n, size_t grain, const std::function<void(size_t, size_t)>& chunk) {
  grain = std::max<size_t>(grain, 1);
  const size_t chunks = (n + grain - 1) / grain;
  const size_t threads = std::min<size_t>(chunks, size_t(tsanThreads > 0 ? tsanThreads : int(std::max(1u, std::thread::hardware_concurrency()))));
  if (inLoop || threads <= 1) {
    for (size_t c = 0; c < chunks; ++c) chunk(c * grain, std::min(n, (c + 1) * grain));
    return;
  }
  std::mutex m;
  size_t next = 0;
  auto work = [&] {
    inLoop = true;
    while (true) {
      size_t c;
      {
        std::lock_guard<std::mutex> lock(m);
        if (next == chunks) break;
        c = next++;
      }
      chunk(c * grain, std::min(n, (c + 1) * grain));
    }
    inLoop = false;
  };
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}
#endif

ThreadLimit::ThreadLimit(int threads) {
  threads_ = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
  control_ = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threads_));
#ifdef HAIRREF_TSAN
  tsanThreads = threads_;
#endif
}

}  // namespace hairref
