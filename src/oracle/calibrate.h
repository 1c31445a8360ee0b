#pragma once
// Tolerances from measurement (docs/oracle.md, "Calibration"): the differences between a
// reference and harmless candidates (other compilers' rounding, a GPU build), frame after
// frame, per buffer, in units of each buffer's magnitude (TolUnit::kVector for vectors,
// kScale for scalars, in the buffer's own format). The calibrated tolerance of a buffer:
//   pass  up to Q, the largest over all frames and candidates of the frame's quantile
//         1 - F (F: the base tolerance's failing fraction; F = 0: the largest difference),
//         rounded up to a power of two: what harmless builds were measured to do;
//   warn  up to margin x Q: room for frames and candidates not measured;
//   fail  beyond, on more than F of the components (F stays the base's: it is the share of
//         samples a rasterizer may flip, which is a property of the pass, not of the build).
// A buffer with no difference anywhere keeps its pass bound at 1 unit (warn: margin).
#include <map>
#include <string>
#include <vector>

#include "oracle/diff.h"

namespace hairref {

struct CalibrationPair {
  std::string candidate;  // a name for the tables ("fma", "lavapipe", ...)
  std::string reference, run;  // run folders: the reference's (for one-step: run --one-step-from) and the candidate's
};

struct BufferCalibration {
  std::string buffer;
  TolUnit unit = TolUnit::kVector;
  uint64_t frames = 0, components = 0, nonFinite = 0;  // nonFinite: components NaN/Inf in one run only
  std::vector<uint64_t> pooled;                       // errLog2 over every frame and candidate
  double quantile = 0;                                // Q before rounding (units)
  std::string at;                                     // where Q was measured: "candidate frame_NNNN"
  Tolerance tolerance;                                // the calibrated one
};

struct Calibration {
  double margin = 4;
  std::string mode;                     // the diff mode the tolerances are for
  std::vector<std::string> candidates;  // names, in order
  uint64_t framePairs = 0;              // frames diffed over all candidates
  std::vector<BufferCalibration> buffers;  // in the first reference frame's (pipeline) order
};

// Diffs every frame the two runs of each pair share; buffers in the base tolerances' "*"
// sense (no base entry) are calibrated like any other. Throws naming the run if a pair has
// no frames in common.
Calibration calibrate(const std::vector<CalibrationPair>& pairs, const std::map<std::string, Tolerance>& base, double margin,
                      const std::string& mode);
// The tolerances as a file loadTolerances reads (every buffer with its reason).
std::string calibrationJson(const Calibration& c);
// Markdown: per buffer the unit, frames, the pooled distribution (share of components up
// to 1, 16, 256, 4096 units), Q and where, and the tolerance.
std::string calibrationTable(const Calibration& c);

}  // namespace hairref
