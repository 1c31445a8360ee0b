#include "gpu/sdk11_vulkan.h"

#include <cfloat>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <fstream>

#include "core/error.h"
#include "core/sha256.h"
#include "sim/sdk11_fluid.h"

namespace hairref::gpu {

const std::vector<ShaderBug>& shaderBugs() {
  static const std::vector<ShaderBug> bugs = {
      {"ODD_BEFORE_EVEN", "UpdateParticlesSimulate", "the odd distance batch runs before the even one", "particlePositions"},
      {"COLLISION_SIGN", "UpdateParticlesSimulate", "the sphere push points inward", "particlePositions"},
      {"ROOT_FREE", "UpdateParticlesSimulate", "the second pinned vertex of each strand integrates as free", "particlePositions"},
      {"TIME_STEP", "UpdateParticlesSimulate", "TimeStep x 1.001 in the Verlet step", "particlePositions"},
      {"REST_LENGTH", "UpdateParticlesSimulate", "strand 10's fourth rest length 1% long", "particlePositions"},
      {"CATMULL_ROM", "TessellateGSBSplineSB", "the Catmull-Rom basis instead of the B-spline's", "g_TessellatedMasterStrand"},
      {"NO_GRAM_SCHMIDT", "TessellateVSBSplineSBCFs", "the frame's y axis not made orthogonal to x", "g_tessellatedCoordinateFrames"},
      {"NO_SHRINK", "voxelizeObstacles", "the spheres voxelized at full size, not 1/1.2", "Texture_Voxelized_Obstacles"},
      {"JACOBI_NO_BOUNDARY", "fluidJacobiSweep", "boundary neighbours at pressure 0, not the centre's", "RENDER_TARGET_PRESSURE"},
      {"ADVECT_FORWARD", "fluidAdvectVelocity", "the velocity traced forward (+dt v), not back", "RENDER_TARGET_PRESSURE"},
      {"CLUMP_RADIUS_FLIP", "InterpolateDSSingleStrand", "the clump radius tapers the wrong way (root and tip widths swapped)",
       "g_InterpolatedPositionAndWidth"},
      {"BARY_SWAP", "InterpolateDSMultiStrand", "two barycentric weights swapped", "g_InterpolatedPositionAndWidth"},
      {"COLLISION_THRESHOLD", "InterpolateDSMultiStrandCollisionsWithGS", "a vertex collides at any density above 0",
       "g_CollisionsTexture"},
      {"SHADOW_STRIP_WIDTH", "InterpolateGSDepthVS", "the strips twice as wide in the shadow map", "g_ShadowMap"},
      {"PRIMARY_SHIFT_SIGN", "RenderPS", "the primary highlight's tangent jitter shifts the other way", "image"},
  };
  return bugs;
}

namespace {

template <class T>
std::vector<uint8_t> bytesOf(const T* p, size_t count = 1) {
  std::vector<uint8_t> b(sizeof(T) * count);
  std::memcpy(b.data(), p, b.size());
  return b;
}
template <class V>
size_t bytes(const V& v) {
  return v.size() * sizeof(v[0]);
}

std::string shaderFolder(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv("HAIRREF_SHADER_DIR")) return env;
  return HAIRREF_SHADER_DIR;
}

using int4 = std::array<int, 4>;

// A copy with one element more when empty (a Vulkan buffer needs at least one).
template <class T>
std::vector<T> atLeastOne(const std::vector<T>& v) {
  return v.empty() ? std::vector<T>(1, T{}) : v;
}

// The interpolated hair in the DS's output layout (sdk11_interpolate.h): (P, width),
// (asfloat(ID), 1, tex, scalp u), (T, scalp v); one element at least.
void hairBuffers(const sdk11::InterpolatedHair& h, std::vector<Vec4f>* pw, std::vector<Vec4f>* idAlphaTex, std::vector<Vec4f>* tangent) {
  const size_t n = std::max<size_t>(h.vertices.size(), 1);
  pw->assign(n, Vec4f(0, 0, 0, 0));
  idAlphaTex->assign(n, Vec4f(0, 0, 0, 0));
  tangent->assign(n, Vec4f(0, 0, 0, 0));
  for (size_t i = 0; i < h.vertices.size(); ++i) {
    const sdk11::InterpolatedVertex& v = h.vertices[i];
    float bits;
    std::memcpy(&bits, &v.ID, sizeof bits);
    (*pw)[i] = Vec4f(v.Position, v.width);
    (*idAlphaTex)[i] = Vec4f(bits, 1.0f, v.tex, v.scalpTexcoords.x);
    (*tangent)[i] = Vec4f(v.Tangent, v.scalpTexcoords.y);
  }
}

// The passes of one run on one device, with the device time each has taken.
struct VulkanSdk11 {
  std::shared_ptr<Device> device;
  std::unique_ptr<ShaderRunner> simulate, position, frames, lengths, voxels;
  std::unique_ptr<ShaderRunner> fluidVoxels, advect, impulse, divergence, jacobi, project;  // the wind's passes
  std::unique_ptr<ShaderRunner> collide, single, multi;  // the interpolation's
  std::unique_ptr<ShaderRunner> shadow;                   // the shadow map's depth pass (graphics)
  std::unique_ptr<ShaderRunner> pcf;                      // ShadowPCF per hair vertex
  SpirvModule shadowVS, shadowPS;
  // The main pass: its five pipelines' modules and the runner (remade when the target changes).
  SpirvModule meshVS, meshPS, meshPSShadows, planeVS, planePS, hairVS, hairPS;
  std::unique_ptr<ShaderRunner> frame;
  int frameSize[3] = {0, 0, 0};
  // The textures and meshes the runner's static buffers were bound from (none: not yet).
  std::optional<std::array<const void*, 3>> frameTextures;
  std::optional<std::array<const void*, 2>> frameMeshes;
  int4 frameLevelCounts{};  // levels of HairSpecMap01..04 in the bound texel table

  std::map<std::string, std::string> shaderHashes;
  std::map<std::string, double> seconds;
  // The inputs the static buffers were last bound from (rebound when another comes).
  const void* simulateInputs = nullptr;
  const void* tessellationInputs = nullptr;
  const void* interpolationInputs = nullptr;
  bool haveWindImage = false;

