// The reports: runs of many frames diffed frame by frame and parting where they first fail
// (a frame the candidate lacks fails), image planes the candidate lacks fail, NaN in both is
// reported, and the JUnit XML, summary JSON, HTML report and .usda export carry the same
// verdicts, counts and worst elements.
#include <gtest/gtest.h>

#include <filesystem>
#include <limits>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "io/image_io.h"
#include "io/npy.h"
#include "oracle/report.h"
#include "test_util.h"

using namespace hairref;
namespace fs = std::filesystem;

namespace {

// A frame folder with 10 strands of 8 vertices (g_HairVertexPositions, indexed by
// g_StrandOffsets); `bad` moves strand 6, vertex 5 by 1% in y.
void writeFrame(const std::string& dir, bool bad, bool image) {
  fs::create_directories(dir);
  std::vector<Vec4f> v;
  for (int s = 0; s < 10; ++s)
    for (int i = 0; i < 8; ++i) v.push_back(Vec4f(float(s) * 0.1f, 3.0f - 0.4f * float(i), 1.5f, 0.0f));
  if (bad) v[6 * 8 + 5].y *= 1.01f;
  std::vector<uint32_t> o;
  for (int s = 0; s <= 10; ++s) o.push_back(uint32_t(8 * s));
  writeNpy(dir + "/g_HairVertexPositions.npy", makeFloat4Buffer("g_HairVertexPositions", "sim", v));
  writeNpy(dir + "/g_StrandOffsets.npy", makeUintBuffer("g_StrandOffsets", "sim", o));
  nlohmann::json m;
  m["buffers"] = {{{"name", "g_StrandOffsets"}, {"file", "g_StrandOffsets.npy"}},
                  {{"name", "g_HairVertexPositions"}, {"file", "g_HairVertexPositions.npy"}, {"indexed_by", "g_StrandOffsets"}}};
  if (image) {
    writeNpyFloat(dir + "/image.npy", std::vector<float>(4 * 3 * 3, 0.5f), {3, 4, 3});
    m["image"] = {{"width", 4}, {"height", 3}};
  }
  hairref::test::writeFile(dir + "/manifest.json", m.dump());
}

}  // namespace

