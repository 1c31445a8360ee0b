#include "pipeline/pipeline.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <type_traits>

#include "core/error.h"
#include "core/parallel.h"
#include "core/sha256.h"
#include "geom/geom.h"
#include "io/image_io.h"
#include "io/npy.h"
#include "sim/wind.h"

namespace fs = std::filesystem;

namespace hairref {

namespace {

template <class Real> constexpr Format kF4 = Format::R32G32B32A32_FLOAT;
template <> constexpr Format kF4<double> = Format::X_R64G64B64A64_FLOAT;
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

}  // namespace

// The engine is the precision-specific body (rule N1: one code path, Real = float or double).
struct Engine {
  virtual ~Engine() = default;
  virtual FrameOutput runFrame(uint32_t frame, const std::set<std::string>& want) = 0;
  virtual uint64_t heldBytes(const std::string& stage) const = 0;
};

struct Pipeline::Impl {
  Scene scene;
  HairAsset asset;
  std::optional<HeadAnimation> animation;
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

template <class Real>
struct EngineT : Engine {
  Pipeline::Impl& P;
  const std::vector<uint32_t>& off;
  std::vector<Real> rest;
  SimState<Real> state;
  std::vector<Obstacle> obstacles;  // at the current head pose
  std::optional<VelocityGrid> windGrid;
  std::vector<Vec3<Real>> windAccel;
  // Latest outputs (kept so their size is accounted for and dumps can read them).
  TessellatedGuides<Real> tess;
  InterpolatedStrands<Real> interp;
  Ribbons ribbons;
  std::vector<Vec4f> scratchPos, scratchTan, scratchAttr;

  explicit EngineT(Pipeline::Impl& impl) : P(impl), off(impl.asset.strandOffsets) {
    rest = restLengths<Real>(P.asset.positions, off);
    state = initialState<Real>(P.asset.positions);
    obstacles = P.asset.obstacles;
    if (P.scene.wind) {
      // Grid over the hair's rest bounds, padded by half the strand extent.
      Vec3d lo(1e30, 1e30, 1e30), hi(-1e30, -1e30, -1e30);
      for (auto& p : P.asset.positions)
        for (int a = 0; a < 3; ++a) { lo[a] = std::min(lo[a], double(p.xyz()[a])); hi[a] = std::max(hi[a], double(p.xyz()[a])); }
      Vec3d pad = (hi - lo) * 0.25;
      windGrid = VelocityGrid::uniform(P.scene.wind->grid, lo - pad, hi + pad, P.scene.wind->velocity);
    }
  }

  uint64_t heldBytes(const std::string& stage) const override {
    std::map<std::string, uint64_t> b;
    b["sim.integrate"] = vbytes(state.pos) + vbytes(state.prev);
    b["sim.constraints"] = vbytes(rest);
    if (windGrid) b["sim.wind"] = windGrid->bytes() + vbytes(windAccel);
    b["geom.tessellate"] = vbytes(tess.pos) + vbytes(tess.tangent) + vbytes(tess.frameY) + vbytes(tess.frameZ) +
                           vbytes(tess.lengthToRoot) + vbytes(tess.offsets);
    b["geom.interpolate"] = vbytes(interp.pos) + vbytes(interp.tangent) + vbytes(interp.attr) + vbytes(interp.offsets);
    b["render.ribbons"] = vbytes(ribbons.vertices) + vbytes(ribbons.triangles) + vbytes(ribbons.segmentVertex);
    if (!stage.empty()) return b.count(stage) ? b[stage] : 0;
    uint64_t s = 0;
    for (auto& [k, v] : b) s += v;
    return s;
  }

