#pragma once
// A scene: what to load, which effects to simulate, each stage's method and parameters,
// the camera, light and image, the frame count and which buffers to dump. Read from
// TOML (docs/formats.md lists every key). Unknown keys, wrong types and values out of
// range are errors naming the file, the line and the key.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "geom/geom.h"
#include "geom/interpolate.h"
#include "io/procedural.h"
#include "render/render.h"
#include "render/sdk11_render.h"
#include "sim/simulator.h"

namespace hairref {

struct AssetSpec {
  std::string kind = "procedural";  // procedural | sdk11 | cyhair | tfx
  std::string dir;                  // resolved folder (from dir, --assets, HAIRREF_ASSETS or the default)
  std::string dirKey;               // as written in the scene
  std::vector<std::string> files;   // cyhair / tfx strand files, relative to dir
  std::vector<std::string> meshes;  // render meshes (.obj / .sdkmesh), relative to dir
  std::string triangulation;        // optional multi-strand triangulation file
  double scale = 1.0;               // uniform scale applied to strands and meshes on load
  // Copies of every strand (a large-asset benchmark from a shipped one): copy c is moved by
  // c * replicateOffset, its uv, triangles and pins copied. 1: the asset as loaded.
  uint32_t replicate = 1;
  Vec3d replicateOffset{0, 0, 0};
  ProceduralParams procedural;
  // sdk11
  std::string hairFile = "hair_vertices.txt";
  std::string collisionFile = "collision_objects.txt";
  bool flipZ = true;
  bool shortHair = false;
};

struct ObstacleSpec {
  std::string kind = "sphere";  // sphere | cylinder | capsule
  std::string name;
  Vec3d centre{0, 0, 0};
  Vec3d radii{1, 1, 1};         // semi-axes (cylinder: radius x, height y, radius z)
  Vec3d rotationRad{0, 0, 0};   // D3DX order: RotX * RotY * RotZ
  double halfLength = 0.5;      // capsule: half length of the axis segment, in radii
  std::vector<std::string> labels;  // e.g. "no-move"
};

struct AnimationSpec {
  std::string kind = "none";  // none | recorded | scripted
  std::string file;           // recorded: relative to the asset folder
  bool accumulate = true;     // recorded: rows are per-frame increments (SDK files)
  // scripted: rotation about y and translation, both sinusoidal with one period.
  double amplitudeDeg = 20.0;
  Vec3d translation{0, 0, 0};
  double periodFrames = 60.0;
};

struct DumpSpec {
  bool all = true;
  std::vector<std::string> names;  // buffer names when not all
};

// The sdk11 profile's geometry inputs (files in the asset folder; the SDK's names).
struct Sdk11GeometrySpec {
  std::string clumpCounts = "ClumpMapBarycentric.raw";        // S strands per guide: byte / 255 x 80
  std::string wispCounts = "DensityMapBarycentric.raw";       // M strands per wisp: byte / 255 x 45
  std::string thicknessClump = "densityThicknessMapClump.dds";             // S width (red)
  std::string thicknessBarycentric = "densityThicknessMapBarycentric.dds"; // M width and taper (red)
  bool curly = false;  // g_bCurlyHair (off at start-up)
  // The files are read when the asset is the SDK's (assets.kind = "sdk11") or a key names
  // one; other assets get white maps (80 S strands per guide, 45 M per wisp, width 1).
  bool filesNamed = false;
};

struct Scene {
  std::string path;
  std::string text;   // the file's bytes (hashed into manifests)
  std::string name;
  uint32_t frames = 1;
  uint64_t seed = 1;
  std::string precision = "float";  // float | double (rule N1)
  std::string profile = "custom";   // sdk11 | talk | custom: a note of which preset the file follows

  AssetSpec assets;
  std::vector<ObstacleSpec> extraObstacles;
  AnimationSpec animation;

  // Effects: absent = not constructed (sim.density and sim.wind are optionals).
  bool gravity = true;
  SimConfig sim;               // gravity zeroed when the effect is off
  std::string stiffnessMap;    // DDS in the asset folder, channel R at the root uv
  std::string densityMap, thicknessMap;  // interpolation maps (DDS, or .raw 8-bit square)
  std::string lodDensityMap, lodThicknessMap;  // designer LOD maps, lerped by the LOD factor
  std::string hairTexture;     // shading.hair_texture (DDS): colour at the root uv
  TessellateParams tessellate;
  Sdk11GeometrySpec sdk11Geometry;  // used when sim.profile = "sdk11"
  sdk11::Sdk11RenderParams sdk11Render;  // the sdk11 frame (render/sdk11_render.h)
  InterpolateParams interpolate;
  RenderParams render;
  bool cameraAuto = false;     // frame the hair's bounds
  DumpSpec dump;
};

struct SceneOverrides {
  std::string assetsDir;  // --assets
  std::optional<uint32_t> frames;
  // --set KEY=VALUE: dotted key, TOML value (e.g. interpolate.method="multi", sim.iterations=40).
  // Applied to the file's table before validation, so the same rules and errors apply.
  std::vector<std::string> set;
};

// Parses and validates a scene. assetsDir resolution order: --assets, HAIRREF_ASSETS,
// the scene's assets.dir (relative to the scene file), then the scene's default.
Scene loadScene(const std::string& path, const SceneOverrides& ov = {});
Scene parseScene(const std::string& path, const std::string& text, const SceneOverrides& ov = {});

}  // namespace hairref
