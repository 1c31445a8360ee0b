#pragma once
// Test helper shared by the sdk11 geometry tests: the frames the simulation would carry for
// guides hanging along -y (x = -y, y = +x, z = -z), zero at each tip as the SDK keeps them.
#include <vector>

#include "core/vec.h"
#include "model/asset.h"

namespace hairref::sdk11::test {

inline std::vector<Vec4f> framesAlongMinusY(const HairAsset& a) {
  std::vector<Vec4f> f(3 * a.positions.size(), Vec4f(0, 0, 0, 0));
  for (uint32_t s = 0; s < a.strandCount(); ++s)
    for (uint32_t v = a.strandOffsets[s]; v + 1 < a.strandOffsets[s + 1]; ++v) {
      f[3 * v + 0] = Vec4f(0, -1, 0, 0);
      f[3 * v + 1] = Vec4f(1, 0, 0, 0);
      f[3 * v + 2] = Vec4f(0, 0, -1, 0);
    }
  return f;
}

}  // namespace hairref::sdk11::test
