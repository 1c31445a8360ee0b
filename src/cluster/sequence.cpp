#include "cluster/sequence.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/parallel.h"
#include "core/sha256.h"
#include "pipeline/pipeline.h"

namespace hairref {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string frameName(uint32_t f) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%04u", f);
  return name;
}
std::string chunkName(size_t i) {
  char name[32];
  std::snprintf(name, sizeof name, "%03zu", i);
  return name;
}

Scene loadPlanScene(const SequencePlan& p, uint32_t frames) {
  SceneOverrides ov;
  ov.assetsDir = p.assetsDir;
  ov.set = p.set;
  ov.frames = frames;
  return loadScene(p.scenePath, ov);
}

// The buffers that hold a frame's simulation state (what --one-step-from seeds from).
std::vector<std::string> stateBuffers(const Scene& sc) {
  if (sc.sim.profile != SimProfile::kSdk11) return {"g_HairVertexPositions", "g_HairVertexPositionsPrev"};
  std::vector<std::string> b{"particlePositions", "previousParticlePositions", "g_coordinateFrames"};
  if (sc.sim.sdk11.g_applyHForce) {
    b.push_back("g_FluidVelocityTexture");
    b.push_back("RENDER_TARGET_PRESSURE");
  }
  return b;
}

std::string fileSha256(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw Error(cat(p.string(), ": cannot read"));
  Sha256 h;
  char buf[1 << 16];
  while (f) {
    f.read(buf, sizeof buf);
    h.update(buf, size_t(f.gcount()));
  }
  return h.hexDigest();
}

json readJson(const fs::path& p) {
  std::ifstream f(p);
  if (!f) fail(p.string(), "", "cannot open");
  try {
    return json::parse(f);
  } catch (const json::exception& e) {
    fail(p.string(), "", cat("JSON: ", e.what()));
  }
}
void writeJson(const fs::path& p, const json& j) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream f(tmp);
    if (!f) fail(tmp.string(), "", "cannot open for writing");
    f << j.dump(1) << "\n";
    if (!f) fail(tmp.string(), "", "write failed (disk full?)");
  }
  fs::rename(tmp, p);  // a reader never sees half a file
}

json planJson(const SequencePlan& p) {
  json chunks = json::array();
  for (auto& [a, b] : p.chunks) chunks.push_back({a, b});
  return {{"scene", p.scenePath}, {"assets", p.assetsDir}, {"set", p.set},   {"first", p.first},
          {"end", p.end},         {"chunks", chunks},       {"threads", p.threads}, {"scene_name", p.sceneName}};
}

fs::path chunkDir(const SequencePlan& p, size_t i) { return fs::path(p.dir) / "chunks" / chunkName(i); }

RunOptions taskOptions(const SequencePlan& p, bool quiet) {
  RunOptions opt;
  opt.threads = taskThreads(p.threads);
  opt.quiet = quiet;
  opt.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  return opt;
}

}  // namespace

SequencePlan planSequence(const std::string& dir, const std::string& scenePath, const std::string& assetsDir,
                          const std::vector<std::string>& set, uint32_t first, uint32_t end, uint32_t chunkFrames,
                          int threads) {
  if (end <= first) throw Error(cat("sequence: --frames ", first, ":", end, " is empty (frames A:B run A, ..., B - 1)"));
  if (chunkFrames == 0) throw Error("sequence: --chunk-frames must be at least 1");
  SequencePlan p;
  p.dir = fs::absolute(dir).lexically_normal().string();
  p.scenePath = fs::absolute(scenePath).lexically_normal().string();
  p.assetsDir = assetsDir.empty() ? "" : fs::absolute(assetsDir).lexically_normal().string();
  p.set = set;
  p.first = first;
  p.end = end;
  p.threads = threads;
  const Scene sc = loadPlanScene(p, end);
  if (sc.sim.profile != SimProfile::kSdk11 && sc.sim.wind)
    throw Error(cat(scenePath, ": effects.wind: the ", sc.profile, " profile's wind grid is not part of the stored state, so ",
                    "chunks would not match an uninterrupted run; turn it off (--set effects.wind=false) or use 'hairref run'"));
  p.sceneName = sc.name;
  for (uint32_t a = first; a < end; a += chunkFrames) p.chunks.push_back({a, std::min(end, a + chunkFrames)});
  fs::create_directories(p.dir);
  const fs::path planFile = fs::path(p.dir) / "sequence.json";
  // Threads per task change no bit, so a rerun may choose others; everything else must match.
  auto identity = [](json j) {
    j.erase("threads");
    return j;
  };
  if (fs::exists(planFile) && identity(readJson(planFile)) != identity(planJson(p)))
    throw Error(cat(planFile.string(), ": this folder holds another sequence's plan (scene, frames, chunks or overrides "
                    "differ); use a new --out folder or remove it"));
  writeJson(planFile, planJson(p));
  return p;
}