  FrameOutput runFrame(uint32_t frame, const std::set<std::string>& want) override {
    FrameOutput out;
    out.frame = frame;
    auto dump = [&](const std::string& name) { return want.count(name) > 0; };
    const Scene& sc = P.scene;

    // ---- sim.head: roots and obstacles follow the head transform.
    if (P.animation) {
      Stopwatch sw;
      const Mat4& head = P.animation->at(frame);
      applyHeadTransform(head, P.asset.positions, off, state);
      for (size_t i = 0; i < obstacles.size(); ++i) {
        obstacles[i].toHair = P.asset.obstacles[i].toHair * head;
        obstacles[i].toObject = obstacles[i].toHair.inverse();
      }
      P.timeOf("sim.head") += sw.seconds();
    }
    // ---- sim.wind
    if (windGrid) {
      Stopwatch sw;
      windForce(*windGrid, sc.wind->strength, state.pos, &windAccel);
      P.timeOf("sim.wind") += sw.seconds();
      if (dump("g_WindVelocity"))
        out.buffers.push_back(buf("g_WindVelocity", "sim.wind", Format::R32G32B32_FLOAT, windGrid->v,
                                  cat("velocity at cell centres, ", windGrid->n, "^3, x fastest")));
    }
    // ---- sim.integrate
    {
      Stopwatch sw;
      applyVerlet(sc.integrate, off, state, windGrid ? &windAccel : nullptr);
      P.timeOf("sim.integrate") += sw.seconds();
      if (dump("g_HairVertexPositions.after_integrate"))
        out.buffers.push_back(buf("g_HairVertexPositions.after_integrate", "sim.integrate", kF4<Real>, state.pos,
                                  "positions after Verlet, before constraints", "g_StrandOffsets"));
    }
    // ---- sim.constraints
    {
      Stopwatch sw;
      solveConstraints(sc.distance, rest, sc.collisions ? &obstacles : nullptr, off, state, &out.sim);
      measure(rest, sc.collisions ? &obstacles : nullptr, off, state, &out.sim);
      P.timeOf("sim.constraints") += sw.seconds();
    }
    if (dump("g_StrandOffsets")) out.buffers.push_back(buf("g_StrandOffsets", "sim", Format::R32_UINT, off, "first vertex of each guide, plus the total"));
    if (dump("g_HairVertexPositions"))
      out.buffers.push_back(buf("g_HairVertexPositions", "sim", kF4<Real>, state.pos, "simulated guide vertices, hair space; w = pin flag (-1 pinned, 0, +1 tip)", "g_StrandOffsets"));
    if (dump("g_HairVertexPositionsPrev"))
      out.buffers.push_back(buf("g_HairVertexPositionsPrev", "sim", kF4<Real>, state.prev, "previous positions (Verlet)", "g_StrandOffsets"));
    if (dump("g_HairRestLengths"))
      out.buffers.push_back(buf("g_HairRestLengths", "sim", kF1<Real>, rest, "rest length of the segment (i, i+1); 0 at tips", "g_StrandOffsets"));

    // ---- geom.tessellate
    {
      Stopwatch sw;
      tessellate(sc.tessellate, state.pos, off, &tess, &out.tess);
      P.timeOf("geom.tessellate") += sw.seconds();
      const std::string st = "geom.tessellate", ix = "g_TessellatedStrandOffsets";
      if (dump(ix)) out.buffers.push_back(buf(ix, st, Format::R32_UINT, tess.offsets, "first tessellated vertex of each guide"));
      if (dump("g_TessellatedMasterStrand")) out.buffers.push_back(buf("g_TessellatedMasterStrand", st, kF4<Real>, tess.pos, "xyz, w = L (0 root .. 1 tip)", ix));
      if (dump("g_TessellatedTangents")) out.buffers.push_back(buf("g_TessellatedTangents", st, kF4<Real>, tess.tangent, "unit tangent (analytic derivative)", ix));
      if (dump("g_TessellatedCoordFrameY")) out.buffers.push_back(buf("g_TessellatedCoordFrameY", st, kF4<Real>, tess.frameY, "frame y axis (rotation minimizing)", ix));
      if (dump("g_TessellatedCoordFrameZ")) out.buffers.push_back(buf("g_TessellatedCoordFrameZ", st, kF4<Real>, tess.frameZ, "frame z axis = tangent x y", ix));
      if (dump("g_TessellatedLengthsToRoots")) out.buffers.push_back(buf("g_TessellatedLengthsToRoots", st, kF1<Real>, tess.lengthToRoot, "running chord length from the root", ix));
    }
    // ---- geom.interpolate
    {
      Stopwatch sw;
      interpolateClump(sc.interpolate, tess, &interp);
      P.timeOf("geom.interpolate") += sw.seconds();
      const std::string st = "geom.interpolate", ix = "g_InterpolatedStrandOffsets";
      if (dump(ix)) out.buffers.push_back(buf(ix, st, Format::R32_UINT, interp.offsets, "first vertex of each interpolated strand"));
      if (dump("g_InterpolatedPositionAndWidth")) out.buffers.push_back(buf("g_InterpolatedPositionAndWidth", st, kF4<Real>, interp.pos, "xyz, w = width", ix));
      if (dump("g_InterpolatedTangent")) out.buffers.push_back(buf("g_InterpolatedTangent", st, kF4<Real>, interp.tangent, "unit tangent", ix));
      if (dump("g_InterpolatedIdAlphaTex")) out.buffers.push_back(buf("g_InterpolatedIdAlphaTex", st, kF4<Real>, interp.attr, "(strand id, alpha, L, guide index)", ix));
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
      if (sc.render.drawObstacles)
        for (auto& o : obstacles) meshes.push_back(obstacleMesh(o));
      out.image = renderFrame(sc.render, ribbons, itan, iattr, meshes, &out.render);
      P.timeOf("render.trace") += sw.seconds();
    }
    return out;
  }
};

}  // namespace

Pipeline::Pipeline(const Scene& sc, LoadedAssets la) : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.scene = sc;
  I.asset = std::move(la.hair);
  I.animation = std::move(la.animation);
  Scene& s = I.scene;
  if (s.cameraAuto) {
    Vec3d lo(1e30, 1e30, 1e30), hi(-1e30, -1e30, -1e30);
    for (auto& p : I.asset.positions)
      for (int a = 0; a < 3; ++a) { lo[a] = std::min(lo[a], double(p.xyz()[a])); hi[a] = std::max(hi[a], double(p.xyz()[a])); }
    Vec3d c = (lo + hi) * 0.5;
    double radius = length(hi - lo) * 0.5;
    double dist = radius / std::tan(s.render.camera.fovYDeg * 3.14159265358979323846 / 360.0) * 1.05;
    Vec3d dir = normalize(s.render.camera.eye - s.render.camera.target);
    s.render.camera.target = c;
    s.render.camera.eye = c + dir * dist;
  }
  // Stage list: only what the scene calls for.
  const uint64_t nv = I.asset.vertexCount(), ng = I.asset.strandCount();
  if (I.animation) I.stages.push_back({"sim.head", cat(I.animation->frames.size(), " recorded transforms from ", I.animation->source, " (loops)"), {}});
  if (s.wind) I.stages.push_back({"sim.wind", s.wind->str(), {"g_WindVelocity"}});
  I.stages.push_back({"sim.integrate", s.integrate.str(), {"g_HairVertexPositions.after_integrate"}});
  I.stages.push_back({"sim.constraints", s.distance.str() + (s.collisions ? cat(" collisions=", I.asset.obstacles.size(), " implicits") : " collisions=off"),
                      {"g_StrandOffsets", "g_HairVertexPositions", "g_HairVertexPositionsPrev", "g_HairRestLengths"}});
  I.stages.push_back({"geom.tessellate", s.tessellate.str(),
                      {"g_TessellatedStrandOffsets", "g_TessellatedMasterStrand", "g_TessellatedTangents", "g_TessellatedCoordFrameY",
                       "g_TessellatedCoordFrameZ", "g_TessellatedLengthsToRoots"}});
  I.stages.push_back({"geom.interpolate", s.interpolate.str(),
                      {"g_InterpolatedStrandOffsets", "g_InterpolatedPositionAndWidth", "g_InterpolatedTangent", "g_InterpolatedIdAlphaTex"}});
  I.stages.push_back({"render.ribbons", "camera-facing strips, 2 vertices per strand vertex", {"g_RibbonVertices"}});
  I.stages.push_back({"render.trace", s.render.str(), {}});

