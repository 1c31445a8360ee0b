#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "geom/geom.h"
#include "io/formats.h"
#include "io/procedural.h"
#include "io/sdk11.h"
#include "pipeline/pipeline.h"

namespace fs = std::filesystem;

namespace hairref {

namespace {
std::string inDir(const Scene& sc, const std::string& f) {
  fs::path p(f);
  if (p.is_absolute()) return p.string();
  return (fs::path(sc.assets.dir) / p).string();
}

Obstacle fromSpec(const ObstacleSpec& s) {
  Obstacle o;
  o.kind = s.kind == "cylinder" ? Obstacle::Kind::kCylinder : s.kind == "capsule" ? Obstacle::Kind::kCapsule : Obstacle::Kind::kSphere;
  o.name = s.name;
  o.labels = {s.name, "barycentricObstacle"};
  for (auto& l : s.labels) o.labels.insert(l);
  o.capsuleHalfLength = s.halfLength;
  o.toHair = Mat4::scale(s.radii.x, s.radii.y, s.radii.z) * Mat4::rotationX(s.rotationRad.x) * Mat4::rotationY(s.rotationRad.y) *
             Mat4::rotationZ(s.rotationRad.z) * Mat4::translation(s.centre.x, s.centre.y, s.centre.z);
  o.toObject = o.toHair.inverse();
  return o;
}

HeadAnimation scripted(const AnimationSpec& a) {
  HeadAnimation h;
  h.source = cat("scripted: rotation about y of ", a.amplitudeDeg, " deg and translation (", a.translation.x, ",",
                 a.translation.y, ",", a.translation.z, "), sinusoidal, period ", a.periodFrames, " frames");
  const int n = std::max(1, int(std::lround(a.periodFrames)));
  const double pi = 3.14159265358979323846;
  for (int f = 0; f < n; ++f) {
    double s = std::sin(2 * pi * f / a.periodFrames);
    h.frames.push_back(Mat4::rotationY(a.amplitudeDeg * pi / 180 * s) *
                       Mat4::translation(a.translation.x * s, a.translation.y * s, a.translation.z * s));
  }
  return h;
}
}  // namespace

LoadedAssets loadSceneAssets(const Scene& sc) {
  LoadedAssets la;
  HairAsset& a = la.hair;
  const AssetSpec& as = sc.assets;
  if (!as.dir.empty() && as.kind != "procedural" && !fs::is_directory(as.dir))
    fail(as.dir, "", cat("asset folder does not exist (scene ", sc.path, "); pass --assets DIR or set HAIRREF_ASSETS"));
  if (as.kind == "procedural") {
    a = makeProceduralAsset(as.procedural, sc.seed);
  } else if (as.kind == "sdk11") {
    Sdk11HairOptions opt;
    opt.flipZ = as.flipZ;
    opt.shortHair = as.shortHair;
    a.name = "sdk11";
    loadSdk11Hair(inDir(sc, as.hairFile), opt, &a);
    if (!as.collisionFile.empty()) loadSdk11Collisions(inDir(sc, as.collisionFile), &a);
  } else if (as.kind == "cyhair") {
    a.name = "cyhair";
    for (auto& f : as.files) loadCyHair(inDir(sc, f), &a);
  } else if (as.kind == "tfx") {
    a.name = "tfx";
    for (auto& f : as.files) loadTfx(inDir(sc, f), &a);
  }
  for (auto& m : as.meshes) {
    std::string path = inDir(sc, m);
    if (fs::path(path).extension() == ".obj") {
      a.meshes.push_back(loadObj(path));
    } else if (fs::path(path).extension() == ".sdkmesh") {
      for (auto& mm : loadSdkMesh(path)) a.meshes.push_back(std::move(mm));
    } else {
      fail(path, "", "unknown mesh format (expected .obj or .sdkmesh)");
    }
  }
  for (auto& o : sc.extraObstacles) a.obstacles.push_back(fromSpec(o));
  if (as.scale != 1.0) {
    const float s = float(as.scale);
    for (auto& p : a.positions) p.setXyz(p.xyz() * s);
    for (auto& m : a.meshes)
      for (auto& v : m.positions) v = v * s;
    a.notes.push_back(cat("assets scaled by ", as.scale, " (strands and meshes; scene obstacles are not scaled)"));
  }
  a.validate(sc.path);
  // Multi-strand triangulation: a file when given, otherwise Delaunay over root uv.
  if (!as.triangulation.empty()) {
    a.guideTriangles = loadTriangulation(inDir(sc, as.triangulation), a.strandCount());
    a.triangulationSource = "file " + inDir(sc, as.triangulation);
  } else if (!a.rootUv.empty()) {
    TriangulationResult t = delaunay2d(a.rootUv);
    // uv Delaunay can join roots far apart on the head (across a parting or the uv
    // boundary): drop triangles whose longest root-to-root edge exceeds 4x the median.
    auto rootOf = [&](uint32_t g) { return Vec3d(a.positions[a.strandOffsets[g]].xyz()); };
    std::vector<double> edges;
    for (auto& tri : t.triangles)
      for (int e = 0; e < 3; ++e) edges.push_back(length(rootOf(tri[size_t(e)]) - rootOf(tri[size_t((e + 1) % 3)])));
    std::vector<double> sorted = edges;
    std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
    const double limit = sorted.empty() ? 0.0 : 4.0 * sorted[sorted.size() / 2];
    size_t dropped = 0;
    for (size_t i = 0; i < t.triangles.size(); ++i) {
      double longest = std::max({edges[3 * i], edges[3 * i + 1], edges[3 * i + 2]});
      if (longest > limit) { ++dropped; continue; }
      a.guideTriangles.push_back(t.triangles[i]);
    }
    a.triangulationSource = cat("built by hairref: Delaunay over the roots' scalp uv (", a.guideTriangles.size(), " triangles; ",
                                dropped, " with a root edge over 4x the median dropped",
                                t.duplicatesSkipped ? cat(", ", t.duplicatesSkipped, " duplicate uv skipped") : "",
                                "); the asset has no triangulation file");
  } else {
    a.triangulationSource = "none: the asset has no root uv; give assets.triangulation for multi-strand interpolation";
  }
  if (as.replicate > 1) {
    // Copies after the triangulation, so that a triangulation file keeps matching the
    // asset as shipped; each copy's triangles index its own guides.
    const uint32_t S = a.strandCount(), V = a.vertexCount();
    const size_t T = a.guideTriangles.size(), U = a.rootUv.size(), P = a.sourcePositions.size();
    a.positions.reserve(size_t(V) * as.replicate);
    for (uint32_t c = 1; c < as.replicate; ++c) {
      const Vec3f d(as.replicateOffset * double(c));
      for (uint32_t i = 0; i < V; ++i) a.positions.push_back(Vec4f(a.positions[i].xyz() + d, a.positions[i].w));
      for (uint32_t k = 1; k <= S; ++k) a.strandOffsets.push_back(a.strandOffsets[k] + c * V);
      for (size_t u = 0; u < U; ++u) a.rootUv.push_back(a.rootUv[u]);
      for (size_t i = 0; i < P; ++i) a.sourcePositions.push_back(a.sourcePositions[i] + as.replicateOffset * double(c));
      for (size_t t = 0; t < T; ++t)
        a.guideTriangles.push_back({a.guideTriangles[t][0] + c * S, a.guideTriangles[t][1] + c * S, a.guideTriangles[t][2] + c * S});
    }
    a.notes.push_back(cat("strands replicated ", as.replicate, "x (", a.strandCount(), " guides, ", a.vertexCount(), " vertices), copy c moved by c x (",
                          as.replicateOffset.x, ", ", as.replicateOffset.y, ", ", as.replicateOffset.z, ")"));
    a.validate(sc.path);
  }
  if (sc.animation.kind == "recorded") la.animation = loadRecordedTransforms(inDir(sc, sc.animation.file), sc.animation.accumulate);
  if (sc.animation.kind == "scripted") la.animation = scripted(sc.animation);
  auto loadMap = [&](const std::string& f) {
    std::string path = inDir(sc, f);
    if (!fs::exists(path)) fail(path, "", "map not found (the scene names it relative to the asset folder)");
    if (fs::path(path).extension() == ".raw") {
      auto bytes = fs::file_size(path);
      int side = int(std::lround(std::sqrt(double(bytes))));
      if (uintmax_t(side) * uintmax_t(side) != bytes) fail(path, "", cat("a .raw map must be square 8-bit; ", bytes, " bytes is not"));
      return loadRaw8(path, side, side);
    }
    return loadDds(path);
  };
  if (sc.sim.profile == SimProfile::kSdk11) {
    const Sdk11GeometrySpec& g = sc.sdk11Geometry;
    if (a.rootUv.size() != a.strandCount()) fail(sc.path, "sim.profile", "the sdk11 geometry needs each guide's root scalp uv");
    if (sc.assets.kind != "sdk11" && !g.filesNamed) {
      auto white = [](int channels, const char* what) {
        Image8 m;
        m.source = what;
        m.width = m.height = 256;
        m.channels = channels;
        m.texels.assign(size_t(256) * 256 * size_t(channels), 255);
        return m;
      };
      la.sdk11Maps = LoadedAssets::Sdk11Maps{white(1, "white clump count map"), white(1, "white wisp count map"),
                                             white(4, "white clump width map"), white(4, "white wisp width map")};
      a.notes.push_back("sdk11 geometry: no count or width maps (not the SDK's asset): white maps, 80 S strands per guide, "
                        "45 M per wisp, width 1");
    } else {
      la.sdk11Maps = LoadedAssets::Sdk11Maps{loadMap(g.clumpCounts), loadMap(g.wispCounts), loadDds(inDir(sc, g.thicknessClump)),
                                             loadDds(inDir(sc, g.thicknessBarycentric))};
      const char* base[3] = {"hairbase.dds", "hairbaseBrown.dds", "hairbaseRed.dds"};
      la.sdk11Maps->hairTexture = loadDds(inDir(sc, base[sc.sdk11Render.preset]));
      la.sdk11Maps->specularNoise = loadDds(inDir(sc, "textures/specNoise.dds"));
      for (int i = 0; i < 4; ++i) la.sdk11Maps->hairSpecMaps[size_t(i)] = loadDdsLevels(inDir(sc, cat("textures/HairSpecMap0", i + 1, ".DDS")));
      la.sdk11Maps->scalp = loadSdkMesh(inDir(sc, "scalp_mesh.sdkmesh")).front();
      a.notes.push_back(cat("sdk11 geometry: strand counts from ", g.clumpCounts, " x 80 per guide and ", g.wispCounts,
                            " x 45 per wisp (read as binary: the SDK's text-mode fread of DensityMapBarycentric.raw stops "
                            "at its Ctrl-Z byte, docs/sdk11.md), widths from ", g.thicknessClump, " and ", g.thicknessBarycentric));
    }
  }
  if (!sc.densityMap.empty()) la.densityMap = loadMap(sc.densityMap);
  if (!sc.thicknessMap.empty()) la.thicknessMap = loadMap(sc.thicknessMap);
  if (!sc.lodDensityMap.empty()) la.lodDensityMap = loadMap(sc.lodDensityMap);
  if (!sc.hairTexture.empty()) la.hairTexture = loadMap(sc.hairTexture);
  if (!sc.lodThicknessMap.empty()) la.lodThicknessMap = loadMap(sc.lodThicknessMap);
  if (!sc.stiffnessMap.empty()) {
    Image8 map = loadDds(inDir(sc, sc.stiffnessMap));
    if (a.rootUv.empty()) fail(sc.path, "sim.stiffness_map", "the asset has no root uv to sample the stiffness map at");
    for (auto& uv : a.rootUv) la.rootStiffness.push_back(map.sample(uv.x, uv.y, 0));
    a.notes.push_back(cat("stiffness: channel R of ", inDir(sc, sc.stiffnessMap), " at each root uv"));
    la.stiffnessMap = std::move(map);
  }
  return la;
}

}  // namespace hairref
