#include "pipeline/pipeline.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <cctype>
#include <cstring>
#include <map>
#include <tuple>
#include <type_traits>
#include <utility>

#include "core/error.h"
#include "core/parallel.h"
#include "core/sha256.h"
#include "geom/geom.h"
#include "geom/interpolate.h"
#include "pipeline/sdk11_geometry.h"
#include "io/exr.h"
#include "io/image_io.h"
#include "io/npy.h"
#include "io/vdb.h"

namespace fs = std::filesystem;

namespace hairref {

namespace {

template <class Real> constexpr Format kF4 = Format::R32G32B32A32_FLOAT;
template <> constexpr Format kF4<double> = Format::X_R64G64B64A64_FLOAT;
template <class Real> constexpr Format kF3 = Format::R32G32B32_FLOAT;
template <> constexpr Format kF3<double> = Format::X_R64G64B64_FLOAT;
template <class Real> constexpr Format kF1 = Format::R32_FLOAT;
template <> constexpr Format kF1<double> = Format::X_R64_FLOAT;

template <class T>
Buffer buf(const std::string& name, const std::string& stage, Format f, const std::vector<T>& v, const std::string& note,
           const std::string& indexedBy = "") {
  Buffer b = makeRawBuffer(name, stage, Layout::single("value", f), v);
  b.note = note;
  b.indexedBy = indexedBy;
  return b;
}

template <class T> uint64_t vbytes(const std::vector<T>& v) { return v.size() * sizeof(T); }

// The float32 view of a Real buffer: itself in float runs, a reused converted copy in
// double runs (rendering consumes float32, as the GPU's geometry stage does).
template <class Real>
const std::vector<Vec4f>& asFloat(const std::vector<Vec4<Real>>& v, std::vector<Vec4f>* scratch) {
  if constexpr (std::is_same_v<Real, float>) {
    return v;
  } else {
    scratch->resize(v.size());
    for (size_t i = 0; i < v.size(); ++i) (*scratch)[i] = Vec4f(v[i]);
    return *scratch;
  }
}

template <class Real>
std::vector<Vec3f> asFloat3(const std::vector<Vec3<Real>>& v) {
  std::vector<Vec3f> r(v.size());
  for (size_t i = 0; i < v.size(); ++i) r[i] = Vec3f(v[i]);
  return r;
}

// "g_HairVertexPositions.iter<k>.<batch>": a snapshot after one batch of iteration k.
bool isIterationSnapshot(const std::string& n, const Scene& sc) {
  const std::string pre = "g_HairVertexPositions.iter";
  if (n.rfind(pre, 0) != 0) return false;
  size_t dot = n.find('.', pre.size());
  if (dot == std::string::npos || dot == pre.size()) return false;
  for (size_t i = pre.size(); i < dot; ++i)
    if (!std::isdigit(static_cast<unsigned char>(n[i]))) return false;
  int it = std::stoi(n.substr(pre.size(), dot - pre.size()));
  std::string batch = n.substr(dot + 1);
  bool evenOdd = sc.sim.distance.order == DistanceOrder::kEvenOdd;
  bool ok = (evenOdd && (batch == "even" || batch == "odd")) || (!evenOdd && batch == "distance") ||
            (batch == "shape" && sc.sim.shape.method != ShapeMethod::kNone) || (batch == "collide" && sc.sim.collisions);
  return ok && (sc.sim.distance.tolerance > 0 || it < sc.sim.distance.iterations);
}

}  // namespace

// The engine is the precision-specific body (rule N1: one code path, Real = float or double).
struct Engine {
  virtual ~Engine() = default;
  virtual FrameOutput runFrame(uint32_t frame, const std::set<std::string>& want, bool simOnly) = 0;
  virtual uint64_t heldBytes(const std::string& stage) const = 0;
  virtual std::vector<DenseGridView> grids() const = 0;
  virtual void seed(const Buffer& pos, const Buffer& prev) = 0;
  virtual bool seedWind(const Buffer& velocity, const Buffer& pressure) = 0;  // false: no sdk11 wind
  virtual bool seedFrames(const Buffer& frames) = 0;                           // false: not the sdk11 profile
  virtual void setSdk11Passes(sdk11::Simulation::Dispatch d, sdk11::Fluid::Passes fluid) = 0;
};

struct Pipeline::Impl {
  Scene scene;
  HairAsset asset;
  std::optional<HeadAnimation> animation;
  std::optional<Image8> densityMap, thicknessMap, lodDensityMap, lodThicknessMap, hairTexture, stiffnessMap;
  std::optional<LoadedAssets::Sdk11Maps> sdk11Maps;
  std::unique_ptr<Sdk11Geometry> sdkGeom;  // the sdk11 profile's geometry passes (built once, at load)
  std::shared_ptr<Sdk11Backend> backend;   // where the sdk11 passes run (null: the CPU)
  InterpolateParams interpParams;  // the scene's, with maps and eye bound
  AttributeTables tables;
  std::vector<StageInfo> stages;
  std::vector<BufferInfo> catalog;
  std::set<std::string> want;
  std::vector<StageTime> times;
  std::unique_ptr<Engine> engine;

