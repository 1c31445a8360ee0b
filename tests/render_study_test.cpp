// The rendering error study on a small frame: errors fall as each approximation gets
// more of its budget (layers, slices, samples), as the theory says they must.
#include <gtest/gtest.h>

#include <map>

#include "pipeline/render_study.h"
#include "test_util.h"

using namespace hairref;

TEST(RenderStudy, ErrorsFallMonotonicallyWithLayersSlicesAndSamples) {
  RenderStudyOptions o;
  o.scenePath = hairref::test::sourceDir() + "/data/scenes/default.toml";
  o.width = 96;
  o.height = 72;
  o.quick = true;
  o.base.set = {"interpolate.strands_per_guide=16"};
  auto rows = renderErrorStudy(o);
  std::map<std::string, RenderErrorRow> by;
  for (auto& r : rows) by[r.group + "/" + r.variant] = r;
  ASSERT_TRUE(by.count("transparency/peel layers=1"));
  EXPECT_LT(by["transparency/peel layers=4"].rmsColor, by["transparency/peel layers=1"].rmsColor);
  EXPECT_LT(by["samples/samples=8"].rmsColor, by["samples/samples=1"].rmsColor);
  EXPECT_LT(by["shadows/osm slices=32"].rmsShadow, by["shadows/osm slices=4"].rmsShadow);
  EXPECT_LE(by["shadows/dom layers=4"].rmsShadow, by["shadows/dom layers=1"].rmsShadow);
  // The truth rows carry no error (they are the truth); the variant rendered with the
  // truth's own settings must measure exactly zero, or the render or the comparison is off.
  EXPECT_EQ(by["samples/samples=16"].rmsColor, 0.0);
  EXPECT_EQ(by["samples/samples=16"].maxColor, 0.0);
  EXPECT_GT(by["samples/samples=1"].maxColor, 0.0);
  std::printf("%s", renderErrorTable(rows).c_str());
}
