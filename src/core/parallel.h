#pragma once
// Deterministic parallel helpers (rule N4): parallel only over independent items
// (strands, pixels, rows), each writing its own outputs. No reductions across items here;
// callers reduce per-item results afterwards in index order.
#include <cstddef>
#include <functional>
#include <memory>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#if defined(__SANITIZE_THREAD__)
#define HAIRREF_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define HAIRREF_TSAN 1
#endif
#endif

namespace hairref {

#ifdef HAIRREF_TSAN
// Under ThreadSanitizer the loops run on threads of hairref's own (parallel.cpp), whose
// synchronisation (a mutex and a condition variable) the sanitizer sees: Debian's libtbb
// is not instrumented, so TBB's fork and join are invisible to it and every loop looked
// raced. The chunks are TBB's (grain items each), run concurrently, so a race between two
// items of one loop is still reported (docs/testing.md, "Sanitizers").
void parallelChunks(size_t n, size_t grain, const std::function<void(size_t, size_t)>& chunk);
#endif

template <class F>
void parallelFor(size_t n, F&& f, size_t grain = 16) {
#ifdef HAIRREF_TSAN
  parallelChunks(n, grain, [&](size_t b, size_t e) {
    for (size_t i = b; i != e; ++i) f(i);
  });
#else
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, grain), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) f(i);
  });
#endif
}

// Limits TBB's worker count for the lifetime of the object (0 = all cores).
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);
  int threads() const { return threads_; }

 private:
  int threads_;
  std::unique_ptr<tbb::global_control> control_;
};

}  // namespace hairref