  SpirvModule module(const std::string& dir, const std::string& entry, const std::string& bug) {
    const std::string file = bug.empty() ? entry + ".spv" : entry + "." + bug + ".spv";
    const std::string path = (std::filesystem::path(dir) / file).string();
    if (!std::filesystem::exists(path))
      throw Error(cat(path, ": no such shader (build the Vulkan side: bash scripts/build.sh with libvulkan-dev and glslang-tools "
                            "installed, or set HAIRREF_SHADER_DIR to the build's shaders folder)"));
    SpirvModule m = loadSpirv(path, true);
    shaderHashes[entry] = sha256Hex(m.words.data(), m.words.size() * 4);
    return m;
  }
  std::unique_ptr<ShaderRunner> load(const std::string& dir, const std::string& entry, const std::string& bug) {
    return std::make_unique<ShaderRunner>(device, module(dir, entry, bug), entry);
  }
  void timed(const std::string& pass, ShaderRunner& r, uint32_t gx, uint32_t gy = 1, uint32_t gz = 1) {
    const double wall = r.dispatch(gx, gy, gz);
    const double gpu = r.lastGpuSeconds();
    seconds[pass] += gpu >= 0 ? gpu : wall;
  }

  sdk11::SimulateDiagnostics updateParticlesSimulate(const sdk11::CbPerFrame& cb, const sdk11::CbOnceOnly& once,
                                                     sdk11::SimulateBuffers& b, const sdk11::VelocityTexture3D* wind) {
    ShaderRunner& r = *simulate;
    sdk11::checkStrandsFitGroups(b, "UpdateParticlesSimulate (Vulkan)");
    if (simulateInputs != &b) bindSimulateStatics(r, b);
    simulateInputs = &b;
    r.setBuffer("particlePositions", b.particlePositions.data(), bytes(b.particlePositions));
    r.setBuffer("previousParticlePositions", b.previousParticlePositions.data(), bytes(b.previousParticlePositions));
    r.setBuffer("g_coordinateFrames", b.g_coordinateFrames.data(), bytes(b.g_coordinateFrames));
    const uint32_t zero[4] = {0, 0, 0, 0};
    r.setBuffer("g_SimulateDiagnostics", zero, sizeof zero);
    r.setUniformMembers("cbPerFrame", perFrameMembers(cb));
    r.setUniformMembers("cbOnceOnly", onceOnlyMembers(once));
    if (cb.g_bApplyHorizontalForce && wind) {
      if (wind->width != wind->height || wind->width != wind->depth) throw Error("UpdateParticlesSimulate (Vulkan): the wind grid must be a cube");
      r.setBuffer("g_FluidVelocityTexture", wind->texels.data(), bytes(wind->texels));
      r.setUniformMembers("cbWind", {bytesOf(&wind->width)});
      haveWindImage = false;
    } else if (!haveWindImage) {  // the shader does not read it: g_bApplyHorizontalForce is 0
      const Vec4f none(0, 0, 0, 0);
      const int one = 1;
      r.setBuffer("g_FluidVelocityTexture", &none, sizeof none);
      r.setUniformMembers("cbWind", {bytesOf(&one)});
      haveWindImage = true;
    }
    timed("UpdateParticlesSimulate", r, b.strandCount());
    r.read("particlePositions", b.particlePositions.data(), bytes(b.particlePositions));
    r.read("previousParticlePositions", b.previousParticlePositions.data(), bytes(b.previousParticlePositions));
    r.read("g_coordinateFrames", b.g_coordinateFrames.data(), bytes(b.g_coordinateFrames));
    uint32_t counts[4];
    r.read("g_SimulateDiagnostics", counts, sizeof counts);
    sdk11::SimulateDiagnostics d;
    d.nonFinite = counts[0];
    d.sphereCentres = counts[1];
    d.cylinderAxes = counts[2];
    return d;
  }

  void tessellate(const sdk11::TessellationInput& in, const sdk11::SimulateBuffers& b, sdk11::TessellatedBuffers* out) {
    const uint32_t n = in.vertexCount();
    if (tessellationInputs != &in) {
      for (ShaderRunner* r : {position.get(), frames.get(), lengths.get()}) {
        r->setBuffer("g_TessellatedMasterStrandVBInitial", in.g_TessellatedMasterStrandVBInitial.data(), bytes(in.g_TessellatedMasterStrandVBInitial));
        r->setUniformMembers("Tessellation", {bytesOf(&n)});
      }
      lengths->setBuffer("g_LengthsToRoots", in.g_LengthsToRoots.data(), bytes(in.g_LengthsToRoots));
      tessellationInputs = &in;
    }
    out->g_TessellatedMasterStrand.resize(n);
    out->g_TessellatedTangents.resize(n);
    out->g_tessellatedCoordinateFrames.resize(3 * size_t(n));
    out->g_TessellatedLengthsToRoots.resize(n);
    const uint32_t groups = (n + 63) / 64;
    position->setBuffer("g_MasterStrandSB", b.particlePositions.data(), bytes(b.particlePositions));
    position->setBuffer("g_TessellatedMasterStrand", out->g_TessellatedMasterStrand.data(), bytes(out->g_TessellatedMasterStrand));
    position->setBuffer("g_TessellatedTangents", out->g_TessellatedTangents.data(), bytes(out->g_TessellatedTangents));
    timed("TessellateGSBSplineSB", *position, groups);
    position->read("g_TessellatedMasterStrand", out->g_TessellatedMasterStrand.data(), bytes(out->g_TessellatedMasterStrand));
    position->read("g_TessellatedTangents", out->g_TessellatedTangents.data(), bytes(out->g_TessellatedTangents));
    frames->setBuffer("g_coordinateFramesSB", b.g_coordinateFrames.data(), bytes(b.g_coordinateFrames));
    frames->setBuffer("g_TessellatedMasterStrand", out->g_TessellatedMasterStrand.data(), bytes(out->g_TessellatedMasterStrand));
    frames->setBuffer("g_tessellatedCoordinateFrames", out->g_tessellatedCoordinateFrames.data(), bytes(out->g_tessellatedCoordinateFrames));
    timed("TessellateVSBSplineSBCFs", *frames, groups);
    frames->read("g_tessellatedCoordinateFrames", out->g_tessellatedCoordinateFrames.data(), bytes(out->g_tessellatedCoordinateFrames));
    lengths->setBuffer("g_TessellatedLengthsToRoots", out->g_TessellatedLengthsToRoots.data(), bytes(out->g_TessellatedLengthsToRoots));
    timed("TessellateVSBSplineLengths", *lengths, groups);
    lengths->read("g_TessellatedLengthsToRoots", out->g_TessellatedLengthsToRoots.data(), bytes(out->g_TessellatedLengthsToRoots));
  }