  // Buffer catalog (sizes known before running: they follow from the asset and params).
  const Format f4 = s.precision == "double" ? Format::X_R64G64B64A64_FLOAT : Format::R32G32B32A32_FLOAT;
  const Format f1 = s.precision == "double" ? Format::X_R64_FLOAT : Format::R32_FLOAT;
  uint64_t nt = 0;
  for (uint32_t g = 0; g < ng; ++g) nt += uint64_t(I.asset.strandSize(g) - 1) * uint64_t(s.tessellate.segments) + 1;
  const uint64_t K = uint64_t(s.interpolate.strandsPerGuide);
  auto add = [&](const std::string& n, const std::string& st, Format f, uint64_t count) {
    I.catalog.push_back({n, st, "", Layout::single("value", f), count});
  };
  if (s.wind) add("g_WindVelocity", "sim.wind", Format::R32G32B32_FLOAT, uint64_t(s.wind->grid) * s.wind->grid * s.wind->grid);
  add("g_HairVertexPositions.after_integrate", "sim.integrate", f4, nv);
  add("g_StrandOffsets", "sim", Format::R32_UINT, ng + 1);
  add("g_HairVertexPositions", "sim", f4, nv);
  add("g_HairVertexPositionsPrev", "sim", f4, nv);
  add("g_HairRestLengths", "sim", f1, nv);
  add("g_TessellatedStrandOffsets", "geom.tessellate", Format::R32_UINT, ng + 1);
  for (auto* n : {"g_TessellatedMasterStrand", "g_TessellatedTangents", "g_TessellatedCoordFrameY", "g_TessellatedCoordFrameZ"})
    add(n, "geom.tessellate", f4, nt);
  add("g_TessellatedLengthsToRoots", "geom.tessellate", f1, nt);
  add("g_InterpolatedStrandOffsets", "geom.interpolate", Format::R32_UINT, ng * K + 1);
  for (auto* n : {"g_InterpolatedPositionAndWidth", "g_InterpolatedTangent", "g_InterpolatedIdAlphaTex"}) add(n, "geom.interpolate", f4, nt * K);
  add("g_RibbonVertices", "render.ribbons", Format::R32G32B32A32_FLOAT, nt * K * 2);

