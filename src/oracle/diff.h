#pragma once
// The oracle's diff: a reference buffer against a candidate (a GPU build's dump), field by
// field and component by component. Reports max absolute, max relative and max ulp error,
// RMS, an ulp histogram, the count over tolerance, NaN/Inf counts, and the worst elements
// mapped to (strand, vertex) through the strand-offsets buffer; then a verdict against
// tolerances stored as data (oracle/tolerances.h).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/buffer.h"

namespace hairref {

// What one "ulp" of a difference is. kComponent: the float32 ulps between the two values
// (the distance in representable floats; a component near zero has tiny ulps). kVector: the
// ulp, in the field's own format, of the reference element's vector length (a position's
// rounding is relative to |p|, not to a coordinate that happens to be near 0). kScale: that
// ulp of the field's largest finite reference magnitude (scalar grids, depths, colour).
// The format's ulp: float32 2^(e-23), R16 half 2^(e-10) (subnormal below 2^-14), float64
// 2^(e-52), UNORM8 1/255, integers 1.
enum class TolUnit { kComponent, kVector, kScale };
const char* tolUnitName(TolUnit u);

struct Tolerance {
  double maxUlp = 16;          // pass: every component within this many ulps (of `unit`)...
  double absFloor = 1e-6;      // ...or this absolute difference (values near zero)
  double warnUlp = 4096;       // warn (not fail) up to here
  double maxFailFraction = 0;  // fraction of components allowed beyond warn before failing
  std::string reason;          // why these values (docs/oracle.md)
  TolUnit unit = TolUnit::kComponent;
  // The format whose ulp kVector/kScale count in, when the dump holds a narrower format's
  // values in a wider one (the wind's R16 texels as float32, the frame's RGBA8 colour as
  // float): "ulp_format" in a tolerances file. Unset: the field's own format.
  std::optional<Format> ulpFormat;
};

// Differences in a tolerance's units on a log2 scale (calibration, hairref calibrate):
// bucket 0 holds differences within the absolute floor (or none), bucket k >= 1 those in
// (2^(k-1+kErrLog2Min-1), 2^(k-1+kErrLog2Min)] units.
inline constexpr int kErrLog2Min = -8, kErrBuckets = 66;
int errBucket(double units);
double errBucketUpper(int bucket);  // the bucket's upper bound in units (0 for bucket 0)

enum class Verdict { kPass, kWarn, kFail, kUnusable };
const char* verdictName(Verdict v);

struct Worst {
  uint64_t element = 0;
  int component = 0;
  int64_t strand = -1, vertex = -1;  // when the buffer is indexed by strand offsets
  double ref = 0, cand = 0, ulps = 0;
};

struct FieldDiff {
  std::string field;
  uint64_t components = 0;
  double maxAbs = 0, maxRel = 0, maxUlp = 0, rms = 0;
  std::vector<uint64_t> ulpHistogram;  // buckets: 0, 1, 2-4, 5-16, 17-256, 257-4096, > 4096
  uint64_t overTolerance = 0, overWarn = 0;
  uint64_t nanRef = 0, nanCand = 0, nanBoth = 0, infRef = 0, infCand = 0;  // NaN in both passes, and is reported
  uint64_t nanRefOnly = 0;  // NaN in the reference only: not judged, a warning (the reference's own instability)
  std::vector<Worst> worst;  // largest ulp errors, worst first
  std::vector<uint64_t> errLog2;  // kErrBuckets: every component's difference (errBucket)
};

struct BufferDiff {
  std::string name;
  Verdict verdict = Verdict::kPass;
  std::string message;  // why unusable or failed, in one line
  std::vector<FieldDiff> fields;
  Tolerance tolerance;
};

// Distance in float32 ulps between two finite values (0 for equal, including +0/-0).
double ulpDistance(float a, float b);

// offsets: the strand-offsets buffer (count strands+1) for (strand, vertex), or null.
BufferDiff diffBuffers(const Buffer& ref, const Buffer& cand, const Tolerance& tol, const Buffer* offsets = nullptr,
                       int worstCount = 5);

// Default tolerances per buffer (by name; "~part" matches names containing part; "*" the
// fallback), each with its reason.
std::map<std::string, Tolerance> defaultTolerances();
// The sets of `hairref diff --mode`: "frame" (the defaults: a candidate's frame against the
// reference's, both run from the same start), "sequence" (the same, frame after frame of two
// runs), "one-step" (a candidate's step from the reference's own state, --seed-state: only
// that step's rounding, tens of ulps). Throws on another name.
std::map<std::string, Tolerance> tolerancesForMode(const std::string& mode);
// Tolerances from a JSON file {"name": {"max_ulp": .., "abs_floor": .., "warn_ulp": .., "max_fail_fraction": .., "unit":
// "component"|"vector"|"scale", "reason": ".."}}
// over `base` (a buffer the file leaves out keeps its base tolerance).
std::map<std::string, Tolerance> loadTolerances(const std::string& path, std::map<std::string, Tolerance> base = defaultTolerances());
const Tolerance& toleranceFor(const std::map<std::string, Tolerance>& t, const std::string& buffer);

// A raw binary buffer described by a layout JSON: {"name", "count", "stride", "fields":
// [{"name", "format", "offset"}], "indexed_by"}; sizes are checked against the file.
// With `like` (the reference buffer) the layout may leave out "count" and "fields" (and
// give only a GPU's padded "stride"): they are the reference's; layoutJsonPath "reference"
// is the reference's layout as it stands (docs/oracle.md, "Inputs").
Buffer readRawBuffer(const std::string& binPath, const std::string& layoutJsonPath, const Buffer* like = nullptr);

struct RunDiff {
  std::vector<BufferDiff> buffers;  // run folders: in the reference manifest's (pipeline) order, then the image planes
  Verdict verdict = Verdict::kPass;
  std::string firstDivergent;       // the first buffer that fails or is unusable, in that order ("" none)
};
// Two run-frame folders (manifest.json + .npy) or two .npy files; buffers paired by name.
// A candidate that cannot be read (a malformed manifest or .npy) is a RunDiff with one
// unusable entry "frame" naming the problem, so a run's table goes on; a reference that
// cannot be read throws (Error naming the file).
RunDiff diffPaths(const std::string& ref, const std::string& cand, const std::map<std::string, Tolerance>& tol);
std::string diffTable(const RunDiff& d);
// Difference pictures into dir: image_diff.png (|cand - ref| x gain per pixel) and, for each
// strand-indexed buffer that differs, <name>_strands.png (row = strand, column = vertex,
// brightness = log2 of the ulp error, red beyond the tolerance).
void writeDiffPictures(const std::string& ref, const std::string& cand, const RunDiff& d, const std::string& dir,
                       const std::map<std::string, Tolerance>& tol);
std::string diffJson(const RunDiff& d);

}  // namespace hairref