  // One step of the wind's passes on the textures of f (the host logic stays in Fluid::step).
  void fluidStep(const sdk11::Fluid::PassArgs& a, sdk11::Fluid& f) {
    sdk11::Fluid::Textures t = f.textures();
    const sdk11::FluidParams& p = f.params();
    const int n = p.size, halfFloat = p.halfFloatStorage ? 1 : 0;
    const float invRho = 1.0f / p.rho;
    const Vec4f center(a.center, 0.0f), color(a.color, 0.0f);
    auto constants = [&](ShaderRunner& r, int direction) {
      r.setUniformMembers("Fluid", {bytesOf(&a.gridToWorld), bytesOf(a.implicits->CollisionSphereInverseTransformations.data(), sdk11::kMaxImplicits),
                                    bytesOf(a.implicits->CollisionCylinderInverseTransformations.data(), sdk11::kMaxImplicits),
                                    bytesOf(&a.implicits->g_NumSphereImplicits), bytesOf(&a.implicits->g_NumCylinderImplicits), bytesOf(&n),
                                    bytesOf(&halfFloat), bytesOf(&p.timestep), bytesOf(&invRho), bytesOf(&a.radius), bytesOf(&direction),
                                    bytesOf(&center), bytesOf(&color)});
    };
    const uint32_t gx = uint32_t((n + 31) / 32), gy = uint32_t(n), gz = uint32_t(n);
    constants(*fluidVoxels, 0);
    fluidVoxels->setBuffer("OBSTACLES", t.obstacles.data(), bytes(t.obstacles));
    timed("fluidVoxelizeObstacles", *fluidVoxels, gx, gy, gz);
    fluidVoxels->read("OBSTACLES", t.obstacles.data(), bytes(t.obstacles));
    constants(*advect, 0);
    advect->setBuffer("VELOCITY0", t.velocity0.data(), bytes(t.velocity0));
    advect->setBuffer("OBSTACLES", t.obstacles.data(), bytes(t.obstacles));
    advect->setBuffer("VELOCITY1", t.velocity1.data(), bytes(t.velocity1));
    timed("fluidAdvectVelocity", *advect, gx, gy, gz);
    advect->read("VELOCITY1", t.velocity1.data(), bytes(t.velocity1));
    constants(*impulse, 0);
    impulse->setBuffer("OBSTACLES", t.obstacles.data(), bytes(t.obstacles));
    impulse->setBuffer("VELOCITY1", t.velocity1.data(), bytes(t.velocity1));
    timed("fluidGaussianImpulse", *impulse, gx, gy, gz);
    impulse->read("VELOCITY1", t.velocity1.data(), bytes(t.velocity1));
    constants(*divergence, 0);
    divergence->setBuffer("VELOCITY1", t.velocity1.data(), bytes(t.velocity1));
    divergence->setBuffer("OBSTACLES", t.obstacles.data(), bytes(t.obstacles));
    divergence->setBuffer("DIVERGENCE", t.divergence.data(), bytes(t.divergence));
    timed("fluidDivergence", *divergence, gx, gy, gz);
    divergence->read("DIVERGENCE", t.divergence.data(), bytes(t.divergence));
    jacobi->setBuffer("OBSTACLES", t.obstacles.data(), bytes(t.obstacles));
    jacobi->setBuffer("DIVERGENCE", t.divergence.data(), bytes(t.divergence));
    jacobi->setBuffer("PRESSURE", t.pressure.data(), bytes(t.pressure));
    jacobi->setBuffer("TEMPSCALAR", t.tempScalar.data(), bytes(t.tempScalar));
    for (int it = 0; double(it) < double(p.jacobiIterations) / 2.0; ++it)  // Fluid::jacobi's rounds
      for (int direction = 0; direction < 2; ++direction) {
        constants(*jacobi, direction);
        timed("fluidJacobiSweep", *jacobi, gx, gy, gz);
      }
    jacobi->read("PRESSURE", t.pressure.data(), bytes(t.pressure));
    jacobi->read("TEMPSCALAR", t.tempScalar.data(), bytes(t.tempScalar));
    constants(*project, 0);
    project->setBuffer("VELOCITY1", t.velocity1.data(), bytes(t.velocity1));
    project->setBuffer("OBSTACLES", t.obstacles.data(), bytes(t.obstacles));
    project->setBuffer("PRESSURE", t.pressure.data(), bytes(t.pressure));
    project->setBuffer("VELOCITY0", t.velocity0.data(), bytes(t.velocity0));
    timed("fluidProject", *project, gx, gy, gz);
    project->read("VELOCITY0", t.velocity0.data(), bytes(t.velocity0));
  }

