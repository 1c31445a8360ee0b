// What a GPU build's test does: run the oracle's stage on the inputs it gave its shader,
// then diff the shader's output (here: a copy with rounding noise) against it.
#include <cmath>
#include <cstdio>

#include "geom/geom.h"
#include "oracle/diff.h"

int main() {
  using namespace hairref;
  std::vector<Vec4f> guide;
  for (int i = 0; i < 10; ++i) guide.push_back(Vec4f(std::cos(0.3f * i), -0.5f * i, std::sin(0.3f * i), 0));
  TessellatedGuides<float> ref = tessellate(TessellateParams{}, guide, {0, 10}, nullptr);
  std::vector<Vec4f> gpu = ref.pos;                     // the GPU's stream-out buffer would go here
  gpu[3].x = std::nextafter(gpu[3].x, 2.0f);            // one ulp of difference
  Buffer a = makeFloat4Buffer("g_TessellatedMasterStrand", "geom", ref.pos);
  Buffer b = makeFloat4Buffer("g_TessellatedMasterStrand", "gpu", gpu);
  BufferDiff d = diffBuffers(a, b, defaultTolerances().at("*"));
  std::printf("consumer: %s (max ulp %.0f)\n", verdictName(d.verdict), d.fields[0].maxUlp);
  return d.verdict == Verdict::kPass ? 0 : 1;
}