  double& timeOf(const std::string& stage) {
    for (auto& t : times)
      if (t.stage == stage) { ++t.calls; return t.seconds; }
    times.push_back({stage, 0, 1});
    return times.back().seconds;
  }
};

namespace {

// The SDK 11 simulation's resources under the shader's names and layouts (docs/sdk11.md).
template <class Want>
void dumpSdk11(const sdk11::Simulation& sdk, const Want& dump, FrameOutput* out) {
  const sdk11::SimulateBuffers& b = sdk.buffers();
  const std::string st = "sim.update_particles", ix = "g_StrandOffsets";
  auto add = [&](Buffer bf) { out->buffers.push_back(std::move(bf)); };
  const Format f4 = Format::R32G32B32A32_FLOAT;
  // The wind first: stepFluidSimulation runs before the dispatch.
  if (const sdk11::Fluid* f = sdk.fluid()) {
    const int n = f->params().size;
    const std::string grid = cat(n, "^3, x fastest, texture rows = y", f->params().halfFloatStorage ? ", values of R16 half floats" : "");
    if (dump("RENDER_TARGET_OBSTACLES")) add(buf("RENDER_TARGET_OBSTACLES", "sim.wind", Format::R32_FLOAT, f->obstacles(), "1 fluid, 128/255 boundary, 0 interior (R8_UNORM), " + grid));
    if (dump("RENDER_TARGET_PRESSURE")) add(buf("RENDER_TARGET_PRESSURE", "sim.wind", Format::R32_FLOAT, f->pressure(), "pressure after the Jacobi sweeps (warm-started), " + grid));
    if (dump("g_FluidVelocityTexture")) add(buf("g_FluidVelocityTexture", "sim.wind", f4, f->velocity().texels, "t4: RENDER_TARGET_VELOCITY0 after the projection, cells per time step, " + grid));
  }
  if (dump("particlePositions")) add(buf("particlePositions", st, f4, b.particlePositions, "u0: guide vertices, hair space; w < 0 pinned", ix));
  if (dump("previousParticlePositions")) add(buf("previousParticlePositions", st, f4, b.previousParticlePositions, "u1: the positions at the step's start", ix));
  if (dump("g_coordinateFrames")) add(buf("g_coordinateFrames", st, f4, b.g_coordinateFrames, "u2: 3 float4 per vertex (x, y, z axes), zero at tips"));
  if (dump("g_SimulationStrandOffsets")) add(buf("g_SimulationStrandOffsets", st, Format::R32_SINT, b.g_SimulationStrandOffsets, "t0: end of each strand"));
  if (dump("particleDistanceConstraintLengths")) add(buf("particleDistanceConstraintLengths", st, Format::R32_FLOAT, b.particleDistanceConstraintLengths, "t1: |P[i] - P[i+1]| at rest (across strand ends, as the SDK builds it)", ix));
  if (dump("g_stiffness")) add(buf("g_stiffness", st, Format::R32_FLOAT, b.g_stiffness, "t2: per-vertex stiffness (CreateForceVB)", ix));
  if (dump("g_OriginalMasterStrand")) add(buf("g_OriginalMasterStrand", st, f4, b.g_OriginalMasterStrand, "t3: rest pose, hair space", ix));
  if (dump("particleAngularLengthAndStiffness")) add(buf("particleAngularLengthAndStiffness", st, Format::R32G32_FLOAT, b.particleAngularLengthAndStiffness, "t5: (|P[i] - P[i+2]| at rest, spring stiffness)", ix));
}

// The sdk11 geometry's resources under the SDK's names (docs/sdk11.md).
template <class Want>
void dumpSdk11Geometry(const Sdk11Geometry& g, const sdk11::StrandVariables& sv, const Want& dump, FrameOutput* out) {
  auto add = [&](Buffer bf) { out->buffers.push_back(std::move(bf)); };
  const Format f4 = Format::R32G32B32A32_FLOAT, f2 = Format::R32G32_FLOAT, f1 = Format::R32_FLOAT;
  const std::string ts = "geom.tessellate", is = "geom.interpolate";
  const sdk11::TessellatedBuffers& t = g.tess;
  if (dump("g_tessellatedMasterStrandRootIndex")) add(buf("g_tessellatedMasterStrandRootIndex", ts, Format::R32_SINT, g.tessInput.g_tessellatedMasterStrandRootIndex, "t17: end (one past the last) of each guide's tessellated vertices"));
  if (dump("g_TessellatedMasterStrand")) add(buf("g_TessellatedMasterStrand", ts, f4, t.g_TessellatedMasterStrand, "t9: B-spline positions; w the blend of the pin flags from C0.w"));
  if (dump("g_TessellatedTangents")) add(buf("g_TessellatedTangents", ts, f4, t.g_TessellatedTangents, "t22: derivative per control segment (not unit), w 0"));
  if (dump("g_tessellatedCoordinateFrames")) add(buf("g_tessellatedCoordinateFrames", ts, f4, t.g_tessellatedCoordinateFrames, "t19: 3 float4 per vertex (x chord, y, z from the simulated frames)"));
  if (dump("g_TessellatedLengthsToRoots")) add(buf("g_TessellatedLengthsToRoots", ts, f1, t.g_TessellatedLengthsToRoots, "t20: B-spline of the rest fractions to the root"));
  if (dump("Texture_Voxelized_Obstacles")) add(buf("Texture_Voxelized_Obstacles", is, f1, g.obstacles.texels, "32 slices of 32 x 32 (R16F values): 20.796875 inside a barycentric obstacle, 0 outside; [slice][row][column]"));
  if (dump("g_CollisionsTexture")) add(buf("g_CollisionsTexture", is, f1, g.collisions.texels, "200 per wisp: first colliding vertex of each group of 10 M strands (1000 none); [wisp][column]"));
  const sdk11::InterpolatedHair& h = g.hair;
  const std::string sx = "g_InterpolatedStrandOffsets";
  if (dump(sx)) add(buf(sx, is, Format::R32_UINT, h.offsets, "first vertex of each drawn strand (M draws, then S), plus the total"));
  const bool pw = dump("g_InterpolatedPositionAndWidth"), ia = dump("g_InterpolatedIdAlphaTex"), tg = dump("g_InterpolatedTangent");
  if (pw || ia || tg) {
    std::vector<Vec4f> a(h.vertices.size()), b(h.vertices.size()), c(h.vertices.size());
    for (size_t i = 0; i < h.vertices.size(); ++i) {
      const sdk11::InterpolatedVertex& v = h.vertices[i];
      float id;
      std::memcpy(&id, &v.ID, sizeof id);
      a[i] = Vec4f(v.Position, v.width);
      b[i] = Vec4f(id, 1.0f, v.tex, v.scalpTexcoords.x);
      c[i] = Vec4f(v.Tangent, v.scalpTexcoords.y);
    }
    if (pw) add(buf("g_InterpolatedPositionAndWidth", is, f4, a, "domain-shader output: position, width (before InterpolateGS's g_StrandSizes x 0.95)", sx));
    if (ia) add(buf("g_InterpolatedIdAlphaTex", is, f4, b, "(asfloat(ID), 1, tex, scalp u)", sx));
    if (tg) add(buf("g_InterpolatedTangent", is, f4, c, "(unit tangent, scalp v)", sx));
  }
  if (dump("g_SStrandsPerMasterStrandCumulative")) add(buf("g_SStrandsPerMasterStrandCumulative", is, Format::R32_SINT, g.interpInput.g_SStrandsPerMasterStrandCumulative, "S strands per guide, inclusive running sum"));
  if (dump("g_MStrandsPerWispCumulative")) add(buf("g_MStrandsPerWispCumulative", is, Format::R32_SINT, g.interpInput.g_MStrandsPerWispCumulative, "M strands per wisp, inclusive running sum"));
  if (dump("g_StrandCircularCoordinates")) add(buf("g_StrandCircularCoordinates", is, f2, sv.g_StrandCircularCoordinates, "clump offsets (ID & 1023)"));
  if (dump("g_StrandCoordinates")) add(buf("g_StrandCoordinates", is, f2, sv.g_StrandCoordinates, "barycentric coordinates (ID & 1023)"));
  if (dump("g_strandDeviations")) add(buf("g_strandDeviations", is, f2, sv.g_strandDeviations, cat("deviations, ", sv.lengthMax, " per entry (ID & 1023)")));
  if (dump("g_curlDeviations")) add(buf("g_curlDeviations", is, f2, sv.g_curlDeviations, cat("curls, ", sv.lengthMax, " per guide")));
  if (dump("g_StrandLengths")) add(buf("g_StrandLengths", is, f1, sv.g_StrandLengths, "thinning lengths (ID & 1023)"));
  if (dump("g_StrandSizes")) add(buf("g_StrandSizes", is, f1, sv.g_StrandSizes, "ribbon width factors (ID & 1023)"));
  if (dump("g_TangentJitter")) add(buf("g_TangentJitter", is, f2, sv.g_TangentJitter, "highlight shifts (ID & 1023)"));
}

template <class Real>
struct EngineT : Engine {
  Pipeline::Impl& P;
  const std::vector<uint32_t>& off;
  Simulator<Real> sim;
  // Latest outputs (kept so their size is accounted for and the storage is reused).
  TessellatedGuides<Real> tess;
  InterpolatedStrands<Real> interp;
  Ribbons ribbons;
  std::vector<Vec4f> scratchPos, scratchTan, scratchAttr;
  Sdk11Geometry* sdkGeom;                  // the pipeline's, when the profile is sdk11
  TriMesh sdkFace;                         // the render meshes as one (the SDK draws Face.sdkmesh)

  EngineT(Pipeline::Impl& impl, const std::vector<float>& rootStiffness)
      : P(impl), off(impl.asset.strandOffsets),
        sim(impl.scene.sim, impl.asset, rootStiffness, impl.stiffnessMap ? &*impl.stiffnessMap : nullptr,
            impl.animation ? &*impl.animation : nullptr),
        sdkGeom(impl.sdkGeom.get()) {
    if (sdkGeom) {
      for (const TriMesh& m : impl.asset.meshes) {
        const uint32_t base = uint32_t(sdkFace.positions.size());
        sdkFace.positions.insert(sdkFace.positions.end(), m.positions.begin(), m.positions.end());
        if (m.normals.size() == m.positions.size()) sdkFace.normals.insert(sdkFace.normals.end(), m.normals.begin(), m.normals.end());
        else sdkFace.normals.resize(sdkFace.positions.size(), Vec3f(0, 0, 1));
        for (auto t : m.triangles) sdkFace.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
      }
    }
  }