  // The interpolation twins' draw table entry (sdk11_interpolate.hlsli StrandDraw).
  struct GpuDraw {
    uint32_t patch;
    int32_t ID;
    uint32_t vertices, first;
    float collision;
    uint32_t column, pad0 = 0, pad1 = 0;
  };
  static void setIfUsed(ShaderRunner& r, const std::string& name, const void* data, size_t n) {
    if (r.has(name)) r.setBuffer(name, data, n);
  }
  void interpolationConstants(ShaderRunner& r, const sdk11::InterpolateConstants& k, const sdk11::StrandVariables& sv,
                              const Image8* map) {
    const int curly = k.doCurlyHair ? 1 : 0, lengthMax = int(sv.lengthMax);
    const int w = map ? map->width : 1, h = map ? map->height : 1;
    const float threshold = k.g_densityThreshold * 1.8f;
    r.setUniformMembers("Interpolate", {bytesOf(&k.WorldToGrid), bytesOf(&k.g_clumpWidth), bytesOf(&k.g_topWidth), bytesOf(&k.g_bottomWidth),
                                        bytesOf(&k.g_thinning), bytesOf(&k.g_lt), bytesOf(&k.g_lv), bytesOf(&k.g_fWidthHairsLOD),
                                        bytesOf(&k.g_maxLengthToRoot), bytesOf(&curly), bytesOf(&lengthMax), bytesOf(&w), bytesOf(&h),
                                        bytesOf(&threshold)});
  }
  // The static inputs, once: strand variables, the wisps and guides, the maps as float texels.
  void bindInterpolationStatics(const sdk11::TessellationInput& tin, const sdk11::StrandVariables& sv, const sdk11::InterpolationInput& in,
                                const Image8* clumpMap, const Image8* baryMap) {
    std::vector<std::array<int32_t, 2>> guides(tin.g_tessellatedMasterStrandRootIndex.size());
    for (uint32_t g = 0; g < guides.size(); ++g) guides[g] = {int32_t(tin.first(g)), int32_t(tin.count(g))};
    std::vector<std::array<uint32_t, 4>> indices;
    for (const auto& w : in.g_indices) indices.push_back({w[0], w[1], w[2], 0});
    std::vector<std::array<float, 4>> roots;
    for (const auto& r : in.g_MasterStrandRootIndices) roots.push_back({r[0], r[1], r[2], 0.0f});
    auto texels = [](const Image8* img) {  // sampleLinearWrap's texel values; a missing map is white
      if (!img) return std::vector<Vec4f>(1, Vec4f(1, 1, 1, 1));
      std::vector<Vec4f> t(size_t(img->width) * size_t(img->height));
      for (size_t i = 0; i < t.size(); ++i) {
        const uint8_t* p = &img->texels[i * size_t(img->channels)];
        const float r = float(p[0]) / 255.0f;
        t[i] = img->channels < 4 ? Vec4f(r, r, r, 1.0f) : Vec4f(r, float(p[1]) / 255.0f, float(p[2]) / 255.0f, float(p[3]) / 255.0f);
      }
      return t;
    };
    const std::vector<Vec4f> clump = texels(clumpMap), bary = texels(baryMap);
    for (ShaderRunner* r : {collide.get(), single.get(), multi.get()}) {
      setIfUsed(*r, "g_StrandCircularCoordinates", sv.g_StrandCircularCoordinates.data(), bytes(sv.g_StrandCircularCoordinates));
      setIfUsed(*r, "g_StrandCoordinates", sv.g_StrandCoordinates.data(), bytes(sv.g_StrandCoordinates));
      setIfUsed(*r, "g_strandDeviations", sv.g_strandDeviations.data(), bytes(sv.g_strandDeviations));
      setIfUsed(*r, "g_curlDeviations", sv.g_curlDeviations.data(), bytes(sv.g_curlDeviations));
      setIfUsed(*r, "g_StrandLengths", sv.g_StrandLengths.data(), bytes(sv.g_StrandLengths));
      setIfUsed(*r, "g_Attributes", in.g_Attributes.data(), bytes(in.g_Attributes));
      setIfUsed(*r, "g_Lengths", tin.g_Lengths.data(), bytes(tin.g_Lengths));
      setIfUsed(*r, "g_GuideVertices", guides.data(), bytes(guides));
      setIfUsed(*r, "g_indices", indices.data(), bytes(indices));
      setIfUsed(*r, "g_MasterStrandRootIndices", roots.data(), bytes(roots));
      setIfUsed(*r, "g_MasterStrandLengths", in.g_MasterStrandLengths.data(), bytes(in.g_MasterStrandLengths));
    }
    single->setBuffer("densityThicknessMap", clump.data(), bytes(clump));
    multi->setBuffer("densityThicknessMap", bary.data(), bytes(bary));
  }
  void bindTessellated(ShaderRunner& r, const sdk11::TessellatedBuffers& t) {
    setIfUsed(r, "g_TessellatedMasterStrand", t.g_TessellatedMasterStrand.data(), bytes(t.g_TessellatedMasterStrand));
    setIfUsed(r, "g_TessellatedTangents", t.g_TessellatedTangents.data(), bytes(t.g_TessellatedTangents));
    setIfUsed(r, "g_tessellatedCoordinateFrames", t.g_tessellatedCoordinateFrames.data(), bytes(t.g_tessellatedCoordinateFrames));
    setIfUsed(r, "g_TessellatedLengthsToRoots", t.g_TessellatedLengthsToRoots.data(), bytes(t.g_TessellatedLengthsToRoots));
  }
  static std::vector<GpuDraw> drawTable(const std::vector<sdk11::StrandDraw>& strands, const sdk11::InterpolatedHair& layout, bool multi,
                                        const sdk11::CollisionsTexture* collisions, uint32_t* base) {
    std::vector<GpuDraw> out;
    *base = UINT32_MAX;
    for (size_t s = 0; s < strands.size(); ++s) {
      const sdk11::StrandDraw& d = strands[s];
      if (d.multi != multi) continue;
      if (d.vertices > 128) throw Error(cat("interpolation (Vulkan): a strand of ", d.vertices, " vertices; a thread group holds 128"));
      if (*base == UINT32_MAX) *base = layout.offsets[s];
      out.push_back({d.patch, d.ID, d.vertices, layout.offsets[s] - *base,
                     collisions ? collisions->at(int(d.patch), d.column) : 0.0f, uint32_t(d.column)});
    }
    if (*base == UINT32_MAX) *base = 0;
    return out;
  }

  sdk11::CollisionsTexture renderCollisions(const sdk11::InterpolateConstants& k, const sdk11::TessellationInput& tin,
                                            const sdk11::TessellatedBuffers& t, const sdk11::StrandVariables& sv,
                                            const sdk11::InterpolationInput& in, const sdk11::ObstacleTexture& obstacles,
                                            const Image8* clumpMap, const Image8* baryMap) {
    if (interpolationInputs != &in) bindInterpolationStatics(tin, sv, in, clumpMap, baryMap);
    interpolationInputs = &in;
    sdk11::InterpolatedHair layout;
    const std::vector<sdk11::StrandDraw> strands = sdk11::layoutInterpolatedHair(k, tin, sv, in, &layout);
    uint32_t base = 0;
    const std::vector<GpuDraw> draws = drawTable(strands, layout, true, nullptr, &base);
    sdk11::CollisionsTexture ct;
    ct.wisps = int(in.g_indices.size());
    ct.texels.assign(size_t(ct.wisps) * sdk11::kMaxInterpolatedPerWisp, 1000.0f);
    ShaderRunner& r = *collide;
    interpolationConstants(r, k, sv, nullptr);
    bindTessellated(r, t);
    r.setBuffer("Texture_Voxelized_Obstacles", obstacles.texels.data(), bytes(obstacles.texels));
    r.setBuffer("g_CollisionsTexture", ct.texels.data(), bytes(ct.texels));
    if (!draws.empty()) {
      r.setBuffer("g_StrandDraws", draws.data(), bytes(draws));
      timed("InterpolateDSMultiStrandCollisionsWithGS", r, uint32_t(draws.size()));
      r.read("g_CollisionsTexture", ct.texels.data(), bytes(ct.texels));  // float bits, min-combined as unsigned
    }
    return ct;
  }

