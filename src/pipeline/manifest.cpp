#include <gnu/libc-version.h>

#include <nlohmann/json.hpp>

#include "core/sha256.h"
#include "hairref/build_info.h"
#include "pipeline/pipeline.h"
#include "pipeline/sdk11_backend.h"

namespace hairref {

std::string manifestJson(const Pipeline& p, const FrameOutput& f, const std::vector<std::string>& files, int threads,
                         double frameSeconds) {
  using nlohmann::json;
  const Scene& sc = p.scene();
  const HairAsset& a = p.asset();
  json j;
  j["hairref_version"] = build::kVersion;
  j["scene"] = {{"path", sc.path}, {"name", sc.name}, {"sha256", sha256Hex(sc.text.data(), sc.text.size())},
                {"precision", sc.precision}, {"profile", sc.profile}, {"seed", sc.seed}, {"frames", sc.frames}};
  j["frame"] = f.frame;
  j["threads"] = threads;
  j["build"] = {{"compiler", build::kCompilerId}, {"flags", build::kFlags}, {"build_type", build::kBuildType},
                {"c_library", std::string("glibc ") + gnu_get_libc_version()}};
  j["embree"] = {{"config", f.render.embreeConfig}, {"isa", sc.render.embreeIsa}, {"scene_flags", "ROBUST"}};
  j["asset"] = {{"name", a.name}, {"source", a.source}, {"strands", a.strandCount()}, {"vertices", a.vertexCount()},
                {"obstacles", a.obstacles.size()}, {"meshes", a.meshes.size()}, {"triangulation", a.triangulationSource},
                {"notes", a.notes}};
  json stages = json::array();
  for (auto& s : p.stages()) stages.push_back({{"name", s.name}, {"params", s.params}, {"held_bytes", p.heldBytes(s.name)}});
  j["stages"] = stages;
  json bufs = json::array();
  for (size_t i = 0; i < f.buffers.size(); ++i) {
    const Buffer& b = f.buffers[i];
    json fields = json::array();
    for (auto& fl : b.layout.fields) fields.push_back({{"name", fl.name}, {"format", formatInfo(fl.format).name}, {"offset", fl.offset}});
    bufs.push_back({{"name", b.name}, {"stage", b.stage}, {"file", i < files.size() ? files[i] : ""}, {"count", b.count},
                    {"stride", b.layout.stride}, {"fields", fields}, {"bytes", b.bytes()},
                    {"sha256", sha256Hex(b.data.data(), b.data.size())}, {"indexed_by", b.indexedBy}, {"note", b.note}});
  }
  j["buffers"] = bufs;
  const ImageF& im = f.image;
  j["image"] = {{"width", im.width}, {"height", im.height}, {"png", "image.png"}, {"linear_rgb", "image.npy"},
                {"depth", "depth.npy"}, {"coverage", "coverage.npy"}, {"shadow", "shadow.npy"},
                {"exr", "image.exr (R, G, B, Z, coverage, shadow; float32)"},
                {"rgb_sha256", sha256Hex(im.rgb.data(), im.rgb.size() * sizeof(float))}};
  j["diagnostics"] = {{"sim", {{"max_rel_length_error", f.sim.maxRelLengthError}, {"rms_rel_length_error", f.sim.rmsRelLengthError},
                               {"max_penetration", f.sim.maxPenetration}, {"penetrating_vertices", f.sim.penetratingVertices},
                               {"collisions_resolved", f.sim.collisionsResolved}, {"degenerate", f.sim.degenerate},
                               {"non_finite", f.sim.nonFinite}, {"non_finite_frames", f.sim.nonFiniteFrames}, {"strands_reset", f.sim.strandsReset},
                               {"max_angle_error", f.sim.maxAngleError}, {"kinetic_energy", f.sim.kineticEnergy},
                               {"iterations_used", f.sim.iterationsUsed}, {"residual_stop", residualStopName(f.sim.residualStop)},
                               {"residual", f.sim.residual}, {"skipped_static", f.sim.skipped}}},
                      {"wind", {{"pressure_iterations", f.wind.pressureIterations}, {"pressure_residual", f.wind.pressureResidual},
                                {"max_divergence", f.wind.maxDivergence}, {"rms_divergence", f.wind.rmsDivergence},
                                {"solid_cells", f.wind.solidCells}, {"impulse_scale", f.wind.impulseScale}}},
                      {"tessellate", {{"degenerate_tangents", f.tess.degenerateTangents}}},
                      {"interpolate", {{"clump_strands", f.interp.clumpStrands}, {"multi_strands", f.interp.multiStrands},
                                       {"dropped", f.interp.dropped}, {"multi_vertices", f.interp.multiVertices},
                                       {"penetrating_before", f.interp.penetratingBefore},
                                       {"penetrating_after", f.interp.penetratingAfter}, {"lod_factor", f.interp.lodFactor}}},
                      {"render", {{"rays", f.render.rays}, {"hair_hits", f.render.hairHits}, {"mesh_hits", f.render.meshHits},
                                  {"ribbon_degenerate", f.ribbonDegenerate}}}};
  if (const Sdk11Backend* b = p.sdk11Backend()) {
    json passes = json::object();
    for (auto& [pass, where] : b->passes) passes[pass] = where;
    json gpu = {{"name", b->name}, {"passes", passes}, {"note", "passes not listed run on the CPU, fed with the backend's read-back buffers"}};
    for (auto& [k, v] : b->manifest) gpu[k] = v;
    if (b->deviceSeconds) {
      json dev = json::object();
      for (auto& [pass, sec] : b->deviceSeconds()) dev[pass] = sec;
      gpu["device_seconds_cumulative"] = dev;
    }
    j["backend"] = gpu;
  } else {
    j["backend"] = {{"name", "cpu"}};
  }
  json times = json::object();
  for (auto& t : p.stageTimes()) times[t.stage] = {{"seconds_total", t.seconds}, {"calls", t.calls}};
  j["timings"] = {{"frame_seconds", frameSeconds}, {"stages_cumulative", times}};
  j["peak_rss_bytes"] = peakRssBytes();
  return j.dump(2);
}

}  // namespace hairref
