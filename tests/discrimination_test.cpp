// The oracle's discrimination proof: candidates made by running the stages with harmless
// changes must pass; candidates with injected bugs must fail. One step from the same
// state (frame 0), so the simulation's chaos does not blur the verdict.
#include <gtest/gtest.h>

#include <functional>
#include <map>

#include "core/parallel.h"
#include "oracle/diff.h"
#include "pipeline/pipeline.h"
#include "test_util.h"

using namespace hairref;

namespace {

struct Case {
  std::string name;
  bool bug;
  std::vector<std::string> set;
  std::function<void(LoadedAssets&)> editAssets;
  int threads = 2;
};

const std::vector<std::string> kBase = {
    "interpolate.strands_per_guide=4", "render.width=96",  "render.height=72", "render.samples=4",
    "shadows.method=\"pcf\"",          "shadows.map_size=256", "shading.preset=\"sdk11_30\""};

std::map<std::string, Buffer> frame(const Case& c) {
  SceneOverrides ov;
  ov.set = kBase;
  for (auto& s : c.set) ov.set.push_back(s);
  Scene sc = loadScene(hairref::test::sourceDir() + "/data/scenes/default.toml", ov);
  LoadedAssets la = loadSceneAssets(sc);
  if (c.editAssets) c.editAssets(la);
  ThreadLimit tl(c.threads);
  Pipeline p(sc, std::move(la));
  FrameOutput f = p.runFrame(0);
  std::map<std::string, Buffer> out;
  for (auto& b : f.buffers) out[b.name] = b;
  std::vector<Vec3f> rgb(f.image.rgb.size() / 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = Vec3f(f.image.rgb[3 * i], f.image.rgb[3 * i + 1], f.image.rgb[3 * i + 2]);
  out["image"] = makeRawBuffer("image", "render", Layout::single("rgb", Format::R32G32B32_FLOAT), rgb);
  return out;
}

}  // namespace

TEST(Discrimination, HarmlessChangesPassAndInjectedBugsFail) {
  auto ref = frame({"reference", false, {}});
  const std::vector<Case> cases = {
      {"another thread count", false, {}, nullptr, 1},
      {"FMA contraction", false, {"inject.fma=true"}},
      {"a different summation order", false, {"inject.reassociate=true"}},
      {"a float rsqrt with GPU-like error", false, {"inject.approx_rsqrt=true"}},
      {"odd batch before even", true, {"sim.order=\"odd_even\""}},
      {"one rest length off by 1%", true, {}, [](LoadedAssets& a) {
         HairAsset& h = a.hair;
         uint32_t i = h.strandOffsets[10] + 3;
         Vec3f d = h.positions[i + 1].xyz() - h.positions[i].xyz();
         for (uint32_t k = i + 1; k < h.strandOffsets[11]; ++k) h.positions[k].setXyz(h.positions[k].xyz() + d * 0.01f);
       }},
      {"collision push with the wrong sign", true, {"inject.collision_sign_flip=true"}},
      {"a pinned root left free", true, {}, [](LoadedAssets& a) { a.hair.positions[a.hair.strandOffsets[20] + 1].w = 0.0f; }},
      {"B-spline instead of Catmull-Rom", true, {"tessellate.method=\"bspline\""}},
      {"dt 0.1001 instead of 0.1", true, {"sim.dt=0.1001"}},
      {"a strand index off by one in interpolation", true, {"inject.strand_index_offset=1"}},
      {"secondary highlight shift with the wrong sign", true, {"shading.secondary_shift=0.3"}},
      {"shadow bias off by one texel", true, {"shadows.bias=0.0844"}},
  };
  auto tol = tolerancesForMode("one-step");
  int caught = 0, bugs = 0, falseAlarms = 0, harmless = 0;
  for (const Case& c : cases) {
    auto cand = frame(c);
    Verdict worst = Verdict::kPass;
    std::string where;
    for (auto& [name, rb] : ref) {
      if (!cand.count(name)) continue;
      BufferDiff d = diffBuffers(rb, cand[name], toleranceFor(tol, name), ref.count("g_StrandOffsets") ? &ref["g_StrandOffsets"] : nullptr);
      if (int(d.verdict) > int(worst)) { worst = d.verdict; where = name + ": " + d.message; }
    }
    const bool failed = worst == Verdict::kFail || worst == Verdict::kUnusable;
    std::printf("%-48s %-5s -> %-8s %s\n", c.name.c_str(), c.bug ? "bug" : "ok", verdictName(worst), failed ? where.substr(0, 140).c_str() : "");
    if (c.bug) { ++bugs; caught += failed; EXPECT_TRUE(failed) << c.name << " was not caught"; }
    else { ++harmless; falseAlarms += failed; EXPECT_FALSE(failed) << c.name << " raised a false alarm: " << where; }
  }
  std::printf("detection %d/%d, false alarms %d/%d\n", caught, bugs, falseAlarms, harmless);
}
