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
#include "io/procedural.h"
#include "render/render.h"
#include "sim/sim.h"

namespace hairref {

struct AssetSpec {
  std::string kind = "procedural";  // procedural | sdk11 | cyhair | tfx
  std::string dir;                  // resolved folder (from dir, --assets, HAIRREF_ASSETS or the default)
  std::string dirKey;               // as written in the scene
  std::vector<std::string> files;   // cyhair / tfx strand files, relative to dir
  std::vector<std::string> meshes;  // render meshes (.obj / .sdkmesh), relative to dir
  std::string triangulation;        // optional multi-strand triangulation file
  double scale = 1.0;               // uniform scale applied to strands and meshes on load
  ProceduralParams procedural;
  // sdk11
  std::string hairFile = "hair_vertices.txt";
  std::string collisionFile = "collision_objects.txt";
  bool flipZ = true;
  bool shortHair = false;
};

struct ObstacleSpec {
  std::string kind = "sphere";  // sphere | cylinder
  std::string name;
  Vec3d centre{0, 0, 0};
  Vec3d radii{1, 1, 1};  // semi-axes (cylinder: radius x, height y, radius z)
};

struct AnimationSpec {
  std::string kind = "none";  // none | recorded
  std::string file;           // relative to the asset folder
};

struct WindParams {
  int grid = 32;                 // cells per side of the coarse velocity grid
  Vec3d velocity{0.0, 0.0, 0.0}; // uniform source velocity (hair units per time unit)
  double strength = 1.0;         // force = velocity x strength (SDK 11 scales by 5(1-k)+5)
  std::string str() const;
};

struct DumpSpec {
  bool all = true;
  std::vector<std::string> names;  // buffer names when not all
};

struct Scene {
  std::string path;
  std::string text;   // the file's bytes (hashed into manifests)
  std::string name;
  uint32_t frames = 1;
  uint64_t seed = 1;
  std::string precision = "float";  // float | double (rule N1)

  AssetSpec assets;
  std::vector<ObstacleSpec> extraObstacles;
  AnimationSpec animation;

  // Effects: absent = not constructed.
  bool gravity = true;
  bool collisions = true;
  std::optional<WindParams> wind;

  IntegrateParams integrate;   // gravity zeroed when the effect is off
  DistanceParams distance;
  TessellateParams tessellate;
  InterpolateParams interpolate;
  RenderParams render;
  bool cameraAuto = false;     // frame the hair's bounds
  DumpSpec dump;
};

struct SceneOverrides {
  std::string assetsDir;  // --assets
  std::optional<uint32_t> frames;
};

// Parses and validates a scene. assetsDir resolution order: --assets, HAIRREF_ASSETS,
// the scene's assets.dir (relative to the scene file), then the scene's default.
Scene loadScene(const std::string& path, const SceneOverrides& ov = {});
Scene parseScene(const std::string& path, const std::string& text, const SceneOverrides& ov = {});

}  // namespace hairref