  uint64_t heldBytes(const std::string& stage) const override {
    std::map<std::string, uint64_t> b;
    for (const char* st : {"sim.integrate", "sim.constraints", "sim.density", "sim.wind"}) b[st] = sim.heldBytes(st);
    b["geom.tessellate"] = vbytes(tess.pos) + vbytes(tess.tangent) + vbytes(tess.frameY) + vbytes(tess.frameZ) +
                           vbytes(tess.lengthToRoot) + vbytes(tess.offsets);
    b["geom.interpolate"] = vbytes(interp.pos) + vbytes(interp.tangent) + vbytes(interp.attr) + vbytes(interp.offsets) +
                            vbytes(interp.info) + vbytes(interp.weights) + vbytes(interp.firstCollision);
    b["render.ribbons"] = vbytes(ribbons.vertices) + vbytes(ribbons.triangles) + vbytes(ribbons.segmentVertex);
    if (!stage.empty()) return b.count(stage) ? b[stage] : 0;
    uint64_t s = 0;
    for (auto& [k, v] : b) s += v;
    return s;
  }

  FrameOutput runFrame(uint32_t frame, const std::set<std::string>& want, bool simOnly) override {
    FrameOutput out;
    out.frame = frame;
    auto dump = [&](const std::string& name) { return want.count(name) > 0; };
    const Scene& sc = P.scene;

    // ---- simulation (sub-stage snapshots through the observer when asked)
    const Mat4 head = P.animation ? P.animation->at(frame) : Mat4::identity();
    bool snapshots = false;
    for (auto& w : want) snapshots |= w.rfind("g_HairVertexPositions.", 0) == 0;
    SimObserver<Real> observe;
    if (snapshots)
      observe = [&](const std::string& tag, const SimState<Real>& s) {
        std::string name = "g_HairVertexPositions." + (tag == "integrate" ? std::string("after_integrate") : tag);
        if (dump(name)) out.buffers.push_back(buf(name, "sim", kF4<Real>, s.pos, "positions after sub-stage " + tag, "g_StrandOffsets"));
      };
    StageTimer timer = [&](const char* st, double sec) { P.timeOf(st) += sec; };
    out.sim = sim.step(head, frame, snapshots ? &observe : nullptr, &timer);
    const SimState<Real>& state = std::as_const(sim).state();  // read-only: keeps the head stage skippable
    const std::string ix = "g_StrandOffsets";
    if (dump(ix)) out.buffers.push_back(buf(ix, "sim", Format::R32_UINT, off, "first vertex of each guide, plus the total"));
    if constexpr (std::is_same_v<Real, float>)
      if (const sdk11::Simulation* sdk = sim.sdk11()) {
        dumpSdk11(*sdk, dump, &out);
        out.wind = WindDiagnostics{};
        if (sdk->fluid()) {
          const sdk11::FluidStepInfo& fi = sdk->lastFluidStep();
          out.wind.pressureIterations = 2 * int(std::ceil(sdk->fluid()->params().jacobiIterations / 2.0));
          out.wind.maxDivergence = fi.maxDivergenceAfter;
          out.wind.solidCells = fi.boundaryCells + fi.interiorCells;
        }
        if (simOnly) return out;
      }
    if (!sim.sdk11()) {
    if (dump("g_HairVertexPositions"))
      out.buffers.push_back(buf("g_HairVertexPositions", "sim", kF4<Real>, state.pos, "simulated guide vertices, hair space; w = pin flag (-1 pinned, 0, +1 tip)", ix));
    if (dump("g_HairVertexPositionsPrev"))
      out.buffers.push_back(buf("g_HairVertexPositionsPrev", "sim", kF4<Real>, state.prev, "previous positions (Verlet)", ix));
    if (dump("g_HairRestLengths"))
      out.buffers.push_back(buf("g_HairRestLengths", "sim", kF1<Real>, sim.rest(), "rest length of the segment (i, i+1); 0 at tips", ix));
    if (dump("g_HairStiffness"))
      out.buffers.push_back(buf("g_HairStiffness", "sim", kF1<Real>, sim.stiffness(), "per-vertex stiffness k in [0, 1]", ix));
    if (dump("g_HairSpringRestLengths"))
      out.buffers.push_back(buf("g_HairSpringRestLengths", "sim", kF1<Real>, sim.shapeRest().springRest, "rest length of the i -> i+2 spring", ix));
    if (dump("g_HairVertexFrames"))
      out.buffers.push_back(buf("g_HairVertexFrames", "sim", kF4<Real>, sim.frames(), "3 per vertex: x, y, z axes (SDK 11 frames)", ""));
    if (const DensityFieldT<Real>* dn = sim.density()) {
      const char* units = sc.sim.density->worldUnits ? "vertices per unit volume, " : "vertices per cell, ";
      if (dump("g_HairDensity")) out.buffers.push_back(buf("g_HairDensity", "sim.density", kF1<Real>, dn->density, cat(units, dn->frame.n, "^3, x fastest")));
      if (dump("g_HairDensityGradient")) out.buffers.push_back(buf("g_HairDensityGradient", "sim.density", kF3<Real>, dn->gradient, "density gradient per hair unit"));
      if (dump("g_InterHairForce")) out.buffers.push_back(buf("g_InterHairForce", "sim.density", kF3<Real>, sim.interHairAccel(), "inter-hair acceleration per vertex", ix));
    }
    if (const WindFluidT<Real>* w = sim.wind()) {
      if (dump("g_WindVelocity")) out.buffers.push_back(buf("g_WindVelocity", "sim.wind", kF3<Real>, w->velocity(), cat("cells per time unit at cell centres, ", w->frame().n, "^3, x fastest")));
      if (dump("g_WindPressure")) out.buffers.push_back(buf("g_WindPressure", "sim.wind", kF1<Real>, w->pressure(), "pressure after the solve"));
      if (dump("g_WindForce")) out.buffers.push_back(buf("g_WindForce", "sim.wind", kF3<Real>, sim.windAccel(), "wind acceleration per vertex (before the per-vertex wind rule)", ix));
    }
    out.wind = sim.wind() ? sim.windDiagnostics() : WindDiagnostics{};
    if (simOnly) return out;
    }

    if (sdkGeom) {
      // ---- geom.tessellate, geom.interpolate: the SDK's passes (pipeline/sdk11_geometry.h)
      Stopwatch sw;
      sdkGeom->frame(*sim.sdk11(), Vec3d(sc.sdk11Render.eye));
      P.timeOf("geom.interpolate") += sw.seconds();
      dumpSdk11Geometry(*sdkGeom, sim.sdk11()->strandVariables(), dump, &out);
      out.interp.multiStrands = sdkGeom->hair.mStrands;
      out.interp.clumpStrands = sdkGeom->hair.sStrands;
      out.interp.lodFactor = sdkGeom->constants.g_fNumHairsLOD;
      // ---- render.sdk11: the SDK's frame (render/sdk11_render.h)
      Stopwatch rw;
      const sdk11::Simulation& sdk = *sim.sdk11();
      const sdk11::Sdk11Scene scn = sdkGeom->frameScene(sdk, P.asset, sdkFace.triangles.empty() ? nullptr : &sdkFace);
      const sdk11::Sdk11Frame f = sdk11::renderSdk11Frame(sc.sdk11Render, scn);
      ImageF& im = out.image;
      im.width = f.width;
      im.height = f.height;
      im.rgb.resize(size_t(3) * f.pixels.size());
      for (size_t i = 0; i < f.pixels.size(); ++i)
        for (int ch = 0; ch < 3; ++ch) im.rgb[3 * i + size_t(ch)] = srgb8ToLinear(f.pixels[i][size_t(ch)]);  // the back buffer's bytes, as displayed
      im.coverage = f.hairCoverage;
      if (dump("g_ShadowMap")) out.buffers.push_back(buf("g_ShadowMap", "render.sdk11", Format::R32_FLOAT, f.shadowMap, cat("light-view z, ", sc.sdk11Render.shadowMapSize, "^2 (FLT_MAX: empty)")));
      if (dump("g_HairVertexShadow")) out.buffers.push_back(buf("g_HairVertexShadow", "render.sdk11", Format::R32_FLOAT, f.hairShadow, "ShadowPCF per drawn hair vertex (the DS's shadow)", "g_InterpolatedStrandOffsets"));
      P.timeOf("render.sdk11") += rw.seconds();
      return out;
    }
    // ---- geom.tessellate
    {
      Stopwatch sw;
      tessellate(sc.tessellate, state.pos, off, &tess, &out.tess);
      P.timeOf("geom.tessellate") += sw.seconds();
      const std::string st = "geom.tessellate", tx = "g_TessellatedStrandOffsets";
      if (dump(tx)) out.buffers.push_back(buf(tx, st, Format::R32_UINT, tess.offsets, "first tessellated vertex of each guide"));
      if (dump("g_TessellatedMasterStrand")) out.buffers.push_back(buf("g_TessellatedMasterStrand", st, kF4<Real>, tess.pos, "xyz, w = L (0 root .. 1 tip)", tx));
      if (dump("g_TessellatedTangents")) out.buffers.push_back(buf("g_TessellatedTangents", st, kF4<Real>, tess.tangent, "unit tangent (analytic derivative)", tx));
      if (dump("g_TessellatedCoordFrameY")) out.buffers.push_back(buf("g_TessellatedCoordFrameY", st, kF4<Real>, tess.frameY, "frame y axis (rotation minimizing)", tx));
      if (dump("g_TessellatedCoordFrameZ")) out.buffers.push_back(buf("g_TessellatedCoordFrameZ", st, kF4<Real>, tess.frameZ, "frame z axis = tangent x y", tx));
      if (dump("g_TessellatedLengthsToRoots")) out.buffers.push_back(buf("g_TessellatedLengthsToRoots", st, kF1<Real>, tess.lengthToRoot, "running chord length from the root", tx));
    }
    // ---- geom.interpolate
    {
      Stopwatch sw;
      const std::vector<Obstacle>& obs = sim.obstacles();
      if (sim.sdf()) {
        P.interpParams.sdf = sim.sdf();
        P.interpParams.hairToSdf = head.inverse();
      }
      interpolate(P.interpParams, P.tables, tess, P.asset.rootUv, P.asset.guideTriangles, obs, &interp, &out.interp);
      P.timeOf("geom.interpolate") += sw.seconds();
      const std::string st = "geom.interpolate", sx = "g_InterpolatedStrandOffsets";
      if (dump(sx)) out.buffers.push_back(buf(sx, st, Format::R32_UINT, interp.offsets, "first vertex of each interpolated strand"));
      if (dump("g_InterpolatedPositionAndWidth")) out.buffers.push_back(buf("g_InterpolatedPositionAndWidth", st, kF4<Real>, interp.pos, "xyz, w = width", sx));
      if (dump("g_InterpolatedTangent")) out.buffers.push_back(buf("g_InterpolatedTangent", st, kF4<Real>, interp.tangent, "unit tangent", sx));
      if (dump("g_InterpolatedIdAlphaTex")) out.buffers.push_back(buf("g_InterpolatedIdAlphaTex", st, kF4<Real>, interp.attr, "(strand id, alpha, L, guide index)", sx));
      if (dump("g_InterpolatedStrandInfo")) out.buffers.push_back(buf("g_InterpolatedStrandInfo", st, Format::R32G32B32A32_FLOAT, interp.info, "per strand: (kind 0 clump / 1 multi, guide0, guide1, guide2)"));
      if (dump("g_InterpolatedStrandWeights")) out.buffers.push_back(buf("g_InterpolatedStrandWeights", st, Format::R32G32B32A32_FLOAT, interp.weights, "per strand: (w0, w1, w2, width scale)"));
      if (dump("g_FirstCollidingVertex")) out.buffers.push_back(buf("g_FirstCollidingVertex", st, Format::R32_UINT, interp.firstCollision, "per strand: first vertex inside an interpolation obstacle (0xFFFFFFFF none)"));
      const AttributeTables& T = P.tables;
      if (dump("g_AttrClumpOffsets")) out.buffers.push_back(buf("g_AttrClumpOffsets", st, Format::R32G32_FLOAT, T.clumpOffset, "table: clump offsets (cx, cy)"));
      if (dump("g_AttrBarycentric")) out.buffers.push_back(buf("g_AttrBarycentric", st, Format::R32G32_FLOAT, T.barycentric, "table: barycentric (u, v)"));
      if (dump("g_AttrWidthScale")) out.buffers.push_back(buf("g_AttrWidthScale", st, Format::R32_FLOAT, T.widthScale, "table: width scale"));
      if (dump("g_AttrDeviationSigma")) out.buffers.push_back(buf("g_AttrDeviationSigma", st, Format::R32_FLOAT, T.deviationSigma, "table: deviation sigma (0 none)"));
      if (dump("g_AttrDeviationPoints")) out.buffers.push_back(buf("g_AttrDeviationPoints", st, Format::R32G32_FLOAT, T.deviationPoints, "table: 7 B-spline control points per entry"));
      if (dump("g_AttrCurlPhase")) out.buffers.push_back(buf("g_AttrCurlPhase", st, Format::R32_FLOAT, T.curlPhase, "table: curl phase (radians)"));
    }
    // ---- render.ribbons (float32, as the GPU's geometry stage)
    const std::vector<Vec4f>& ipos = asFloat(interp.pos, &scratchPos);
    const std::vector<Vec4f>& itan = asFloat(interp.tangent, &scratchTan);
    const std::vector<Vec4f>& iattr = asFloat(interp.attr, &scratchAttr);
    {
      Stopwatch sw;
      expandRibbons(ipos, itan, interp.offsets, sc.render.camera.eye, &ribbons);
      out.ribbonDegenerate = ribbons.degenerate;
      P.timeOf("render.ribbons") += sw.seconds();
      if (dump("g_RibbonVertices"))
        out.buffers.push_back(buf("g_RibbonVertices", "render.ribbons", Format::R32G32B32A32_FLOAT, ribbons.vertices,
                                  "2 per strand vertex: P - w/2 side, P + w/2 side", ""));
    }
    // ---- render.trace
    {
      Stopwatch sw;
      std::vector<TriMesh> meshes = P.asset.meshes;
      if (P.animation)  // render meshes move rigidly with the head, like the implicits
        for (auto& m : meshes)
          for (auto& v : m.positions) v = head.transformPoint(v);
      if (sc.render.drawObstacles)
        for (auto& o : sim.obstacles()) meshes.push_back(obstacleMesh(o));
      RenderParams rp = sc.render;
      rp.shading.hairTexture = P.hairTexture ? &*P.hairTexture : nullptr;
      rp.shading.rootUv = &P.asset.rootUv;
      out.image = renderFrame(rp, ribbons, itan, iattr, meshes, &out.render, &ipos, &interp.offsets);
      if (dump("g_ShadowMap") && !out.image.shadowMapDepth.empty())
        out.buffers.push_back(buf("g_ShadowMap", "render.trace", Format::R32_FLOAT, out.image.shadowMapDepth,
                                  cat("light-space depth of the nearest occluder, ", out.image.shadowMapSize, "^2 (inf: none)")));
      if (dump("g_OpacityMaps.counts") && !out.image.opacityCounts.empty())
        out.buffers.push_back(buf("g_OpacityMaps.counts", "render.trace", Format::R32_FLOAT, out.image.opacityCounts,
                                  cat("strand crossings before each of ", out.image.opacityLevels + 1, " boundaries per texel")));
      P.timeOf("render.trace") += sw.seconds();
    }
    return out;
  }

