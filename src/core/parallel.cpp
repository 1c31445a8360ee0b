#include "core/parallel.h"

#include <thread>

namespace hairref {

ThreadLimit::ThreadLimit(int threads) {
  threads_ = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
  control_ = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threads_));
}

}  // namespace hairref