  void renderInterpolatedHair(const sdk11::InterpolateConstants& k, const sdk11::TessellationInput& tin, const sdk11::TessellatedBuffers& t,
                              const sdk11::StrandVariables& sv, const sdk11::InterpolationInput& in,
                              const sdk11::CollisionsTexture& collisions, const Image8* clumpMap, const Image8* baryMap,
                              sdk11::InterpolatedHair* out) {
    if (interpolationInputs != &in) bindInterpolationStatics(tin, sv, in, clumpMap, baryMap);
    interpolationInputs = &in;
    const std::vector<sdk11::StrandDraw> strands = sdk11::layoutInterpolatedHair(k, tin, sv, in, out);
    std::vector<Vec4f> pw, ia, tg;
    auto pass = [&](ShaderRunner& r, bool isMulti, const Image8* map, const char* name) {
      uint32_t base = 0;
      const std::vector<GpuDraw> draws = drawTable(strands, *out, isMulti, isMulti ? &collisions : nullptr, &base);
      if (draws.empty()) return;
      const size_t n = draws.back().first + draws.back().vertices;
      pw.assign(n, Vec4f(0, 0, 0, 0));
      ia = pw;
      tg = pw;
      interpolationConstants(r, k, sv, map);
      bindTessellated(r, t);
      r.setBuffer("g_StrandDraws", draws.data(), bytes(draws));
      r.setBuffer("g_InterpolatedPositionAndWidth", pw.data(), bytes(pw));
      r.setBuffer("g_InterpolatedIdAlphaTex", ia.data(), bytes(ia));
      r.setBuffer("g_InterpolatedTangent", tg.data(), bytes(tg));
      timed(name, r, uint32_t(draws.size()));
      r.read("g_InterpolatedPositionAndWidth", pw.data(), bytes(pw));
      r.read("g_InterpolatedIdAlphaTex", ia.data(), bytes(ia));
      r.read("g_InterpolatedTangent", tg.data(), bytes(tg));
      for (size_t i = 0; i < n; ++i) {
        sdk11::InterpolatedVertex& v = out->vertices[base + i];
        v.Position = pw[i].xyz();
        v.width = pw[i].w;
        std::memcpy(&v.ID, &ia[i].x, sizeof v.ID);
        v.tex = ia[i].z;
        v.scalpTexcoords = Vec2f(ia[i].w, tg[i].w);
        v.Tangent = tg[i].xyz();
      }
    };
    pass(*multi, true, baryMap, "InterpolateDSMultiStrand");
    pass(*single, false, clumpMap, "InterpolateDSSingleStrand");
  }

  void shadowMapPass(const sdk11::Sdk11ShadowPass& p, std::vector<float>* map, std::vector<float>* vertexShadow) {
    if (!shadow || shadowSize != p.size) {
      DrawPipeline depth{&shadowVS, "InterpolateGSDepthVS", &shadowPS, "RenderDepthPSSmall"};
      shadow = std::make_unique<ShaderRunner>(device, std::vector<DrawPipeline>{depth}, TargetDesc{p.size, p.size, 1, {TargetFormat::kR32F}});
      shadowSize = p.size;
    }
    const sdk11::InterpolatedHair& h = *p.hair;
    std::vector<Vec4f> pw, id, tangent;
    hairBuffers(h, &pw, &id, &tangent);
    std::vector<Vec4f> face;
    if (p.face)
      for (const auto& tri : p.face->triangles)
        for (uint32_t k : tri) face.push_back(Vec4f(p.face->positions[k], 1.0f));
    const uint32_t faceVertices = uint32_t(face.size());
    if (face.empty()) face.push_back(Vec4f(0, 0, 0, 0));  // a buffer must have something
    const uint32_t segments = uint32_t(p.segments->size());
    const std::vector<uint32_t> seg = atLeastOne(*p.segments);
    ShaderRunner& r = *shadow;
    const Vec4f center(p.light.lightCenter, 0.0f);
    r.setUniformMembers("ShadowPass", {bytesOf(&p.hairToLightWorld), bytesOf(&p.totalTransform), bytesOf(&p.light.mLightViewProj),
                                       bytesOf(&p.light.mLightView), bytesOf(&center), bytesOf(&segments)});
    r.setBuffer("g_Segments", seg.data(), bytes(seg));
    r.setBuffer("g_InterpolatedPositionAndWidth", pw.data(), bytes(pw));
    r.setBuffer("g_InterpolatedIdAlphaTex", id.data(), bytes(id));
    r.setBuffer("g_StrandSizes", p.vars->g_StrandSizes.data(), bytes(p.vars->g_StrandSizes));
    r.setBuffer("g_FacePositions", face.data(), bytes(face));
    const double wall = r.draw({{0, 0, 6 * segments + faceVertices}}, {{FLT_MAX, 0, 0, 0}});
    seconds["InterpolateGSDepthVS+RenderDepthPSSmall"] += r.lastGpuSeconds() >= 0 ? r.lastGpuSeconds() : wall;
    map->assign(size_t(p.size) * size_t(p.size), 0.0f);
    r.readTarget(0, map->data());
    // ShadowPCF per vertex.
    const int size = p.size;
    const uint32_t n = uint32_t(h.vertices.size());
    vertexShadow->assign(n, 0.0f);
    if (n == 0) return;
    pcf->setUniformMembers("ShadowPCFConstants", {bytesOf(&p.hairToLightWorld), bytesOf(&p.light.mLightViewProjClip2Tex),
                                                  bytesOf(&p.light.mLightView), bytesOf(&size), bytesOf(&n)});
    pcf->setBuffer("g_InterpolatedPositionAndWidth", pw.data(), bytes(pw));
    pcf->setBuffer("g_ShadowMap", map->data(), bytes(*map));
    pcf->setBuffer("g_HairVertexShadow", vertexShadow->data(), bytes(*vertexShadow));
    timed("ShadowPCF", *pcf, (n + 63) / 64);
    pcf->read("g_HairVertexShadow", vertexShadow->data(), bytes(*vertexShadow));
  }
  int shadowSize = 0;