  // .vdb export of the grids the frame has (density, wind velocity).
  void setSdk11Passes(sdk11::Simulation::Dispatch d, sdk11::Fluid::Passes fluid) override {
    sim.setSdk11Passes(std::move(d), std::move(fluid));
  }

  // The positions come from the candidate; the pin flags (w) stay the reference's own, so
  // a candidate that lost a flag shows in the diff rather than being copied in. Under the
  // sdk11 profile too, the state is state(): the simulator hands it to the sdk11 buffers
  // before each frame.
  void seed(const Buffer& pos, const Buffer& prev) override {
    SimState<Real>& st = sim.state();
    for (const Buffer* b : {&pos, &prev}) {
      if (b->count != st.pos.size())
        throw Error(cat("seed state: ", b->name, " has ", b->count, " vertices, the scene's asset ", st.pos.size()));
      const Format f = b->layout.fields.empty() ? Format::R32_FLOAT : b->layout.fields[0].format;
      if (f != Format::R32G32B32A32_FLOAT && f != Format::X_R64G64B64A64_FLOAT)
        throw Error(cat("seed state: ", b->name, " is ", formatInfo(f).name, "; float4 positions expected"));
      std::vector<Vec4<Real>>& dst = b == &pos ? st.pos : st.prev;
      for (uint64_t i = 0; i < b->count; ++i) {
        const Vec3d p = f == Format::R32G32B32A32_FLOAT ? Vec3d(b->as<Vec4f>()[i].xyz()) : b->as<Vec4d>()[i].xyz();
        if (!isFinite(p)) throw Error(cat("seed state: ", b->name, " vertex ", i, " is NaN or Inf"));
        dst[i] = Vec4<Real>(Vec3<Real>(p), dst[i].w);
      }
    }
    sim.stateReplaced();
  }