  selectDumps({});
  if (s.precision == "double") I.engine = std::make_unique<EngineT<double>>(I);
  else I.engine = std::make_unique<EngineT<float>>(I);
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
    if (!known) {
      std::string all;
      for (auto& b : I.catalog) all += (all.empty() ? "" : ", ") + b.name;
      throw Error(cat("dump: unknown buffer '", n, "' for this scene; known: all, none, ", all));
    }
    I.want.insert(n);
  }
}

FrameOutput Pipeline::runFrame(uint32_t frame) { return impl_->engine->runFrame(frame, impl_->want); }

RunResult runScene(const Scene& sc, const RunOptions& opt) {
  Stopwatch total;
  ThreadLimit limit(opt.threads);
  auto log = [&](const std::string& s) { if (opt.log && !opt.quiet) opt.log(s); };
  Pipeline p(sc, loadSceneAssets(sc));
  if (!opt.dump.empty()) p.selectDumps(opt.dump);
  RunResult res;
  res.outDir = (fs::path(opt.outDir) / sc.name).string();
  if (opt.writeFiles) fs::create_directories(res.outDir);
  double lastReport = 0;
  for (uint32_t f = 0; f < sc.frames; ++f) {
    Stopwatch fw;
    FrameOutput fo = p.runFrame(f);
    double frameSeconds = fw.seconds();
    if (fo.sim.nonFinite) log(cat("warning: frame ", f, ": ", fo.sim.nonFinite, " guide vertices are NaN or Inf after the simulation"));
    if (opt.writeFiles) {
      char dirName[32];
      std::snprintf(dirName, sizeof dirName, "frame_%04u", f);
      fs::path dir = fs::path(res.outDir) / dirName;
      fs::create_directories(dir);
      std::vector<std::string> files;
      for (auto& b : fo.buffers) {
        std::string file = b.name + ".npy";
        writeNpy((dir / file).string(), b);
        files.push_back(file);
      }
      const ImageF& im = fo.image;
      writePngLinear((dir / "image.png").string(), im.width, im.height, im.rgb);
      writeNpyFloat((dir / "image.npy").string(), im.rgb, {size_t(im.height), size_t(im.width), 3});
      writeNpyFloat((dir / "depth.npy").string(), im.depth, {size_t(im.height), size_t(im.width)});
      writeNpyFloat((dir / "coverage.npy").string(), im.coverage, {size_t(im.height), size_t(im.width)});
      std::ofstream(dir / "manifest.json") << manifestJson(p, fo, files, limit.threads(), frameSeconds);
      res.frameDirs.push_back(dir.string());
    } else {
      res.frames.push_back(std::move(fo));
    }
    if (total.seconds() > 1.0 && (total.seconds() - lastReport > 0.5 || f + 1 == sc.frames)) {
      lastReport = total.seconds();
      double eta = total.seconds() / (f + 1) * (sc.frames - f - 1);
      log(cat("frame ", f + 1, "/", sc.frames, "  ", int(frameSeconds * 1000), " ms/frame  eta ", int(eta), " s"));
    }
  }
  res.stageTimes = p.stageTimes();
  res.peakRssBytes = peakRssBytes();
  res.seconds = total.seconds();
  return res;
}

}  // namespace hairref