TEST(Report, RunsPartWhereTheFirstFrameFailsAndEveryReportSaysSo) {
  const std::string dir = hairref::test::tempDir("report_runs");
  for (int f = 0; f < 3; ++f) writeFrame(dir + "/ref/scene/frame_000" + std::to_string(f), false, false);
  writeFrame(dir + "/cand/scene/frame_0000", false, false);
  writeFrame(dir + "/cand/scene/frame_0001", true, false);  // frame_0002 missing
  const auto tol = defaultTolerances();
  const SequenceDiff s = diffRuns(dir + "/ref", dir + "/cand", tol);
  ASSERT_EQ(s.frames.size(), 3u);
  EXPECT_EQ(s.diffs[0].verdict, Verdict::kPass);
  EXPECT_EQ(s.diffs[1].verdict, Verdict::kFail);
  EXPECT_EQ(s.diffs[2].verdict, Verdict::kFail);
  EXPECT_EQ(s.firstFailingFrame, 1);
  EXPECT_EQ(s.firstDivergent, "g_HairVertexPositions");
  EXPECT_EQ(s.verdict, Verdict::kFail);
  const std::string table = sequenceTable(s);
  EXPECT_NE(table.find("the runs part at frame_0001: g_HairVertexPositions"), std::string::npos) << table;
  EXPECT_NE(table.find("missing in the candidate run"), std::string::npos) << table;

  const std::string junit = junitXml(s);
  EXPECT_NE(junit.find("<testsuites name=\"hairref diff\" tests=\"5\" failures=\"2\" errors=\"0\">"), std::string::npos) << junit;
  EXPECT_NE(junit.find("strand 6, vertex 5"), std::string::npos) << junit;
  const nlohmann::json sum = nlohmann::json::parse(summaryJson(s, "ref", "cand"));
  EXPECT_EQ(sum["first_failing_frame"], "frame_0001");
  EXPECT_EQ(sum["frame_verdicts"]["pass"], 1);
  EXPECT_EQ(sum["frame_verdicts"]["fail"], 2);
  EXPECT_EQ(sum["frames"], 3);

  std::string refFrames, candFrames;
  ASSERT_EQ(runFrames(dir + "/ref", &refFrames).size(), 3u);
  ASSERT_EQ(runFrames(dir + "/cand", &candFrames).size(), 2u);
  const std::string html = htmlReport(s, refFrames, candFrames, tol);
  EXPECT_NE(html.find("The runs part at frame_0001"), std::string::npos);
  EXPECT_NE(html.find("<img alt=\"g_HairVertexPositions_strands.png\" src=\"data:image/png;base64,iVBORw0KGgo"), std::string::npos)
      << "the strand picture inlined as a PNG";
  EXPECT_NE(html.find("<td class=n>6</td><td class=n>5</td>"), std::string::npos) << "the worst element's strand and vertex";

  const std::string usda = dir + "/strands.usda";
  EXPECT_EQ(writeStrandsUsda(refFrames + "/frame_0001", candFrames + "/frame_0001", s.diffs[1], tol, usda), "g_HairVertexPositions");
  const std::string text = hairref::test::readFile(usda);
  EXPECT_EQ(text.rfind("#usda 1.0", 0), 0u);
  EXPECT_NE(text.find("int[] curveVertexCounts = [8, 8, 8, 8, 8, 8, 8, 8, 8, 8]"), std::string::npos);
  size_t red = 0;
  for (size_t at = text.find("(1, 0, 0)"); at != std::string::npos; at = text.find("(1, 0, 0)", at + 1)) ++red;
  EXPECT_EQ(red, 2u) << "the one vertex beyond tolerance, red in the reference and the candidate";
  EXPECT_NE(text.find("def BasisCurves \"candidate\""), std::string::npos);

  // The CLI: the runs, exit 1, every report written.
  std::string out;
  EXPECT_EQ(hairref::test::runCli(cat("diff ", dir, "/ref ", dir, "/cand --junit ", dir, "/j.xml --summary ", dir, "/s.json --html ", dir,
                                      "/r.html --usda ", dir, "/s.usda"),
                                  &out),
            1)
      << out;
  EXPECT_NE(out.find("the runs part at frame_0001"), std::string::npos) << out;
  for (const char* f : {"/j.xml", "/s.json", "/r.html", "/s.usda"}) EXPECT_TRUE(fs::exists(dir + f)) << f;
}

TEST(Report, AnImagePlaneTheCandidateLacksFailsAndNanInBothIsReported) {
  const std::string dir = hairref::test::tempDir("report_planes");
  writeFrame(dir + "/ref", false, true);
  writeFrame(dir + "/cand", false, false);
  RunDiff d = diffPaths(dir + "/ref", dir + "/cand", defaultTolerances());
  EXPECT_EQ(d.verdict, Verdict::kFail);
  EXPECT_EQ(d.firstDivergent, "image");
  EXPECT_NE(diffTable(d).find("missing in the candidate"), std::string::npos);

  std::vector<Vec4f> v(4, Vec4f(1, 2, 3, 4));
  v[2].y = std::numeric_limits<float>::quiet_NaN();
  const Buffer a = makeFloat4Buffer("x", "sim", v);
  const BufferDiff b = diffBuffers(a, a, defaultTolerances().at("*"));
  EXPECT_EQ(b.verdict, Verdict::kPass);
  EXPECT_EQ(b.fields[0].nanBoth, 1u);
  RunDiff r;
  r.buffers.push_back(b);
  EXPECT_NE(diffTable(r).find("1 components are NaN in both"), std::string::npos) << diffTable(r);
}