  // The sdk11 coordinate frames are state too: the next dispatch rotates the last frame's.
  bool seedFrames(const Buffer& frames) override {
    sdk11::Simulation* sdk = sim.sdk11();
    if (!sdk) return false;
    std::vector<Vec4f>& dst = sdk->buffers().g_coordinateFrames;
    const Format f = frames.layout.fields.empty() ? Format::R32_FLOAT : frames.layout.fields[0].format;
    if (frames.count != dst.size() || f != Format::R32G32B32A32_FLOAT || frames.layout.fields.size() != 1)
      throw Error(cat("seed state: ", frames.name, " is ", frames.count, " x ", formatInfo(f).name, "; the scene has ", dst.size(),
                      " x R32G32B32A32_FLOAT"));
    // NaN axes are seeded as they are: the SDK's asin makes them, and the next dispatch
    // meets them as the shader would.
    for (uint64_t i = 0; i < frames.count; ++i) dst[i] = frames.as<Vec4f>()[i];
    return true;
  }

  // The sdk11 wind's two persistent textures; the fluid's counters and random draws are
  // this run's own, which a run of the same scene reproduces frame for frame.
  bool seedWind(const Buffer& velocity, const Buffer& pressure) override {
    sdk11::Simulation* sdk = sim.sdk11();
    sdk11::Fluid* fluid = sdk ? sdk->fluid() : nullptr;
    if (!fluid) return false;
    sdk11::Fluid::Textures t = fluid->textures();
    auto check = [](const Buffer& b, size_t n, Format f) {
      const Format got = b.layout.fields.empty() ? Format::R32_FLOAT : b.layout.fields[0].format;
      if (b.count != n || got != f || b.layout.fields.size() != 1)
        throw Error(cat("seed state: ", b.name, " is ", b.count, " x ", formatInfo(got).name, "; the scene's wind has ", n, " x ",
                        formatInfo(f).name));
    };
    check(velocity, t.velocity0.size(), Format::R32G32B32A32_FLOAT);
    check(pressure, t.pressure.size(), Format::R32_FLOAT);
    const auto v = velocity.as<Vec4f>();
    const auto q = pressure.as<float>();
    for (size_t i = 0; i < t.velocity0.size(); ++i) {
      if (!isFinite(v[i].xyz()) || !std::isfinite(v[i].w) || !std::isfinite(q[i]))
        throw Error(cat("seed state: the wind's texel ", i, " is NaN or Inf"));
      t.velocity0[i] = v[i];
      t.pressure[i] = q[i];
    }
    return true;
  }

  std::vector<DenseGridView> grids() const override {
    // OpenVDB grids are float: a double run writes float copies of its grids.
    std::vector<DenseGridView> g;
    if (const DensityFieldT<Real>* d = sim.density()) {
      const GridFrame& f = d->frame;
      const float* v = nullptr;
      if constexpr (std::is_same_v<Real, float>) v = d->density.data();
      else v = (vdbScalar = std::vector<float>(d->density.begin(), d->density.end())).data();
      g.push_back({"density", f.n, f.n, f.n, f.origin + d->shift, f.cell, v, nullptr});
    }
    if (const WindFluidT<Real>* w = sim.wind()) {
      const GridFrame& f = w->frame();
      const Vec3f* v = nullptr;
      if constexpr (std::is_same_v<Real, float>) v = w->velocity().data();
      else v = (vdbVector = asFloat3(w->velocity())).data();
      g.push_back({"velocity", f.n, f.n, f.n, f.origin, f.cell, nullptr, v});
    }
    return g;
  }
  mutable std::vector<float> vdbScalar;
  mutable std::vector<Vec3f> vdbVector;
};

}  // namespace

Pipeline::Pipeline(const Scene& sc, LoadedAssets la) : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.scene = sc;
  I.asset = std::move(la.hair);
  I.animation = std::move(la.animation);
  I.densityMap = std::move(la.densityMap);
  I.thicknessMap = std::move(la.thicknessMap);
  I.lodDensityMap = std::move(la.lodDensityMap);
  I.lodThicknessMap = std::move(la.lodThicknessMap);
  I.hairTexture = std::move(la.hairTexture);
  I.stiffnessMap = std::move(la.stiffnessMap);
  I.sdk11Maps = std::move(la.sdk11Maps);
  Scene& s = I.scene;
  if (s.cameraAuto) {
    Bounds3d box;
    box.grow(I.asset.positions);
    const Vec3d lo = box.lo, hi = box.hi;
    Vec3d c = (lo + hi) * 0.5;
    double radius = length(hi - lo) * 0.5;
    double dist = radius / std::tan(s.render.camera.fovYDeg * 3.14159265358979323846 / 360.0) * 1.05;
    Vec3d dir = normalize(s.render.camera.eye - s.render.camera.target);
    s.render.camera.target = c;
    s.render.camera.eye = c + dir * dist;
  }
  I.interpParams = s.interpolate;
  I.interpParams.densityMap = I.densityMap ? &*I.densityMap : nullptr;
  I.interpParams.thicknessMap = I.thicknessMap ? &*I.thicknessMap : nullptr;
  I.interpParams.lodDensityMap = I.lodDensityMap ? &*I.lodDensityMap : nullptr;
  I.interpParams.lodThicknessMap = I.lodThicknessMap ? &*I.lodThicknessMap : nullptr;
  I.interpParams.eye = s.render.camera.eye;
  I.tables = buildAttributeTables(I.interpParams);
  const bool sdkGeometry = I.sdk11Maps.has_value();
  if ((sdkGeometry || s.interpolate.method != InterpMethod::kClump) && I.asset.guideTriangles.empty())
    throw Error(cat(s.path, ": the scene's interpolation needs multi-strand triangles, but ", I.asset.triangulationSource));
  // Interpolated sizes depend on maps and LOD: plan them once on the rest pose.
  uint64_t interpStrands = 0, interpVerts = 0;
  if (sdkGeometry) {
    // The draws at the start-up pose (g_Center at the origin; the LOD factor can change
    // the count later as the head moves).
    I.sdkGeom = std::make_unique<Sdk11Geometry>(I.asset, *I.sdk11Maps, s.sdk11Geometry.curly);
    const double dist = length(Vec3d(s.sdk11Render.eye));
    const float lod = float(std::pow(std::min(1.0, double(20.0f / float(dist))), 1.2));
    for (const sdk11::PatchDraw& d : sdk11::planDraws(I.sdkGeom->interpInput, I.sdkGeom->tessInput, lod)) {
      interpStrands += uint64_t(d.hairs);
      interpVerts += uint64_t(d.hairs) * d.vertices;
    }
  } else {
    std::vector<Vec4f> rest = I.asset.positions;
    TessellatedGuides<float> t = tessellate(s.tessellate, rest, I.asset.strandOffsets, nullptr);
    InterpolatedStrands<float> st;
    interpolate(I.interpParams, I.tables, t, I.asset.rootUv, I.asset.guideTriangles, {}, &st, nullptr);
    interpStrands = st.offsets.size() - 1;
    interpVerts = st.pos.size();
  }