SequencePlan readSequencePlan(const std::string& dir) {
  const fs::path f = fs::path(dir) / "sequence.json";
  if (!fs::exists(f))
    throw Error(cat(dir, ": no sequence plan here (sequence.json); plan one with 'hairref sequence SCENE --frames A:B --out ", dir, "'"));
  json j = readJson(f);
  try {
    SequencePlan p;
    p.dir = fs::absolute(dir).lexically_normal().string();
    p.scenePath = j.at("scene");
    p.assetsDir = j.at("assets");
    p.set = j.at("set").get<std::vector<std::string>>();
    p.first = j.at("first");
    p.end = j.at("end");
    for (auto& c : j.at("chunks")) p.chunks.push_back({c.at(0).get<uint32_t>(), c.at(1).get<uint32_t>()});
    p.threads = j.at("threads");
    p.sceneName = j.at("scene_name");
    return p;
  } catch (const json::exception& e) {
    fail(f.string(), "", cat("not a sequence plan: ", e.what()));
  }
}

void runSequenceSim(const SequencePlan& p, bool quiet) {
  const fs::path state = fs::path(p.dir) / "state", done = state / "done.json";
  if (fs::exists(done)) return;
  Scene sc = loadPlanScene(p, p.end);
  RunOptions opt = taskOptions(p, quiet);
  opt.outDir = state.string();
  opt.simOnly = true;
  opt.dump = stateBuffers(sc);
  runScene(sc, opt);
  writeJson(done, {{"frames", p.end}, {"buffers", opt.dump}});
}

bool sequenceChunkDone(const SequencePlan& p, size_t i, bool hashes) {
  const fs::path dir = chunkDir(p, i), done = dir / "done.json";
  if (!fs::exists(done)) return false;
  try {
    json j = readJson(done);
    const auto& frames = j.at("frames");
    if (frames.size() != p.chunks[i].second - p.chunks[i].first) return false;
    std::vector<std::pair<fs::path, std::string>> toHash;
    for (auto& fr : frames)
      for (auto& [file, rec] : fr.at("files").items()) {
        const fs::path f = dir / fr.at("dir").get<std::string>() / file;
        if (!fs::exists(f) || fs::file_size(f) != rec.at("bytes").get<uintmax_t>()) return false;
        toHash.push_back({f, rec.at("sha256").get<std::string>()});
      }
    if (!hashes) return true;
    std::atomic<bool> ok{true};
    parallelFor(toHash.size(), [&](size_t k) {
      if (ok && fileSha256(toHash[k].first) != toHash[k].second) ok = false;
    }, 1);
    return ok;
  } catch (const std::exception&) {
    return false;
  }
}

void runSequenceChunk(const SequencePlan& p, size_t i, bool quiet) {
  if (i >= p.chunks.size()) throw Error(cat("sequence: chunk ", i, " does not exist (the plan has ", p.chunks.size(), ")"));
  if (sequenceChunkDone(p, i)) {
    if (!quiet) std::fprintf(stderr, "chunk %zu: already done, outputs match their hashes\n", i);
    return;
  }
  if (!fs::exists(fs::path(p.dir) / "state" / "done.json"))
    throw Error(cat(p.dir, ": the simulation task has not finished (no state/done.json); run it first"));
  const auto [a, b] = p.chunks[i];
  const fs::path dir = chunkDir(p, i);
  fs::remove_all(dir);
  Scene sc = loadPlanScene(p, b - a);
  RunOptions opt = taskOptions(p, quiet);
  opt.outDir = dir.string();
  opt.startFrame = a;
  opt.oneStepFrom = (fs::path(p.dir) / "state").string();
  runScene(sc, opt);
  std::vector<fs::path> written;
  for (uint32_t f = a; f < b; ++f)
    for (auto& e : fs::directory_iterator(dir / p.sceneName / frameName(f)))
      if (e.is_regular_file()) written.push_back(e.path());
  std::vector<std::string> sha(written.size());
  parallelFor(written.size(), [&](size_t k) { sha[k] = fileSha256(written[k]); }, 1);
  json frames = json::array();
  size_t k = 0;
  for (uint32_t f = a; f < b; ++f) {
    const fs::path rel = fs::path(p.sceneName) / frameName(f);
    json files = json::object();
    for (; k < written.size() && written[k].parent_path() == dir / rel; ++k)
      files[written[k].filename().string()] = {{"bytes", fs::file_size(written[k])}, {"sha256", sha[k]}};
    frames.push_back({{"frame", f}, {"dir", rel.string()}, {"files", files}});
  }
  writeJson(dir / "done.json", {{"chunk", i}, {"frames", frames}});
}

