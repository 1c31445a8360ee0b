#pragma once
// The error of each rendering approximation against its ground truth on the same frame
// (issue: rendering reference, item 7): shadow methods against ray-traced transmittance,
// transparency against exact compositing, sample counts against 16 samples. Each variant
// is the scene with a few keys overridden (the same mechanism as --set), so the numbers
// are reproducible from the command line.
#include <string>
#include <vector>

#include "pipeline/scene.h"

namespace hairref {

struct RenderErrorRow {
  std::string group;     // shadows | transparency | samples
  std::string variant;   // e.g. "pcf taps=36"
  std::string truth;     // what it is compared with
  double rmsColor = 0;   // RMS over all pixels and channels, linear RGB
  double rmsShadow = 0;  // RMS of the visibility buffer over hair pixels (shadow group)
  double maxColor = 0;
  double seconds = 0;    // render time of the variant
  std::string png;       // image file written (when an output folder is given)
};

struct RenderStudyOptions {
  std::string scenePath;
  SceneOverrides base;   // --assets and --set of the caller
  int width = 480, height = 300;
  std::string outDir;    // PNGs and the table; empty = none
  bool quick = false;    // fewer variants (tests)
};

std::vector<RenderErrorRow> renderErrorStudy(const RenderStudyOptions& o);
std::string renderErrorTable(const std::vector<RenderErrorRow>& rows);  // markdown

}  // namespace hairref