  // Stage list: only what the scene calls for.
  const SimConfig& sim = s.sim;
  const uint64_t nv = I.asset.vertexCount(), ng = I.asset.strandCount();
  const char* loops = sim.profile == SimProfile::kSdk11 ? " (increments composed in float; past the end the take restarts and keeps composing, the SDK's loop mode)" : " (loops)";
  I.stages.push_back({"sim.head", I.animation ? cat(I.animation->frames.size(), " transforms, ", I.animation->source, loops)
                                              : std::string("identity (no animation): roots at rest")});
  if (sim.density) I.stages.push_back({"sim.density", sim.density->str()});
  if (sim.wind) I.stages.push_back({"sim.wind", sim.wind->str()});
  if (sim.profile == SimProfile::kSdk11) {
    I.stages.push_back({"sim.update_particles", sim.sdk11.str() + cat(" collisions=", sim.collisions ? I.asset.obstacles.size() : 0,
                                                                      " implicits stiffness=", I.stiffnessMap ? "map" : "none")});
  } else {
    I.stages.push_back({"sim.integrate", sim.integrate.str() + cat(" stiffness=", la.rootStiffness.empty() ? cat(sim.stiffness) : std::string("map"),
                                                                    " tip_scale=", sim.tipStiffnessScale)});
    std::string collide = sim.collisions ? cat(" collisions=", I.asset.obstacles.size(), " implicits") : " collisions=off";
    if (sim.collisions && sim.meshSdf && !I.asset.meshes.empty()) collide += " + mesh SDF (" + sim.meshSdf->str() + ")";
    I.stages.push_back({"sim.constraints", sim.distance.str() + " " + sim.shape.str() + collide});
  }
  if (sdkGeometry) {
    const sdk11::InterpolationInput& ii = I.sdkGeom->interpInput;
    I.stages.push_back({"geom.tessellate", cat("sdk11: TessellateSB, TessellateCoordinateFramesSB, TessellateLengths (uniform B-spline, ",
                                               sdk11::kNumTessellationSegments, " segments, ", I.sdkGeom->tessInput.vertexCount(), " vertices)")});
    I.stages.push_back({"geom.interpolate", cat("sdk11 HYBRID: ", ii.totalM(), " M strands over ", ii.g_indices.size(), " wisps, ", ii.totalS(), " S strands over ", I.asset.strandCount(), " guides; obstacle voxels 32^3, "
                                                "collision blend 60; curls ", s.sdk11Geometry.curly ? "on" : "off")});
  } else {
    I.stages.push_back({"geom.tessellate", s.tessellate.str()});
    I.stages.push_back({"geom.interpolate", s.interpolate.str()});
  }
  if (sdkGeometry) {
    const sdk11::Sdk11RenderParams& r = s.sdk11Render;
    I.stages.push_back({"render.sdk11", cat("the SDK's frame on a D3D11 rasterizer: ", r.width, "x", r.height, " ", r.samples,
                                            "x MSAA, preset ", r.preset, ", shadows ", r.shadows ? "on" : "off",
                                            ", camera and light preset 1")});
  } else {
    I.stages.push_back({"render.ribbons", "camera-facing strips, 2 vertices per strand vertex"});
    I.stages.push_back({"render.trace", s.render.str()});
  }

