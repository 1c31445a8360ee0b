#pragma once
// The pipeline: assembled from a scene, it owns the simulation state and every stage
// buffer, runs one frame at a time, and hands back named buffers for dumping. A stage
// the scene does not call for is never constructed (no allocation, no time).
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/buffer.h"
#include "core/timing.h"
#include "model/asset.h"
#include "io/vdb.h"
#include "pipeline/scene.h"
#include "render/render.h"
#include "sim/simulator.h"

namespace hairref {

struct Sdk11Backend;  // pipeline/sdk11_backend.h

// Loads every file the scene names (strands, obstacles, meshes, animation, triangulation).
struct LoadedAssets {
  HairAsset hair;
  std::optional<HeadAnimation> animation;
  std::vector<float> rootStiffness;  // per strand, from the stiffness map (empty: constant)
  std::optional<Image8> stiffnessMap;  // the map itself (the sdk11 profile samples it as CreateForceVB does)
  std::optional<Image8> densityMap, thicknessMap, lodDensityMap, lodThicknessMap;  // interpolation maps
  std::optional<Image8> hairTexture;  // shading colour at the root uv
  // The sdk11 geometry's maps (Scene::sdk11Geometry): strand counts (raw) and widths (DDS).
  struct Sdk11Maps {
    Image8 clumpCounts, wispCounts, thicknessClump, thicknessBarycentric;
    // RenderPS's textures (absent for other assets: white).
    std::optional<Image8> hairTexture, specularNoise;
    std::array<std::vector<Image8>, 4> hairSpecMaps;
    std::optional<TriMesh> scalp;  // scalp_mesh.sdkmesh (the frame draws it with the hair texture)
  };
  std::optional<Sdk11Maps> sdk11Maps;
};
LoadedAssets loadSceneAssets(const Scene& sc);

struct StageInfo {  // the buffers a stage produces are in the catalog (BufferInfo::stage)
  std::string name;    // "sim.integrate", "geom.tessellate", ...
  std::string params;  // printable parameters
};

struct BufferInfo {
  std::string name, stage, note;
  Layout layout;
  uint64_t count = 0;
};

struct FrameOutput {
  uint32_t frame = 0;
  std::vector<Buffer> buffers;  // the selected buffers, in stage order
  ImageF image;
  SimDiagnostics sim;
  WindDiagnostics wind;
  TessellateDiagnostics tess;
  InterpolateDiagnostics interp;
  RenderDiagnostics render;
  uint64_t ribbonDegenerate = 0;
};

class Pipeline {
 public:
  Pipeline(const Scene& sc, LoadedAssets assets);
  ~Pipeline();
  Pipeline(Pipeline&&) noexcept;

  const Scene& scene() const;
  const HairAsset& asset() const;
  const std::vector<StageInfo>& stages() const;
  bool hasStage(const std::string& name) const;
  // Every buffer a frame can produce (default and sub-stage), with its layout and count.
  std::vector<BufferInfo> bufferCatalog() const;
  // Bytes the pipeline holds for one stage (state, grids, outputs), or all stages ("").
  uint64_t heldBytes(const std::string& stage = "") const;
  const std::vector<StageTime>& stageTimes() const;

  // Which buffers to hand back: empty = the default set (every stage output).
  // Throws naming the unknown buffer.
  void selectDumps(const std::vector<std::string>& names);
  // One-step diffs: replace the simulation state with a candidate's dumped buffers
  // (g_HairVertexPositions and ...Prev of its frame N); the next runFrame steps from it.
  void seedState(const Buffer& pos, const Buffer& prev);
  // The sdk11 wind's state (VELOCITY0 and the warm-start pressure) from a candidate's dump;
  // the fluid's host counters stay this run's. Throws without the sdk11 wind.
  void seedWind(const Buffer& velocity, const Buffer& pressure);
  // The sdk11 coordinate frames (g_coordinateFrames), which the next dispatch rotates.
  void seedFrames(const Buffer& frames);
  // The sdk11 profile's shader passes on a backend (pipeline/sdk11_backend.h; the Vulkan
  // build is gpu/sdk11_vulkan.h). Throws when the scene is not the sdk11 profile.
  void useSdk11Backend(std::shared_ptr<Sdk11Backend> backend);
  const Sdk11Backend* sdk11Backend() const;
  // simOnly: simulation stages only (no geometry, no image): soaks and sim studies.
  FrameOutput runFrame(uint32_t frame, bool simOnly = false);
  // The grids of the last frame (density, wind velocity) for .vdb export.
  std::vector<DenseGridView> grids() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

struct RunOptions {
  std::string outDir = "out";
  int threads = 0;                 // 0 = all cores
  std::vector<std::string> dump;   // overrides the scene's [dump] when non-empty
  bool writeFiles = true;
  bool quiet = false;
  bool simOnly = false;            // simulation only: no geometry, no image
  std::string seedState;           // folder with a candidate's frame N (one-step diffs)
  uint32_t startFrame = 0;         // first frame to run (N + 1 when seeding from frame N)
  // A candidate's run folder: every frame f after the first starts from the candidate's
  // frame f - 1 (its positions and, under the sdk11 profile, its wind textures), so each
  // frame is one step of this build from the candidate's state (one-step diffs of a whole
  // run, docs/oracle.md).
  std::string oneStepFrom;
  // The sdk11 passes on a backend (hairref run --backend vulkan); null: all on the CPU.
  std::function<std::shared_ptr<Sdk11Backend>(const Scene&)> makeSdk11Backend;
  std::function<void(const std::string&)> log;  // progress and summary lines (stderr in the CLI)
};

struct RunResult {
  std::string outDir;
  std::vector<std::string> frameDirs;
  std::vector<StageTime> stageTimes;
  uint64_t peakRssBytes = 0;
  double seconds = 0;
  std::vector<FrameOutput> frames;  // kept only when !writeFiles (tests)
};

RunResult runScene(const Scene& sc, const RunOptions& opt);

// Manifest JSON text for one frame (pipeline/manifest.cpp).
std::string manifestJson(const Pipeline& p, const FrameOutput& f, const std::vector<std::string>& files, int threads,
                         double frameSeconds);

}  // namespace hairref