  // The main pass (render/sdk11_render.cpp's, in its order): the face and scalp into depth,
  // the floor, the face and the scalp at depth Equal, the hair strips; 8x MSAA, resolved.
  void mainPass(const sdk11::Sdk11MainPass& m, std::vector<std::array<uint8_t, 4>>* pixels, std::vector<float>* coverage) {
    const sdk11::Sdk11RenderParams& p = *m.params;
    if (!frame || frameSize[0] != p.width || frameSize[1] != p.height || frameSize[2] != p.samples) {
      const std::vector<DrawPipeline> pipes = {
          {&meshVS, "MeshVS", &meshPS, "MeshPS", false, true, false},                  // 0 RenderMeshDepthPass
          {&planeVS, "VSDrawPlane", &planePS, "PSDrawPlane", false, true, true},       // 1 the floor
          {&meshVS, "MeshVS", &meshPSShadows, "MeshPSShadows", true, false, true},     // 2 the face, Equal
          {&meshVS, "MeshVS", &meshPS, "MeshPS", true, false, true},                   // 3 the scalp, Equal
          {&hairVS, "InterpolateGSVS", &hairPS, "RenderPS", false, true, true}};       // 4 the hair
      frame = std::make_unique<ShaderRunner>(device, pipes, TargetDesc{p.width, p.height, p.samples, {TargetFormat::kRGBA8, TargetFormat::kR32F}});
      frameSize[0] = p.width;
      frameSize[1] = p.height;
      frameSize[2] = p.samples;
      frameTextures.reset();
      frameMeshes.reset();
    }
    ShaderRunner& r = *frame;
    const std::array<const void*, 3> textures = {m.textures->hairTexture, m.textures->specularNoise, m.textures->hairSpecMaps};
    if (frameTextures != textures) frameLevelCounts = bindFrameTextures(r, *m.textures);
    frameTextures = textures;
    // The meshes, face then scalp, three vertices per triangle (object space: bound once).
    const uint32_t faceVertices = m.face ? uint32_t(3 * m.face->triangles.size()) : 0;
    const uint32_t scalpVertices = m.scalp ? uint32_t(3 * m.scalp->triangles.size()) : 0;
    const std::array<const void*, 2> meshes = {m.face, m.scalp};
    if (frameMeshes != meshes) {
      std::vector<Vec4f> pos, nrm;
      for (const TriMesh* mesh : {m.face, m.scalp}) {
        if (!mesh) continue;
        for (const auto& tri : mesh->triangles)
          for (uint32_t idx : tri) {
            const Vec3f n = mesh->normals.empty() ? Vec3f(0, 0, 1) : sdk11::normalize3(mesh->normals[idx]);
            const Vec2f uv = mesh->uvs.empty() ? Vec2f{0, 0} : mesh->uvs[idx];
            pos.push_back(Vec4f(mesh->positions[idx], uv.x));
            nrm.push_back(Vec4f(n, uv.y));
          }
      }
      pos = atLeastOne(pos);
      nrm = atLeastOne(nrm);
      r.setBuffer("g_MeshPositions", pos.data(), bytes(pos));
      r.setBuffer("g_MeshNormals", nrm.data(), bytes(nrm));
      frameMeshes = meshes;
    }
    std::vector<Vec4f> plane;
    for (const Vec3f& c : m.floorVertices) plane.push_back(Vec4f(c, 1.0f));
    r.setBuffer("g_PlaneCorners", plane.data(), bytes(plane));
    // The hair.
    std::vector<Vec4f> pw, id, tangent;
    hairBuffers(*m.hair, &pw, &id, &tangent);
    const std::vector<uint32_t> seg = atLeastOne(*m.segments);
    r.setBuffer("g_Segments", seg.data(), bytes(seg));
    r.setBuffer("g_InterpolatedPositionAndWidth", pw.data(), bytes(pw));
    r.setBuffer("g_InterpolatedIdAlphaTex", id.data(), bytes(id));
    r.setBuffer("g_InterpolatedTangent", tangent.data(), bytes(tangent));
    r.setBuffer("g_StrandSizes", m.vars->g_StrandSizes.data(), bytes(m.vars->g_StrandSizes));
    r.setBuffer("g_TangentJitter", m.vars->g_TangentJitter.data(), bytes(m.vars->g_TangentJitter));
    const std::vector<float> shadow = atLeastOne(*m.hairShadow);
    r.setBuffer("g_HairVertexShadow", shadow.data(), bytes(shadow));
    r.setBuffer("g_ShadowMap", m.shadowMap->data(), bytes(*m.shadowMap));
    const sdk11::HairShadingParameters& sh = *m.shading;
    const Vec4f eye(m.eyeHair, 0), view(m.viewVector, 0), lightHair(m.lightDirHair, 0), lightDir(m.light.vLightDir, 0),
        lightPos(m.lightPos, 0), spec(sh.specColor[0], sh.specColor[1], sh.specColor[2], sh.specColor[3]),
        ks(sh.ksP, sh.ksS, sh.kd, sh.ka), powers(sh.specPowerPrimary, sh.specPowerSecondary, sh.ksP_sparkles, sh.specPowerPrimarySparkles);
    const int shadows = p.shadows ? 1 : 0, mapSize = p.shadowMapSize;
    const uint32_t segments = uint32_t(m.segments->size());  // six vertices each
    r.setUniformMembers("FramePass", {bytesOf(&m.viewProj), bytesOf(&m.faceViewProj), bytesOf(&m.totalTransform), bytesOf(&m.light.mLightView),
                                      bytesOf(&m.light.mLightViewProjClip2Tex), bytesOf(&eye), bytesOf(&view), bytesOf(&lightHair),
                                      bytesOf(&lightDir), bytesOf(&lightPos), bytesOf(&spec), bytesOf(&ks), bytesOf(&powers),
                                      bytesOf(&frameLevelCounts), bytesOf(&shadows), bytesOf(&mapSize)});
    const double wall = r.draw({{0, 0, faceVertices + scalpVertices},
                                {1, 0, m.floor ? 6u : 0u},
                                {2, 0, faceVertices},
                                {3, faceVertices, scalpVertices},
                                {4, 0, 6 * segments}},
                               {{0.3176f, 0.3176f, 0.3176f, 0.0f}, {0, 0, 0, 0}});
    seconds["MainPass"] += r.lastGpuSeconds() >= 0 ? r.lastGpuSeconds() : wall;
    const size_t n = size_t(p.width) * size_t(p.height);
    pixels->resize(n);
    coverage->resize(n);
    r.readTarget(0, pixels->data());
    r.readTarget(1, coverage->data());
  }

  // The textures RenderPS and MeshPS read, as float4 texels (byte / 255, one channel read
  // as grey with alpha 1: sampleLinearWrap's rule) with a table of (offset, width, height).
  // Returns the spec maps' level counts (0: white).
  static int4 bindFrameTextures(ShaderRunner& r, const sdk11::Sdk11Textures& t) {
    std::vector<Vec4f> texels;
    std::vector<int4> table(2 + 16 * 4, int4{0, 0, 0, 0});
    int4 levelCounts{0, 0, 0, 0};
    auto add = [&](size_t entry, const Image8* img) {
      if (!img || img->width == 0) return;
      table[entry] = {int(texels.size()), img->width, img->height, 0};
      const int C = img->channels;
      for (size_t k = 0; k < size_t(img->width) * size_t(img->height); ++k) {
        const uint8_t* b = &img->texels[k * size_t(C)];
        const float v = float(b[0]) / 255.0f;
        texels.push_back(C < 4 ? Vec4f(v, v, v, 1.0f) : Vec4f(v, float(b[1]) / 255.0f, float(b[2]) / 255.0f, float(b[3]) / 255.0f));
      }
    };
    add(0, t.hairTexture);
    add(1, t.specularNoise);
    if (t.hairSpecMaps)
      for (size_t m = 0; m < 4; ++m) {
        const auto& levels = (*t.hairSpecMaps)[m];
        if (levels.size() > 16) throw Error(cat("RenderPS (Vulkan): HairSpecMap0", m + 1, " has ", levels.size(), " levels; 16 at most"));
        for (size_t l = 0; l < levels.size(); ++l) add(2 + 16 * m + l, &levels[l]);
        levelCounts[m] = int(levels.size());
      }
    texels = atLeastOne(texels);
    r.setBuffer("g_Texels", texels.data(), bytes(texels));
    r.setBuffer("g_TextureLevels", table.data(), bytes(table));
    return levelCounts;
  }