  // Buffer catalog (sizes known before running: they follow from the asset and params).
  const Format f4 = s.precision == "double" ? Format::X_R64G64B64A64_FLOAT : Format::R32G32B32A32_FLOAT;
  const Format f1 = s.precision == "double" ? Format::X_R64_FLOAT : Format::R32_FLOAT;
  const Format f3 = s.precision == "double" ? Format::X_R64G64B64_FLOAT : Format::R32G32B32_FLOAT;
  uint64_t nt = 0;
  for (uint32_t g = 0; g < ng; ++g) nt += uint64_t(I.asset.strandSize(g) - 1) * uint64_t(s.tessellate.segments) + 1;
  auto add = [&](const std::string& n, const std::string& st, Format f, uint64_t count) {
    I.catalog.push_back({n, st, "", Layout::single("value", f), count});
  };
  if (sim.density) {
    uint64_t c = uint64_t(sim.density->grid) * sim.density->grid * sim.density->grid;
    add("g_HairDensity", "sim.density", f1, c);
    add("g_HairDensityGradient", "sim.density", f3, c);
    add("g_InterHairForce", "sim.density", f3, nv);
  }
  if (sim.wind) {
    uint64_t c = uint64_t(sim.wind->grid) * sim.wind->grid * sim.wind->grid;
    add("g_WindVelocity", "sim.wind", f3, c);
    add("g_WindPressure", "sim.wind", f1, c);
    add("g_WindForce", "sim.wind", f3, nv);
  }
  add("g_StrandOffsets", "sim", Format::R32_UINT, ng + 1);
  if (sim.profile == SimProfile::kSdk11) {
    const std::string st = "sim.update_particles";
    if (sim.sdk11.g_applyHForce) {  // the wind first, as the frame runs it
      const uint64_t c = uint64_t(sim.sdk11.fluid.size) * uint64_t(sim.sdk11.fluid.size) * uint64_t(sim.sdk11.fluid.size);
      add("RENDER_TARGET_OBSTACLES", "sim.wind", Format::R32_FLOAT, c);
      add("RENDER_TARGET_PRESSURE", "sim.wind", Format::R32_FLOAT, c);
      add("g_FluidVelocityTexture", "sim.wind", f4, c);
    }
    for (auto* n : {"particlePositions", "previousParticlePositions", "g_OriginalMasterStrand"}) add(n, st, f4, nv);
    add("g_coordinateFrames", st, f4, 3 * nv);
    add("g_SimulationStrandOffsets", st, Format::R32_SINT, ng);
    add("particleDistanceConstraintLengths", st, Format::R32_FLOAT, nv);
    add("g_stiffness", st, Format::R32_FLOAT, nv);
    add("particleAngularLengthAndStiffness", st, Format::R32G32_FLOAT, nv);
  } else {
    add("g_HairVertexPositions.after_integrate", "sim.integrate", f4, nv);
    add("g_HairVertexPositions", "sim", f4, nv);
    add("g_HairVertexPositionsPrev", "sim", f4, nv);
    add("g_HairRestLengths", "sim", f1, nv);
    add("g_HairStiffness", "sim", f1, nv);
    if (sim.shape.method != ShapeMethod::kNone) add("g_HairSpringRestLengths", "sim", f1, nv);
    if (sim.updateFrames) add("g_HairVertexFrames", "sim", f4, 3 * nv);
  }
  if (sdkGeometry) {
    const uint64_t tv = I.sdkGeom->tessInput.vertexCount(), L = I.sdkGeom->tessInput.g_TessellatedMasterStrandLengthMax;
    const std::string ts = "geom.tessellate", is = "geom.interpolate";
    add("g_tessellatedMasterStrandRootIndex", ts, Format::R32_SINT, ng);
    add("g_TessellatedMasterStrand", ts, f4, tv);
    add("g_TessellatedTangents", ts, f4, tv);
    add("g_tessellatedCoordinateFrames", ts, f4, 3 * tv);
    add("g_TessellatedLengthsToRoots", ts, f1, tv);
    add("Texture_Voxelized_Obstacles", is, f1, 32 * 32 * 32);
    add("g_CollisionsTexture", is, f1, uint64_t(sdk11::kMaxInterpolatedPerWisp) * I.sdkGeom->interpInput.g_indices.size());
    add("g_InterpolatedStrandOffsets", is, Format::R32_UINT, interpStrands + 1);
    for (auto* n : {"g_InterpolatedPositionAndWidth", "g_InterpolatedIdAlphaTex", "g_InterpolatedTangent"}) add(n, is, f4, interpVerts);
    add("g_SStrandsPerMasterStrandCumulative", is, Format::R32_SINT, ng);
    add("g_MStrandsPerWispCumulative", is, Format::R32_SINT, I.sdkGeom->interpInput.g_indices.size());
    add("g_StrandCircularCoordinates", is, Format::R32G32_FLOAT, 1024);
    add("g_StrandCoordinates", is, Format::R32G32_FLOAT, 1024);
    add("g_strandDeviations", is, Format::R32G32_FLOAT, 1024 * L);
    add("g_curlDeviations", is, Format::R32G32_FLOAT, ng * L);
    add("g_StrandLengths", is, f1, 1024);
    add("g_StrandSizes", is, f1, 1024);
    add("g_TangentJitter", is, Format::R32G32_FLOAT, 1024);
  } else {
  add("g_TessellatedStrandOffsets", "geom.tessellate", Format::R32_UINT, ng + 1);
  for (auto* n : {"g_TessellatedMasterStrand", "g_TessellatedTangents", "g_TessellatedCoordFrameY", "g_TessellatedCoordFrameZ"})
    add(n, "geom.tessellate", f4, nt);
  add("g_TessellatedLengthsToRoots", "geom.tessellate", f1, nt);
  add("g_InterpolatedStrandOffsets", "geom.interpolate", Format::R32_UINT, interpStrands + 1);
  for (auto* n : {"g_InterpolatedPositionAndWidth", "g_InterpolatedTangent", "g_InterpolatedIdAlphaTex"}) add(n, "geom.interpolate", f4, interpVerts);
  add("g_InterpolatedStrandInfo", "geom.interpolate", Format::R32G32B32A32_FLOAT, interpStrands);
  add("g_InterpolatedStrandWeights", "geom.interpolate", Format::R32G32B32A32_FLOAT, interpStrands);
  add("g_FirstCollidingVertex", "geom.interpolate", Format::R32_UINT, interpStrands);
  const uint64_t tn = uint64_t(I.tables.clumpOffset.size());
  add("g_AttrClumpOffsets", "geom.interpolate", Format::R32G32_FLOAT, tn);
  add("g_AttrBarycentric", "geom.interpolate", Format::R32G32_FLOAT, tn);
  add("g_AttrWidthScale", "geom.interpolate", Format::R32_FLOAT, tn);
  add("g_AttrDeviationSigma", "geom.interpolate", Format::R32_FLOAT, tn);
  add("g_AttrDeviationPoints", "geom.interpolate", Format::R32G32_FLOAT, tn * 7);
  add("g_AttrCurlPhase", "geom.interpolate", Format::R32_FLOAT, tn);
  }
  if (sdkGeometry) {
    add("g_ShadowMap", "render.sdk11", Format::R32_FLOAT, uint64_t(s.sdk11Render.shadowMapSize) * uint64_t(s.sdk11Render.shadowMapSize));
    add("g_HairVertexShadow", "render.sdk11", Format::R32_FLOAT, interpVerts);
  } else {
  add("g_RibbonVertices", "render.ribbons", Format::R32G32B32A32_FLOAT, interpVerts * 2);
  const ShadowParams& shp = s.render.shadow;
  const uint64_t texels = uint64_t(shp.mapSize) * uint64_t(shp.mapSize);
  if (shp.method == ShadowMethod::kPcf || shp.method == ShadowMethod::kOsm || shp.method == ShadowMethod::kDom)
    add("g_ShadowMap", "render.trace", Format::R32_FLOAT, texels);
  if (shp.method == ShadowMethod::kOsm || shp.method == ShadowMethod::kDom)
    add("g_OpacityMaps.counts", "render.trace", Format::R32_FLOAT,
        texels * uint64_t((shp.method == ShadowMethod::kOsm ? shp.osmSlices : shp.domLayers) + 1));
  }

  selectDumps({});
  if (s.precision == "double") I.engine = std::make_unique<EngineT<double>>(I, la.rootStiffness);
  else I.engine = std::make_unique<EngineT<float>>(I, la.rootStiffness);
}

Pipeline::~Pipeline() = default;
Pipeline::Pipeline(Pipeline&&) noexcept = default;

const Scene& Pipeline::scene() const { return impl_->scene; }
const HairAsset& Pipeline::asset() const { return impl_->asset; }
const std::vector<StageInfo>& Pipeline::stages() const { return impl_->stages; }
bool Pipeline::hasStage(const std::string& n) const {
  for (auto& s : impl_->stages)
    if (s.name == n) return true;
  return false;
}
std::vector<BufferInfo> Pipeline::bufferCatalog() const { return impl_->catalog; }
uint64_t Pipeline::heldBytes(const std::string& stage) const { return impl_->engine->heldBytes(stage); }
const std::vector<StageTime>& Pipeline::stageTimes() const { return impl_->times; }

void Pipeline::selectDumps(const std::vector<std::string>& names) {
  Impl& I = *impl_;
  I.want.clear();
  std::vector<std::string> list = names.empty() ? (I.scene.dump.all ? std::vector<std::string>{"all"} : I.scene.dump.names) : names;
  for (auto& n : list) {
    if (n == "all") {
      for (auto& b : I.catalog)
        if (b.name.find('.') == std::string::npos) I.want.insert(b.name);  // sub-stage buffers only on request
      continue;
    }
    if (n == "none") continue;
    bool known = false;
    for (auto& b : I.catalog) known |= b.name == n;
    known |= isIterationSnapshot(n, I.scene);
    if (!known) {
      std::string all;
      for (auto& b : I.catalog) all += (all.empty() ? "" : ", ") + b.name;
      throw Error(cat("dump: unknown buffer '", n, "' for this scene; known: all, none, ", all));
    }
    I.want.insert(n);
  }
}

FrameOutput Pipeline::runFrame(uint32_t frame, bool simOnly) { return impl_->engine->runFrame(frame, impl_->want, simOnly); }
std::vector<DenseGridView> Pipeline::grids() const { return impl_->engine->grids(); }
void Pipeline::seedState(const Buffer& pos, const Buffer& prev) { impl_->engine->seed(pos, prev); }
void Pipeline::seedFrames(const Buffer& frames) {
  if (!impl_->engine->seedFrames(frames)) throw Error("seed state: coordinate frames are seeded under the sdk11 profile only");
}
void Pipeline::seedWind(const Buffer& velocity, const Buffer& pressure) {
  if (!impl_->engine->seedWind(velocity, pressure)) throw Error("seed state: the scene has no sdk11 wind to seed");
}

