#pragma once
// Deterministic parallel helpers (rule N4): parallel only over independent items
// (strands, pixels, rows), each writing its own outputs. No reductions across items here;
// callers reduce per-item results afterwards in index order.
#include <cstddef>
#include <memory>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

namespace hairref {

template <class F>
void parallelFor(size_t n, F&& f, size_t grain = 16) {
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, grain), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) f(i);
  });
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