  sdk11::ObstacleTexture voxelizeObstacles(const sdk11::CbOnceOnly& cb, const std::vector<sdk11::Implicit>& implicits,
                                           const sdk11::Float4x4& gridToWorld, float densityThreshold) {
    // The tags as bit masks, by kind in file order (the CPU pass's sphere/cylinder/noMove flags).
    uint32_t tags[3] = {0, 0, 0};
    int counts[3] = {0, 0, 0};
    for (const sdk11::Implicit& im : implicits) {
      const int kind = im.type == sdk11::Implicit::Type::kSphere ? 0 : im.type == sdk11::Implicit::Type::kCylinder ? 1 : 2;
      if (im.barycentricObstacle) tags[kind] |= 1u << counts[kind];
      ++counts[kind];
    }
    const float inside = sdk11::roundToHalf(densityThreshold * 2 + 0.0001f);
    sdk11::ObstacleTexture o;
    const int n = sdk11::ObstacleTexture::kSize;
    o.texels.assign(size_t(n) * n * n, 0.0f);
    ShaderRunner& r = *voxels;
    r.setBuffer("Texture_Voxelized_Obstacles", o.texels.data(), bytes(o.texels));
    r.setUniformMembers("Obstacles", {bytesOf(&gridToWorld), bytesOf(cb.CollisionSphereInverseTransformations.data(), sdk11::kMaxImplicits),
                                      bytesOf(cb.CollisionCylinderInverseTransformations.data(), sdk11::kMaxImplicits),
                                      bytesOf(&cb.SphereNoMoveImplicitInverseTransform[0]), bytesOf(&cb.g_NumSphereImplicits),
                                      bytesOf(&cb.g_NumCylinderImplicits), bytesOf(&cb.g_NumSphereNoMoveImplicits),
                                      bytesOf(&tags[0]), bytesOf(&tags[1]), bytesOf(&tags[2]), bytesOf(&inside)});
    timed("voxelizeObstacles", r, 1, uint32_t(n), uint32_t(n));
    r.read("Texture_Voxelized_Obstacles", o.texels.data(), bytes(o.texels));
    return o;
  }
};

}  // namespace

std::vector<std::vector<uint8_t>> perFrameMembers(const sdk11::CbPerFrame& c) {
  return {bytesOf(&c.additionalTransformation), bytesOf(&c.RootTransformation),
          bytesOf(&c.currentHairTransformation), bytesOf(&c.WorldToGrid), bytesOf(&c.g_bApplyHorizontalForce),
          bytesOf(&c.g_bAddGravity), bytesOf(&c.g_numConstraintIterations), bytesOf(&c.g_numCFIterations),
          bytesOf(&c.g_angularStiffness), bytesOf(&c.g_gravityStrength), bytesOf(&c.TimeStep), bytesOf(&c.g_integrate),
          bytesOf(&c.g_bApplyAdditionalTransform), bytesOf(&c.g_restoreToDefault), bytesOf(&c.g_blendAxis),
          bytesOf(&c.g_addAngularForces)};
}

std::vector<std::vector<uint8_t>> onceOnlyMembers(const sdk11::CbOnceOnly& c) {
  const int padding = 0;
  const size_t k = sdk11::kMaxImplicits;
  return {bytesOf(&c.g_NumSphereImplicits), bytesOf(&c.g_NumCylinderImplicits), bytesOf(&c.g_NumSphereNoMoveImplicits),
          bytesOf(&padding), bytesOf(c.CollisionSphereTransformations.data(), k),
          bytesOf(c.CollisionSphereInverseTransformations.data(), k), bytesOf(c.CollisionCylinderTransformations.data(), k),
          bytesOf(c.CollisionCylinderInverseTransformations.data(), k), bytesOf(c.SphereNoMoveImplicitInverseTransform.data(), k)};
}

void bindSimulateStatics(ShaderRunner& r, const sdk11::SimulateBuffers& b) {
  r.setTexelBuffer("g_SimulationStrandOffsets", b.g_SimulationStrandOffsets.data(), bytes(b.g_SimulationStrandOffsets), 0);
  r.setTexelBuffer("particleDistanceConstraintLengths", b.particleDistanceConstraintLengths.data(), bytes(b.particleDistanceConstraintLengths), 1);
  r.setTexelBuffer("g_stiffness", b.g_stiffness.data(), bytes(b.g_stiffness), 1);
  r.setTexelBuffer("g_OriginalMasterStrand", b.g_OriginalMasterStrand.data(), bytes(b.g_OriginalMasterStrand), 4);
  r.setTexelBuffer("particleAngularLengthAndStiffness", b.particleAngularLengthAndStiffness.data(), bytes(b.particleAngularLengthAndStiffness), 2);
  std::vector<Vec4f> ov4(b.g_OriginalVectors.size());
  for (size_t i = 0; i < ov4.size(); ++i) ov4[i] = Vec4f(b.g_OriginalVectors[i], 0.0f);  // float3 read through an RGBA32 view
  r.setTexelBuffer("g_OriginalVectors", ov4.data(), bytes(ov4), 4);
}

