#include "core/timing.h"

#include <sys/resource.h>

namespace hairref {

uint64_t peakRssBytes() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return uint64_t(u.ru_maxrss) * 1024ull;  // Linux reports kilobytes
}

}  // namespace hairref