void Pipeline::useSdk11Backend(std::shared_ptr<Sdk11Backend> backend) {
  Impl& I = *impl_;
  if (!I.sdkGeom) throw Error(cat(I.scene.path, ": a backend runs the sdk11 profile's passes; this scene's profile is '", I.scene.profile, "'"));
  I.backend = std::move(backend);
  I.sdkGeom->backend = I.backend.get();
  if (I.backend) I.engine->setSdk11Passes(I.backend->updateParticlesSimulate, I.backend->fluidPasses);
  else I.engine->setSdk11Passes({}, {});
}

const Sdk11Backend* Pipeline::sdk11Backend() const { return impl_->backend.get(); }

namespace {

// A candidate's frame folder into the pipeline: the positions under the profile's buffer
// names (the sdk11 profile's are the shader's), the sdk11 coordinate frames and, with `wind`
// under the sdk11 wind, the fluid's textures. (The default profile's blended frames and its
// wind grid are not seeded: one-step diffs of it compare the simulation without wind.)
void seedFromFrame(Pipeline& p, const Scene& sc, const std::string& dir, bool wind) {
  const bool sdk = sc.sim.profile == SimProfile::kSdk11;
  auto read = [&](const std::string& name) {
    const fs::path f = fs::path(dir) / (name + ".npy");
    if (!fs::exists(f)) throw Error(cat("seed state: ", dir, " has no ", name, ".npy (the candidate run must dump it)"));
    Buffer b = readNpy(f.string());
    b.name = name;
    return b;
  };
  p.seedState(read(sdk ? "particlePositions" : "g_HairVertexPositions"),
              read(sdk ? "previousParticlePositions" : "g_HairVertexPositionsPrev"));
  if (sdk) p.seedFrames(read("g_coordinateFrames"));
  if (wind && sdk && sc.sim.sdk11.g_applyHForce)
    p.seedWind(read("g_FluidVelocityTexture"), read("RENDER_TARGET_PRESSURE"));
}

// Frame f of a run folder: RUN/frame_NNNN or RUN/<scene>/frame_NNNN.
std::string runFrameDir(const std::string& run, const std::string& scene, uint32_t f) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%04u", f);
  for (const fs::path& d : {fs::path(run) / name, fs::path(run) / scene / name})
    if (fs::is_directory(d)) return d.string();
  throw Error(cat("--one-step-from ", run, ": no ", name, " (here or under ", scene, "/); the candidate run must cover the frames"));
}

}  // namespace

RunResult runScene(const Scene& sc, const RunOptions& opt) {
  Stopwatch total;
  ThreadLimit limit(opt.threads);
  auto log = [&](const std::string& s) { if (opt.log && !opt.quiet) opt.log(s); };
  Pipeline p(sc, loadSceneAssets(sc));
  if (opt.makeSdk11Backend) {
    p.useSdk11Backend(opt.makeSdk11Backend(sc));
    const Sdk11Backend& b = *p.sdk11Backend();
    log(cat("backend ", b.name, ": ", b.manifest.at("device"), " (", b.manifest.at("driver"), ")"));
  }
  if (!opt.dump.empty()) p.selectDumps(opt.dump);
  if (!opt.seedState.empty()) {
    seedFromFrame(p, sc, opt.seedState, false);
    log(cat("seeded the simulation state from ", opt.seedState));
  }
  if (p.asset().strandCount() > 0 && sc.sim.meshSdf && p.asset().meshes.empty())
    log("warning: collide.mesh_sdf is set but the scene has no mesh; no SDF obstacle is built");
  RunResult res;
  res.outDir = (fs::path(opt.outDir) / sc.name).string();
  if (opt.writeFiles) fs::create_directories(res.outDir);
  double lastReport = 0;
  for (uint32_t f = opt.startFrame; f < opt.startFrame + sc.frames; ++f) {
    if (!opt.oneStepFrom.empty() && f > 0) seedFromFrame(p, sc, runFrameDir(opt.oneStepFrom, sc.name, f - 1), true);
    Stopwatch fw;
    FrameOutput fo = p.runFrame(f, opt.simOnly);
    double frameSeconds = fw.seconds();
    if (fo.sim.nonFinite)
      log(cat("warning: frame ", f, ": the simulation made ", fo.sim.nonFinite, " guide vertices NaN or Inf",
              fo.sim.strandsReset ? cat(" (", fo.sim.strandsReset, " strands restored to their rest pose)") : std::string()));
    if (fo.sim.residualStop == ResidualStop::kStalled || fo.sim.residualStop == ResidualStop::kMaxIterations)
      log(cat("warning: frame ", f, ": the to-residual solve ", fo.sim.residualStop == ResidualStop::kStalled ? "stalled" : "ran out",
              " after ", fo.sim.iterationsUsed, " iterations at residual ", fo.sim.residual, " (the constraints or collisions ",
              "conflict, or the tolerance is below rounding: raise sim.tolerance or sim.max_iterations)"));
    if (fo.sim.nonFiniteFrames)
      log(cat("warning: frame ", f, ": ", fo.sim.nonFiniteFrames, " coordinate-frame axes are NaN",
              sc.sim.profile == SimProfile::kSdk11 ? ": the SDK's asin(|x0 x x1|) of a sine rounded past 1 (the SDK does the same; "
                                 "--set sim.fix_frame_angle=true uses atan2)" : ""));
    if (opt.writeFiles) {
      char dirName[32];
      std::snprintf(dirName, sizeof dirName, "frame_%04u", f);
      fs::path dir = fs::path(res.outDir) / dirName;
      fs::create_directories(dir);
      std::vector<std::string> files;
      bool wantVdb = false;
      for (auto& b : fo.buffers) {
        std::string file = b.name + ".npy";
        writeNpy((dir / file).string(), b);
        files.push_back(file);
        wantVdb |= b.name == "g_HairDensity" || b.name == "g_WindVelocity";
      }
      if (wantVdb) {
        auto grids = p.grids();
        if (!grids.empty()) {
          writeVdb((dir / "grids.vdb").string(), grids);
          files.push_back("grids.vdb");
        }
      }
      const ImageF& im = fo.image;
      if (!opt.simOnly) {
        writePngLinear((dir / "image.png").string(), im.width, im.height, im.rgb);
        writeNpyFloat((dir / "image.npy").string(), im.rgb, {size_t(im.height), size_t(im.width), 3});
        // The channels a frame has (the sdk11 frame has colour and hair coverage only).
        std::vector<std::pair<std::string, const std::vector<float>*>> channels;
        for (auto [name, file, v] : {std::tuple{"Z", "depth.npy", &im.depth}, std::tuple{"coverage", "coverage.npy", &im.coverage},
                                     std::tuple{"shadow", "shadow.npy", &im.shadow}})
          if (!v->empty()) {
            writeNpyFloat((dir / file).string(), *v, {size_t(im.height), size_t(im.width)});
            channels.push_back({name, v});
          }
        writeExr((dir / "image.exr").string(), im.width, im.height, im.rgb, channels);
      }
      std::ofstream(dir / "manifest.json") << manifestJson(p, fo, files, limit.threads(), frameSeconds);
      res.frameDirs.push_back(dir.string());
    } else {
      res.frames.push_back(std::move(fo));
    }
    if (total.seconds() > 1.0 && (total.seconds() - lastReport > 0.5 || f + 1 == opt.startFrame + sc.frames)) {
      lastReport = total.seconds();
      double done = double(f + 1 - opt.startFrame);
      double eta = total.seconds() / done * (double(sc.frames) - done);
      log(cat("frame ", f + 1 - opt.startFrame, "/", sc.frames, "  ", int(frameSeconds * 1000), " ms/frame  eta ", int(eta), " s"));
    }
  }
  res.stageTimes = p.stageTimes();
  res.peakRssBytes = peakRssBytes();
  res.seconds = total.seconds();
  return res;
}

}  // namespace hairref