std::shared_ptr<Sdk11Backend> makeVulkanSdk11Backend(const Scene& sc, const VulkanOptions& opt) {
  if (sc.sim.profile != SimProfile::kSdk11)
    throw Error(cat(sc.path, ": --backend vulkan runs the sdk11 profile's shaders; this scene's profile is '", sc.profile,
                    "' (use a scene with [sim] profile = \"sdk11\", e.g. data/scenes/nvidia-longhair-sdk11.toml)"));
  const sdk11::SimulateFixes& fx = sc.sim.sdk11.fixes;
  if (fx.sphereCentre || fx.cylinderAxis || fx.frameAngle || fx.filterFractionBits)
    throw Error(cat(sc.path, ": the Vulkan shaders are the SDK's rules; they have none of hairref's fixes (sim.sdk11 fix_*: turn them off)"));
  const ShaderBug* bug = nullptr;
  if (!opt.bug.empty()) {
    std::string names;
    for (const ShaderBug& b : shaderBugs()) {
      if (b.name == opt.bug) bug = &b;
      names += cat(names.empty() ? "" : ", ", b.name);
    }
    if (!bug) throw Error(cat("unknown shader bug '", opt.bug, "' (there are: ", names, ")"));
  }
  auto v = std::make_shared<VulkanSdk11>();
  v->device = Device::open(opt.device);
  const std::string dir = shaderFolder(opt.shaderDir);
  auto variant = [&](const std::string& entry) { return bug && bug->entry == entry ? bug->name : std::string(); };
  v->simulate = v->load(dir, "UpdateParticlesSimulate", variant("UpdateParticlesSimulate"));
  v->position = v->load(dir, "TessellateGSBSplineSB", variant("TessellateGSBSplineSB"));
  v->frames = v->load(dir, "TessellateVSBSplineSBCFs", variant("TessellateVSBSplineSBCFs"));
  v->lengths = v->load(dir, "TessellateVSBSplineLengths", variant("TessellateVSBSplineLengths"));
  v->voxels = v->load(dir, "voxelizeObstacles", variant("voxelizeObstacles"));
  v->fluidVoxels = v->load(dir, "fluidVoxelizeObstacles", variant("fluidVoxelizeObstacles"));
  v->advect = v->load(dir, "fluidAdvectVelocity", variant("fluidAdvectVelocity"));
  v->impulse = v->load(dir, "fluidGaussianImpulse", variant("fluidGaussianImpulse"));
  v->divergence = v->load(dir, "fluidDivergence", variant("fluidDivergence"));
  v->jacobi = v->load(dir, "fluidJacobiSweep", variant("fluidJacobiSweep"));
  v->project = v->load(dir, "fluidProject", variant("fluidProject"));
  v->collide = v->load(dir, "InterpolateDSMultiStrandCollisionsWithGS", variant("InterpolateDSMultiStrandCollisionsWithGS"));
  v->single = v->load(dir, "InterpolateDSSingleStrand", variant("InterpolateDSSingleStrand"));
  v->multi = v->load(dir, "InterpolateDSMultiStrand", variant("InterpolateDSMultiStrand"));
  v->shadowVS = v->module(dir, "InterpolateGSDepthVS", variant("InterpolateGSDepthVS"));
  v->shadowPS = v->module(dir, "RenderDepthPSSmall", "");
  v->pcf = v->load(dir, "ShadowPCF", variant("ShadowPCF"));
  v->meshVS = v->module(dir, "MeshVS", "");
  v->meshPS = v->module(dir, "MeshPS", "");
  v->meshPSShadows = v->module(dir, "MeshPSShadows", "");
  v->planeVS = v->module(dir, "VSDrawPlane", "");
  v->planePS = v->module(dir, "PSDrawPlane", "");
  v->hairVS = v->module(dir, "InterpolateGSVS", "");
  v->hairPS = v->module(dir, "RenderPS", variant("RenderPS"));

  auto b = std::make_shared<Sdk11Backend>();
  b->name = "vulkan";
  const DeviceInfo& di = v->device->info();
  b->manifest = {{"device", di.name}, {"driver", di.driver}, {"vulkan_api", di.api}, {"device_index", cat(di.index)},
                 {"vendor_id", cat("0x", std::hex, di.vendorId)}, {"shader_dir", dir}, {"injected_bug", bug ? bug->name : "none"}};
  for (auto& [entry, hash] : v->shaderHashes) b->manifest["spirv_sha256." + entry] = hash;
  for (auto& [entry, hash] : v->shaderHashes) b->passes[entry] = "vulkan";  // every module loaded is a pass it runs
  b->updateParticlesSimulate = [v](const sdk11::CbPerFrame& cb, const sdk11::CbOnceOnly& once, sdk11::SimulateBuffers& buf,
                                   const sdk11::VelocityTexture3D* wind) { return v->updateParticlesSimulate(cb, once, buf, wind); };
  b->fluidPasses = [v](const sdk11::Fluid::PassArgs& a, sdk11::Fluid& f) { v->fluidStep(a, f); };
  b->tessellate = [v](const sdk11::TessellationInput& in, const sdk11::SimulateBuffers& buf, sdk11::TessellatedBuffers* out) {
    v->tessellate(in, buf, out);
  };
  b->voxelizeObstacles = [v](const sdk11::CbOnceOnly& cb, const std::vector<sdk11::Implicit>& im, const sdk11::Float4x4& g, float t) {
    return v->voxelizeObstacles(cb, im, g, t);
  };
  b->renderCollisions = [v](const sdk11::InterpolateConstants& k, const sdk11::TessellationInput& tin, const sdk11::TessellatedBuffers& t,
                            const sdk11::StrandVariables& sv, const sdk11::InterpolationInput& in, const sdk11::ObstacleTexture& o,
                            const Image8* clump, const Image8* bary) { return v->renderCollisions(k, tin, t, sv, in, o, clump, bary); };
  b->renderInterpolatedHair = [v](const sdk11::InterpolateConstants& k, const sdk11::TessellationInput& tin, const sdk11::TessellatedBuffers& t,
                                  const sdk11::StrandVariables& sv, const sdk11::InterpolationInput& in, const sdk11::CollisionsTexture& c,
                                  const Image8* clump, const Image8* bary, sdk11::InterpolatedHair* out) {
    v->renderInterpolatedHair(k, tin, t, sv, in, c, clump, bary, out);
  };
  b->shadowMapPass = [v](const sdk11::Sdk11ShadowPass& p, std::vector<float>* map, std::vector<float>* vertexShadow) {
    v->shadowMapPass(p, map, vertexShadow);
  };
  // The main pass needs the scene's MSAA sample count on the device (lavapipe has 1 and 4).
  const int samples = sc.sdk11Render.samples;
  if (di.sampleCounts & uint32_t(samples)) {
    b->manifest["main_pass"] = cat("vulkan, ", samples, "x MSAA");
    b->mainPass = [v](const sdk11::Sdk11MainPass& m, std::vector<std::array<uint8_t, 4>>* pixels, std::vector<float>* coverage) {
      v->mainPass(m, pixels, coverage);
    };
  } else {
    for (const char* entry : {"MeshVS", "MeshPS", "MeshPSShadows", "VSDrawPlane", "PSDrawPlane", "InterpolateGSVS", "RenderPS"})
      b->passes[entry] = "cpu";
    b->manifest["main_pass"] = cat("cpu: ", di.name, " cannot draw with ", samples, " samples (render.samples = 4 runs it on the device)");
  }
  b->deviceSeconds = [v] { return v->seconds; };
  return b;
}

}  // namespace hairref::gpu
