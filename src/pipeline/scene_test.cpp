// Scene parsing: every error names the file, the line and the key.
#include <gtest/gtest.h>

#include "core/error.h"
#include "pipeline/pipeline.h"
#include "test_util.h"

using namespace hairref;

namespace {
std::string errorOf(const std::string& toml) {
  try {
    parseScene("s.toml", toml);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Scene, DefaultsAndValues) {
  Scene s = parseScene("s.toml", "[scene]\nname = \"x\"\nframes = 3\n[sim]\ndt = 0.05\niterations = 7\n[effects]\ncollisions = false\n");
  EXPECT_EQ(s.name, "x");
  EXPECT_EQ(s.frames, 3u);
  EXPECT_DOUBLE_EQ(s.sim.integrate.dt, 0.05);
  EXPECT_EQ(s.sim.distance.iterations, 7);
  EXPECT_FALSE(s.sim.collisions);
  EXPECT_FALSE(s.sim.wind.has_value());
  EXPECT_EQ(s.assets.kind, "procedural");
  EXPECT_TRUE(s.dump.all);
}

TEST(Scene, UnknownKeyNamesFileLineAndKey) {
  std::string e = errorOf("[scene]\nname = \"x\"\n\n[sim]\niteratons = 3\n");
  EXPECT_NE(e.find("s.toml:5:1"), std::string::npos) << e;
  EXPECT_NE(e.find("'sim.iteratons'"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
  e = errorOf("[scenery]\nname = 1\n");
  EXPECT_NE(e.find("'scenery'"), std::string::npos) << e;
}

TEST(Scene, WrongTypeAndOutOfRange) {
  std::string e = errorOf("[sim]\ndt = \"fast\"\n");
  EXPECT_NE(e.find("s.toml:2:6"), std::string::npos) << e;
  EXPECT_NE(e.find("'sim.dt'"), std::string::npos) << e;
  EXPECT_NE(e.find("expected a number"), std::string::npos) << e;
  e = errorOf("[sim]\ndt = -1.0\n");
  EXPECT_NE(e.find("out of range"), std::string::npos) << e;
  e = errorOf("[render]\nsamples = 3\n");
  EXPECT_NE(e.find("'render.samples'"), std::string::npos) << e;
  EXPECT_NE(e.find("D3D11"), std::string::npos) << e;
  e = errorOf("[tessellate]\nmethod = \"bezier\"\n");
  EXPECT_NE(e.find("not one of"), std::string::npos) << e;
  e = errorOf("[camera]\neye = [1, 2]\n");
  EXPECT_NE(e.find("array of 3 numbers"), std::string::npos) << e;
  e = errorOf("[scene]\nframes = 1.5\n");
  EXPECT_NE(e.find("expected an integer"), std::string::npos) << e;
}

TEST(Scene, SyntaxErrorHasPosition) {
  std::string e = errorOf("[scene\nname = 1\n");
  EXPECT_NE(e.find("s.toml:1:"), std::string::npos) << e;
  EXPECT_NE(e.find("TOML syntax"), std::string::npos) << e;
}

TEST(Scene, EffectTablesNeedTheirEffect) {
  // A table whose effect is off is validated but builds nothing.
  Scene off = parseScene("s.toml", "[wind]\ngrid = 16\n");
  EXPECT_FALSE(off.sim.wind.has_value());
  std::string e = errorOf("[wind]\ngrid = 1\n");
  EXPECT_NE(e.find("'wind.grid'"), std::string::npos) << e;
  Scene s = parseScene("s.toml", "[effects]\nwind = true\n[wind]\ngrid = 16\nambient = [1, 0, 0]\n");
  ASSERT_TRUE(s.sim.wind.has_value());
  EXPECT_EQ(s.sim.wind->grid, 16);
  EXPECT_FALSE(parseScene("s.toml", "[interhair]\ngrid = 16\n").sim.density.has_value());
  EXPECT_FALSE(parseScene("s.toml", "[curls]\nradius = 0.2\n").interpolate.curls);
  e = errorOf("[effects]\ncurls = true\n[curls]\nmode = \"table\"\n");
  EXPECT_NE(e.find("at least 4 control points"), std::string::npos) << e;
}

TEST(Scene, AssetFilesNeedAFolder) {
  std::string e = errorOf("[assets]\nkind = \"tfx\"\nfiles = [\"a.tfx\"]\n");
  EXPECT_NE(e.find("--assets"), std::string::npos) << e;
  SceneOverrides ov;
  ov.assetsDir = "/some/where";
  Scene s = parseScene("s.toml", "[assets]\nkind = \"tfx\"\nfiles = [\"a.tfx\"]\ndir = \"x\"\n", ov);
  EXPECT_EQ(s.assets.dir, "/some/where");  // --assets wins over assets.dir
}

TEST(Scene, ShippedScenesParse) {
  for (const char* n : {"default", "nvidia-longhair", "sintel-lite", "tressfx-ponytail"}) {
    SceneOverrides ov;
    ov.assetsDir = "/nonexistent";  // parsing does not touch the assets
    EXPECT_NO_THROW(loadScene(hairref::test::sourceDir() + "/data/scenes/" + n + ".toml", ov)) << n;
  }
}

TEST(Scene, Sdk11ProfileRejectsGenericKnobsAndDoublePrecision) {
  auto err = [](const std::string& text) {
    try {
      parseScene("s.toml", text);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string e = err("[sim]\nprofile = \"sdk11\"\ndamping = 0.1\n");
  EXPECT_NE(e.find("sim.damping"), std::string::npos) << e;
  EXPECT_NE(e.find("generic solvers"), std::string::npos) << e;
  EXPECT_NE(e.find("s.toml"), std::string::npos) << e;
  e = err("[sim]\nprofile = \"sdk11\"\n[effects]\ninterhair = true\n");
  EXPECT_NE(e.find("no inter-hair force"), std::string::npos) << e;
  e = err("[sim]\nprofile = \"sdk11\"\n[shape]\nmethod = \"angular\"\n");
  EXPECT_NE(e.find("[shape]"), std::string::npos) << e;
  Scene ok = parseScene("s.toml", "[sim]\nprofile = \"sdk11\"\niterations = 7\ndt = 0.05\nfix_sphere_centre = true\n");
  EXPECT_EQ(ok.sim.profile, SimProfile::kSdk11);
  EXPECT_EQ(ok.sim.sdk11.g_NumTotalConstraintIterations, 7);
  EXPECT_EQ(ok.sim.sdk11.g_timeStep, 0.05f);
  EXPECT_TRUE(ok.sim.sdk11.fixes.sphereCentre);
  Scene dbl = parseScene("s.toml", "[scene]\nprecision = \"double\"\n[sim]\nprofile = \"sdk11\"\n");
  LoadedAssets la = loadSceneAssets(dbl);
  EXPECT_THROW(Pipeline(dbl, std::move(la)), Error);
}

// The sdk11 frame's MSAA: the SDK's 8 by default, another standard count when asked (a
// device without 8x), never a count D3D11 has no pattern for.
TEST(Scene, Sdk11FrameSamples) {
  const std::string sdk = "[sim]\nprofile = \"sdk11\"\n";
  EXPECT_EQ(parseScene("s.toml", sdk).sdk11Render.samples, 8);
  EXPECT_EQ(parseScene("s.toml", sdk + "[render]\nsamples = 4\n").sdk11Render.samples, 4);
  const std::string e = errorOf(sdk + "[render]\nsamples = 6\n");
  EXPECT_NE(e.find("'render.samples'"), std::string::npos) << e;
  EXPECT_NE(e.find("D3D11 standard sample count"), std::string::npos) << e;
}
