#pragma once
// Reference sequences in chunks (docs/cluster.md). A sequence folder DIR holds:
//   sequence.json            the plan: scene, overrides, frames [first, end), chunks
//   state/<scene>/frame_N/   the simulation state after each frame (one sim-only run)
//   chunks/NNN/<scene>/...   each chunk's frames, rendered from the stored states as
//                            --one-step-from does, and chunks/NNN/done.json (their hashes)
//   <scene>/frame_N/         the merged frames (hard links into the chunks)
//   sequence_manifest.json   per-frame hashes and stage times, the toolchain, the chunks
// Each step of the simulation is a function of the stored state alone, so the merged frames
// are bit-identical to one uninterrupted `hairref run` (tests/sequence_test.cpp checks it).
// The tasks (sim, chunk i, merge) are what the local and Slurm executors run.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "cluster/executor.h"

namespace hairref {

struct SequencePlan {
  std::string dir;        // absolute
  std::string scenePath;  // absolute
  std::string assetsDir;
  std::vector<std::string> set;  // --set overrides
  uint32_t first = 0, end = 0;   // frames [first, end)
  std::vector<std::pair<uint32_t, uint32_t>> chunks;  // [a, b) each
  int threads = 0;        // per task (0: all the task's cores)
  std::string sceneName;
};

// Validates the scene (loadScene with the overrides), splits [first, end) into chunks of
// chunkFrames, and writes DIR/sequence.json. Throws for a scene whose state the chunks
// cannot restore (the talk/custom profile's wind grid is not stored).
SequencePlan planSequence(const std::string& dir, const std::string& scenePath, const std::string& assetsDir,
                          const std::vector<std::string>& set, uint32_t first, uint32_t end, uint32_t chunkFrames,
                          int threads);
SequencePlan readSequencePlan(const std::string& dir);

// The simulation from frame 0 to end - 1, each frame's state dumped under DIR/state.
void runSequenceSim(const SequencePlan& plan, bool quiet);
// True when chunk i's done.json lists every frame and each of its files is there with its
// size and (hashes: the rerun's and status's check) its sha256. The merge checks sizes only:
// it follows the chunks at once, and a rerun re-hashes.
bool sequenceChunkDone(const SequencePlan& plan, size_t i, bool hashes = true);
// Renders chunk i from the stored states (skipped when already done); writes done.json.
void runSequenceChunk(const SequencePlan& plan, size_t i, bool quiet);
// Links every chunk's frames into DIR/<scene>/ and writes DIR/sequence_manifest.json.
// Throws naming each chunk that is missing or incomplete.
void mergeSequence(const SequencePlan& plan);

// The sequence's tasks for an executor (cluster/executor.h): the simulation first, one
// array task per chunk, the merge.
TaskSet sequenceTasks(const SequencePlan& plan, bool quiet);

}  // namespace hairref