void mergeSequence(const SequencePlan& p) {
  std::string missing;
  for (size_t i = 0; i < p.chunks.size(); ++i)
    if (!sequenceChunkDone(p, i, false))
      missing += cat("\n  chunk ", i, " (frames ", p.chunks[i].first, "-", p.chunks[i].second - 1, ")");
  if (!missing.empty())
    throw Error(cat(p.dir, ": chunks missing or incomplete:", missing,
                    "\nrerun them alone: hairref sequence-task ", p.dir, " --task chunk:I (or sbatch --array=I ", p.dir,
                    "/slurm/tasks.sh), then merge again"));
  const fs::path out = fs::path(p.dir) / p.sceneName;
  json frames = json::array();
  std::map<std::string, double> stageSeconds;
  json build, version;
  for (size_t i = 0; i < p.chunks.size(); ++i) {
    json last;
    for (uint32_t f = p.chunks[i].first; f < p.chunks[i].second; ++f) {
      const fs::path src = chunkDir(p, i) / p.sceneName / frameName(f), dst = out / frameName(f);
      fs::remove_all(dst);
      fs::create_directories(dst);
      for (auto& e : fs::directory_iterator(src)) {
        std::error_code ec;
        fs::create_hard_link(e.path(), dst / e.path().filename(), ec);
        if (ec) fs::copy_file(e.path(), dst / e.path().filename());
      }
      json m = readJson(src / "manifest.json");
      json buffers = json::object();
      for (auto& b : m.at("buffers")) buffers[b.at("name").get<std::string>()] = b.at("sha256");
      json image = m.contains("image") ? m.at("image").value("rgb_sha256", "") : "";
      frames.push_back({{"frame", f}, {"chunk", i}, {"image_rgb_sha256", image}, {"buffers", buffers},
                        {"frame_seconds", m.at("timings").at("frame_seconds")}});
      if (build.is_null()) {
        build = m.at("build");
        version = m.at("hairref_version");
      }
      last = std::move(m);
    }
    // A chunk's stage times are cumulative over its frames: its last frame holds the total.
    for (auto& [stage, t] : last.at("timings").at("stages_cumulative").items()) stageSeconds[stage] += t.at("seconds_total").get<double>();
  }
  // One fingerprint of every frame's buffers and image, for comparing two sequences at once.
  std::string all;
  for (auto& fr : frames) {
    all += fr.at("image_rgb_sha256").get<std::string>();
    for (auto& [name, sha] : fr.at("buffers").items()) all += name + sha.get<std::string>();
  }
  json j = planJson(p);
  j["frames"] = frames;
  j["stage_seconds"] = stageSeconds;
  j["build"] = build;
  j["hairref_version"] = version;
  j["sequence_sha256"] = sha256Hex(all.data(), all.size());
  writeJson(fs::path(p.dir) / "sequence_manifest.json", j);
}

TaskSet sequenceTasks(const SequencePlan& p, bool quiet) {
  TaskSet t;
  t.name = "sequence";
  t.dir = p.dir;
  auto task = [&](const std::string& name) {
    std::vector<std::string> a{"sequence-task", p.dir, "--task", name};
    if (quiet) a.push_back("--quiet");
    return a;
  };
  t.first = task("sim");
  t.array = task("chunk:{i}");
  t.count = p.chunks.size();
  t.merge = task("merge");
  t.done = [p](size_t i) { return sequenceChunkDone(p, i); };
  return t;
}

}  // namespace hairref
