#pragma once
// The oracle's diffs as users and CI systems read them: two runs of many frames compared
// frame by frame (with the first frame and buffer where they part), JUnit XML and a
// summary JSON for CI, a self-contained HTML report (tables, the difference pictures
// inlined, the worst elements), and a .usda export of the reference and candidate strands
// with the error per vertex (usdview, Blender, Houdini open it).
#include <map>
#include <string>
#include <vector>

#include "oracle/diff.h"

namespace hairref {

struct SequenceDiff {
  std::vector<std::string> frames;  // frame folder names in order ("" for a single pair of paths)
  std::vector<RunDiff> diffs;       // one per frame
  Verdict verdict = Verdict::kPass;
  int firstFailingFrame = -1;       // index into frames of the first that fails or is unusable; -1 none
  std::string firstDivergent;       // that frame's first divergent buffer
};

// The frame folders (frame_NNNN, sorted) of a run: in dir itself, or in its only subfolder
// (`hairref run --out DIR` writes DIR/<scene>/frame_NNNN). *framesDir gets the folder that
// holds them. Empty: dir is not a run.
std::vector<std::string> runFrames(const std::string& dir, std::string* framesDir);

// Every reference frame against the candidate's frame of the same name; a frame the
// candidate lacks is a failure.
SequenceDiff diffRuns(const std::string& refRun, const std::string& candRun, const std::map<std::string, Tolerance>& tol);
// One pair of paths as a sequence of one, for the reports below.
SequenceDiff singleDiff(const RunDiff& d);

// The frame the reports show in full: the first that fails, else the last (-1: none).
int frameToShow(const SequenceDiff& s);

// Per frame: verdict, first divergent buffer, the worst buffer by max ulp; then where the
// runs part.
std::string sequenceTable(const SequenceDiff& s);
std::string sequenceJson(const SequenceDiff& s);
// JUnit XML: a testsuite per frame, a testcase per buffer (failure: fails; error:
// unusable; warn: passes with the reason in system-out).
std::string junitXml(const SequenceDiff& s);
// {verdict, frames, first_failing_frame, first_divergent, counts by verdict}.
std::string summaryJson(const SequenceDiff& s, const std::string& ref, const std::string& cand);
// A self-contained page: the per-frame table, then the first failing frame (else the last)
// in full, with its difference pictures (writeDiffPictures) inlined as data URIs.
std::string htmlReport(const SequenceDiff& s, const std::string& refFrames, const std::string& candFrames,
                       const std::map<std::string, Tolerance>& tol);
// The strands of one strand-indexed position buffer of a frame (the first divergent one
// with 3 or more components, else particlePositions or the first strand-indexed one) as two
// BasisCurves, /hairref/reference and /hairref/candidate, with primvars:error (per vertex,
// the largest component difference) and displayColor (red beyond the warn bound). Returns
// the buffer it wrote; throws Error when the frame has none.
std::string writeStrandsUsda(const std::string& refFrame, const std::string& candFrame, const RunDiff& d,
                             const std::map<std::string, Tolerance>& tol, const std::string& path);

}  // namespace hairref