// Difference pictures read every format through the buffer's layout: an R16 strand buffer
// with one vertex off is one red cell (4 x 4 pixels), not half floats read as float32.
TEST(Report, StrandPictureOfAnR16BufferMarksTheOneVertexThatIsOff) {
  const std::string dir = hairref::test::tempDir("report_r16");
  for (int side = 0; side < 2; ++side) {
    const std::string f = dir + (side ? "/cand" : "/ref");
    fs::create_directories(f);
    std::vector<uint16_t> h(12, 0x3C00);  // 1.0 in every vertex of 3 strands x 4
    if (side) h[1 * 4 + 2] = 0x4000;      // strand 1, vertex 2: 2.0
    writeNpy(f + "/widths.npy", makeRawBuffer("widths", "geom", Layout::single("w", Format::R16_FLOAT), h));
    writeNpy(f + "/g_StrandOffsets.npy", makeUintBuffer("g_StrandOffsets", "geom", {0, 4, 8, 12}));
    nlohmann::json m;
    m["buffers"] = {{{"name", "g_StrandOffsets"}, {"file", "g_StrandOffsets.npy"}}, {{"name", "widths"}, {"file", "widths.npy"}, {"indexed_by", "g_StrandOffsets"}}};
    hairref::test::writeFile(f + "/manifest.json", m.dump());
  }
  const auto tol = defaultTolerances();
  const RunDiff d = diffPaths(dir + "/ref", dir + "/cand", tol);
  ASSERT_EQ(d.verdict, Verdict::kFail) << diffTable(d);
  writeDiffPictures(dir + "/ref", dir + "/cand", d, dir + "/pics", tol);
  int w = 0, hgt = 0;
  const std::vector<float> rgb = readPngLinear(dir + "/pics/widths_strands.png", &w, &hgt);
  ASSERT_EQ(w, 16);
  ASSERT_EQ(hgt, 12);
  int red = 0, redAtCell = 0;
  for (int y = 0; y < hgt; ++y)
    for (int x = 0; x < w; ++x) {
      const float* p = &rgb[size_t(y * w + x) * 3];
      const bool isRed = p[0] > 0.9f && p[1] < 0.1f;
      red += isRed;
      redAtCell += isRed && y / 4 == 1 && x / 4 == 2;
    }
  EXPECT_EQ(red, 16);
  EXPECT_EQ(redAtCell, 16);
}

// Exit precedence (docs/oracle.md, "Output"): a run with a failing frame and an unreadable
// one exits 2 (unusable outranks fail), and the table and JSON are still written, naming
// both the failure and what could not be read.
TEST(Report, AnUnreadableCandidateFrameIsUnusableAndTheTableGoesOn) {
  const std::string dir = hairref::test::tempDir("report_unreadable");
  for (int f = 0; f < 3; ++f) writeFrame(dir + "/ref/scene/frame_000" + std::to_string(f), false, false);
  writeFrame(dir + "/cand/scene/frame_0000", true, false);
  writeFrame(dir + "/cand/scene/frame_0001", false, false);
  writeFrame(dir + "/cand/scene/frame_0002", false, false);
  hairref::test::writeFile(dir + "/cand/scene/frame_0001/manifest.json", "{not json");
  std::string out;
  EXPECT_EQ(hairref::test::runCli("diff " + dir + "/ref " + dir + "/cand --json " + dir + "/r.json", &out), 2) << out;
  EXPECT_NE(out.find("frame_0000   fail"), std::string::npos) << out;
  EXPECT_NE(out.find("frame_0001   unusable  frame"), std::string::npos) << out;
  EXPECT_NE(out.find("manifest.json: not valid JSON"), std::string::npos) << out;
  EXPECT_NE(out.find("frame_0002   pass"), std::string::npos) << out;
  const auto j = nlohmann::json::parse(hairref::test::readFile(dir + "/r.json"));
  EXPECT_EQ(j["verdict"], "unusable");
  // An unreadable reference is the user's error: no table, exit 2 with the file named.
  hairref::test::writeFile(dir + "/ref/scene/frame_0002/manifest.json", "{not json");
  EXPECT_EQ(hairref::test::runCli("diff " + dir + "/ref/scene/frame_0002 " + dir + "/cand/scene/frame_0002", &out), 2);
  EXPECT_NE(out.find("ref/scene/frame_0002/manifest.json: not valid JSON"), std::string::npos) << out;
}
