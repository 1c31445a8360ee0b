// hairref: the command-line tool. Thin: parse arguments, call the library, print.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/parallel.h"
#include "io/text.h"
#include "hairref/build_info.h"
#include "cluster/sequence.h"
#include "pipeline/pipeline.h"
#include "pipeline/render_study.h"
#include "oracle/calibrate.h"
#include "oracle/diff.h"
#include "oracle/report.h"
#include "study/converge.h"
#include "io/npy.h"
#ifdef HAIRREF_HAVE_VULKAN
#include "gpu/sdk11_vulkan.h"
#endif
#include <fstream>

using namespace hairref;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> splitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string t;
  while (std::getline(ss, t, ','))
    if (!t.empty()) out.push_back(t);
  return out;
}

std::string mib(uint64_t b) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MiB", double(b) / (1024.0 * 1024.0));
  return buf;
}

std::vector<std::string> gSet;  // --set KEY=VALUE, for run and info

int cmdInfo(const std::string& scenePath, const std::string& assets) {
  SceneOverrides ov;
  ov.assetsDir = assets;
  ov.set = gSet;
  Scene sc = loadScene(scenePath, ov);
  Pipeline p(sc, loadSceneAssets(sc));
  const HairAsset& a = p.asset();
  std::printf("scene      %s (%s)\n", sc.name.c_str(), sc.path.c_str());
  std::printf("frames     %u   precision %s   seed %llu\n", sc.frames, sc.precision.c_str(), (unsigned long long)sc.seed);
  std::printf("asset      %s: %u strands, %u vertices, %zu obstacles, %zu meshes\n", a.name.c_str(), a.strandCount(),
              a.vertexCount(), a.obstacles.size(), a.meshes.size());
  std::printf("source     %s\n", a.source.c_str());
  std::printf("multi-strand triangulation: %s\n", a.triangulationSource.c_str());
  for (auto& n : a.notes) std::printf("note       %s\n", n.c_str());
  std::printf("\nstages (in order; effects the scene does not name are not built):\n");
  for (auto& s : p.stages()) std::printf("  %-18s %s\n", s.name.c_str(), s.params.c_str());
  std::printf("\nbuffers (per frame):\n");
  uint64_t total = 0;
  for (auto& b : p.bufferCatalog()) {
    uint64_t bytes = b.count * b.layout.stride;
    total += bytes;
    std::printf("  %-40s %-16s %10llu x %-26s %s\n", b.name.c_str(), b.stage.c_str(), (unsigned long long)b.count,
                formatInfo(b.layout.fields[0].format).name, mib(bytes).c_str());
  }
  std::printf("  %-40s %-16s %s\n", "total", "", mib(total).c_str());
  return 0;
}

std::string gSeed, gOneStepFrom;
int gStart = 0;
std::string gBackend = "cpu", gDevice, gShaderBug;  // --backend, --device, --inject-shader-bug

// --backend vulkan: the sdk11 passes' GPU twins (gpu/sdk11_vulkan.h), when this build has them.
void chooseBackend(RunOptions* opt) {
  if (gBackend == "cpu") {
    if (!gDevice.empty() || !gShaderBug.empty()) throw Error("--device and --inject-shader-bug need --backend vulkan");
    return;
  }
#ifdef HAIRREF_HAVE_VULKAN
  gpu::VulkanOptions vo;
  vo.device = gDevice;
  vo.bug = gShaderBug;
  opt->makeSdk11Backend = [vo](const Scene& sc) { return gpu::makeVulkanSdk11Backend(sc, vo); };
#else
  (void)opt;
  throw Error("--backend vulkan: this hairref was built without the Vulkan side (install libvulkan-dev glslang-tools "
              "mesa-vulkan-drivers, e.g. bash scripts/setup.sh, and rebuild)");
#endif
}

int cmdRun(const std::string& scenePath, const std::string& assets, int frames, const std::string& out, int threads,
           const std::string& dump, bool quiet, bool simOnly) {
  SceneOverrides ov;
  ov.assetsDir = assets;
  ov.set = gSet;
  if (frames > 0) ov.frames = uint32_t(frames);
  Scene sc = loadScene(scenePath, ov);
  RunOptions opt;
  opt.outDir = out;
  opt.threads = threads;
  opt.dump = splitComma(dump);
  opt.quiet = quiet;
  opt.simOnly = simOnly;
  opt.seedState = gSeed;
  opt.oneStepFrom = gOneStepFrom;
  opt.startFrame = uint32_t(gStart);
  chooseBackend(&opt);
  opt.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  RunResult r = runScene(sc, opt);
  std::printf("hairref run: %s, %u frame(s) in %.3f s\n", sc.name.c_str(), sc.frames, r.seconds);
  std::printf("  %-18s %12s %8s %12s\n", "stage", "total ms", "calls", "ms/call");
  for (auto& t : r.stageTimes)
    std::printf("  %-18s %12.3f %8d %12.3f\n", t.stage.c_str(), t.seconds * 1000, t.calls, t.seconds * 1000 / std::max(1, t.calls));
  std::printf("  peak memory %s\n", mib(r.peakRssBytes).c_str());
  std::printf("frames and buffers written to %s/ (image.png, *.npy, manifest.json per frame)\n", r.outDir.c_str());
  if (!r.frameDirs.empty()) std::printf("last frame: %s/%s\n", r.frameDirs.back().c_str(), simOnly ? "manifest.json" : "image.png");
  return 0;
}

// This executable's path: the executors start it again for each task.
std::string selfExe() { return fs::read_symlink("/proc/self/exe").string(); }

// Runs a task set here (--jobs at a time) or on Slurm (--dry-run: prints the scripts).
// Returns the exit status; failed local tasks are named with how to redo them.
int executeTasks(const TaskSet& t, const std::string& executor, int jobs, bool dryRun, const SlurmOptions& slurm,
                 const std::string& what) {
  if (dryRun && executor != "slurm") throw Error("--dry-run prints the Slurm scripts: it needs --executor slurm");
  if (executor == "local") {
    const std::vector<size_t> failed = runTasksLocal(t, selfExe(), jobs);
    if (failed.empty()) return 0;
    std::string list;
    for (size_t i : failed) list += cat(list.empty() ? "" : ", ", i);
    throw Error(cat(what, " ", list, " failed (errors above); rerun the same command to redo only them"));
  }
  if (dryRun) {
    const SlurmScripts s = slurmScripts(t, selfExe(), slurm);
    const std::string d = t.dir + "/slurm/";
    if (!s.first.empty() && !s.pending.empty()) std::printf("# %sfirst.sh\n%s\n", d.c_str(), s.first.c_str());
    std::printf("# %stasks.sh\n%s\n# %smerge.sh\n%s\n# submit:\n", d.c_str(), s.array.c_str(), d.c_str(), s.merge.c_str());
    for (auto& c : s.commands) std::printf("%s\n", c.c_str());
    return 0;
  }
  const std::string merge = submitTasksSlurm(t, selfExe(), slurm);
  std::printf("submitted to Slurm; the merge is job %s (logs in %s/slurm/; 'squeue' shows the queue)\n", merge.c_str(), t.dir.c_str());
  return 0;
}

int cmdSequence(const std::string& scenePath, const std::string& frames, const std::string& out, uint32_t chunk,
                const std::string& executor, int jobs, bool dryRun, SlurmOptions slurm, int threads,
                const std::string& assets, bool quiet) {
  const size_t colon = frames.find(':');
  uint32_t a = 0, b = 0;
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no colon");
    auto number = [](const std::string& t) {
      size_t used = 0;
      const unsigned long v = std::stoul(t, &used);
      if (used != t.size() || t.find('-') != std::string::npos || v > 100000000ul) throw std::invalid_argument(t);
      return uint32_t(v);
    };
    a = number(frames.substr(0, colon));
    b = number(frames.substr(colon + 1));
  } catch (const std::exception&) {
    throw Error(cat("sequence: --frames '", frames, "' is not A:B (frames A to B - 1, e.g. 0:24)"));
  }
  const SequencePlan plan = planSequence(out, scenePath, assets, gSet, a, b, chunk, threads);
  std::fprintf(stderr, "sequence: %s, frames %u-%u in %zu chunk(s), folder %s\n", plan.sceneName.c_str(), a, b - 1,
               plan.chunks.size(), plan.dir.c_str());
  if (executor == "slurm" && (slurm.time.empty() || slurm.mem.empty())) {
    // Defaults from the measured cost of one frame (simulated from rest, rendered), here.
    SceneOverrides ov;
    ov.assetsDir = assets;
    ov.set = gSet;
    ov.frames = 1;
    RunOptions opt;
    opt.writeFiles = false;
    opt.quiet = true;
    opt.threads = threads;
    opt.startFrame = a;
    const RunResult r = runScene(loadScene(scenePath, ov), opt);
    // Measured on this machine's threads; a task has --cpus-per-task of them.
    const int here = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
    const double scale = std::max(1.0, double(here) / double(slurm.cpusPerTask > 0 ? slurm.cpusPerTask : 2));
    slurmDefaults(r.seconds * scale, double(chunk), r.peakRssBytes, &slurm);
    std::fprintf(stderr, "sequence: one frame took %.2f s on %d thread(s) and %s here: --time %s --mem %s per task\n", r.seconds,
                 here, mib(r.peakRssBytes).c_str(), slurm.time.c_str(), slurm.mem.c_str());
  }
  Stopwatch sw;
  const int rc = executeTasks(sequenceTasks(plan, quiet), executor, jobs, dryRun, slurm, "sequence: chunk(s)");
  if (executor == "local")
    std::printf("sequence: %zu frame(s) in %.3f s; %s/%s/ and %s/sequence_manifest.json\n", size_t(b - a), sw.seconds(),
                plan.dir.c_str(), plan.sceneName.c_str(), plan.dir.c_str());
  return rc;
}

int cmdSequenceTask(const std::string& dir, const std::string& task, bool quiet) {
  const SequencePlan plan = readSequencePlan(dir);
  if (task == "sim") {
    runSequenceSim(plan, quiet);
  } else if (task.rfind("chunk:", 0) == 0) {
    size_t i = 0;
    try {
      i = std::stoul(task.substr(6));
    } catch (const std::exception&) {
      throw Error(cat("sequence-task: '", task, "' is not chunk:I"));
    }
    runSequenceChunk(plan, i, quiet);
  } else if (task == "merge") {
    mergeSequence(plan);
    std::printf("merged %zu chunk(s) into %s/%s/\n", plan.chunks.size(), plan.dir.c_str(), plan.sceneName.c_str());
  } else if (task == "status") {
    int missing = 0;
    for (size_t i = 0; i < plan.chunks.size(); ++i) {
      const bool done = sequenceChunkDone(plan, i);
      missing += !done;
      std::printf("chunk %zu  frames %u-%u  %s\n", i, plan.chunks[i].first, plan.chunks[i].second - 1, done ? "done" : "NOT DONE");
    }
    if (missing) std::printf("rerun one: hairref sequence-task %s --task chunk:I (or sbatch --array=I %s/slurm/tasks.sh)\n",
                             plan.dir.c_str(), plan.dir.c_str());
    return missing ? 1 : 0;
  } else {
    throw Error(cat("sequence-task: unknown task '", task, "' (sim, chunk:I, merge, status)"));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hairref: CPU reference and validation oracle of the D3D11 GPU hair pipeline.\n"
               "Runs every stage (simulate, tessellate, interpolate, render) on the CPU and writes each stage's\n"
               "buffers (.npy) with a manifest, for diffing against a GPU build's stream-out buffers and frames."};
  app.set_version_flag("--version", std::string("hairref ") + build::kVersion + " (" + build::kCompilerId + ", " + build::kFlags + ")");
  app.require_subcommand(1);

  std::string scene, assets, out = "out", dump;
  int frames = 0, threads = 0;
  bool quiet = false, simOnly = false;

  CLI::App* run = app.add_subcommand("run", "Run a scene: simulate, tessellate, interpolate and render each frame,\n"
                                            "writing OUT/<scene>/frame_NNNN/{image.png,*.npy,manifest.json}.");
  run->add_option("scene", scene, "Scene file (TOML), e.g. data/scenes/default.toml")->required();
  run->add_option("--frames", frames, "Number of frames (overrides scene.frames)")->check(CLI::Range(1, 1000000));
  run->add_option("--out", out, "Output folder (default: out)");
  run->add_option("--threads", threads, "Worker threads (default: all cores); results are bit-identical for any count")
      ->check(CLI::Range(0, 1024));
  run->add_option("--dump", dump, "Comma-separated buffers to write (default: every stage output; 'none' for the image only;\n"
                                  "sub-stage buffers such as g_HairVertexPositions.after_integrate on request).\n"
                                  "'hairref info SCENE' lists them.");
  run->add_option("--assets", assets, "Folder with the scene's asset files (overrides HAIRREF_ASSETS and assets.dir)");
  run->add_option("--set", gSet, "Override a scene key: --set sim.iterations=40 --set interpolate.method=\"multi\"\n"
                                 "(dotted key, TOML value; validated like the file; recorded in the manifest's scene hash)");
  run->add_flag("--quiet", quiet, "No progress output");
  run->add_option("--seed-state", gSeed, "One-step diffs: start from a candidate's frame folder (its g_HairVertexPositions\n"
                                         "and ...Prev); with --start-frame N+1 --frames 1, diff the result against its frame N+1");
  run->add_option("--one-step-from", gOneStepFrom,
                  "One-step diffs of a whole run: a candidate's run folder; each frame after the first starts\n"
                  "from the candidate's previous frame (positions; the sdk11 frames and wind textures), so\n"
                  "'hairref diff OUT CAND --mode one-step' judges every frame's step alone")
      ->excludes("--seed-state");
  run->add_option("--start-frame", gStart, "Number of the first frame (head pose and frame folder names)")->check(CLI::Range(0, 100000000));
  run->add_flag("--sim-only", simOnly, "Simulation stages only: no geometry, no image (soaks, simulation studies)");
  run->add_option("--backend", gBackend, "Where the sdk11 profile's shader passes run: cpu (default) or vulkan (their HLSL twins\n"
                                         "on a Vulkan device; passes without a twin stay on the CPU). The run folder is the same,\n"
                                         "so 'hairref diff CPU_RUN/frame_N VULKAN_RUN/frame_N' compares them (docs/gpu.md)")
      ->check(CLI::IsMember({"cpu", "vulkan"}));
  run->add_option("--device", gDevice, "Vulkan device: lavapipe (the CPU driver), nvidia, or an index (default: the first)");
  run->add_option("--inject-shader-bug", gShaderBug, "Run one of the discrimination suite's injected shader bugs (docs/gpu.md\n"
                                                      "lists them), to see the oracle catch it");

  CLI::App* info = app.add_subcommand("info", "Print a scene's assets (strand and vertex counts), the stages that will run,\n"
                                              "their parameters, and every buffer with its layout and size.");
  info->add_option("scene", scene, "Scene file (TOML)")->required();
  info->add_option("--assets", assets, "Folder with the scene's asset files");
  info->add_option("--set", gSet, "Override a scene key (as for run)");

  CLI::App* errs = app.add_subcommand("render-errors", "Measure each rendering approximation against its ground truth on frame 0:\n"
                                                      "PCF taps, OSM slices, DOM layers vs ray-traced transmittance; depth peeling,\n"
                                                      "alpha-to-coverage vs exact compositing; sample counts vs 16. Prints a table,\n"
                                                      "writes it and one PNG per variant to --out.");
  int studyW = 480, studyH = 300;
  std::string studyOut;
  errs->add_option("scene", scene, "Scene file (TOML)")->required();
  errs->add_option("--assets", assets, "Folder with the scene's asset files");
  errs->add_option("--set", gSet, "Override a scene key (as for run)");
  errs->add_option("--width", studyW, "Image width (default 480)")->check(CLI::Range(8, 16384));
  errs->add_option("--height", studyH, "Image height (default 300)")->check(CLI::Range(8, 16384));
  errs->add_option("--out", studyOut, "Folder for the table and the PNGs");

  CLI::App* diff = app.add_subcommand("diff", "Diff a candidate (a GPU build's dump) against a reference: two runs of many\n"
                                               "frames (a table per frame and where the runs part), two frame folders\n"
                                               "(manifest.json + .npy, buffers paired by name) or two buffers (.npy, or a raw\n"
                                               "binary CAND with --layout). Exit 0 pass or warn, 1 fail, 2 unusable input.");
  std::string dref, dcand, djson, dtol, dlayout, djunit, dsummary, dhtml, dusda, dmode;
  diff->add_option("reference", dref, "Reference run folder (frame_NNNN inside, or in its one scene folder), frame folder or .npy")->required();
  diff->add_option("candidate", dcand, "Candidate run folder, frame folder, .npy, or raw binary (with --layout)")->required();
  diff->add_option("--json", djson, "Also write the report as JSON to this file");
  diff->add_option("--mode", dmode, "Tolerance set: frame (default: both runs from the same start), sequence (two runs,\n"
                                    "frame by frame; the default for run folders) or one-step (a candidate's step from\n"
                                    "the reference's state: a frame of hairref run --seed-state CAND/frame_N --start-frame\n"
                                    "N+1, or a whole run of hairref run --one-step-from CAND)")
      ->check(CLI::IsMember({"frame", "sequence", "one-step"}));
  diff->add_option("--junit", djunit, "Write JUnit XML (a testsuite per frame, a testcase per buffer) for CI systems");
  diff->add_option("--summary", dsummary, "Write a summary JSON (verdict, first failing frame and buffer, counts by verdict)");
  diff->add_option("--html", dhtml, "Write a self-contained HTML report (tables, difference pictures, worst elements)");
  diff->add_option("--usda", dusda, "Write the reference and candidate strands of a position buffer as .usda curves with\n"
                                    "the error per vertex (primvars:error; red where beyond tolerance)");
  diff->add_option("--tolerances", dtol, "Tolerances JSON: {\"buffer\": {\"max_ulp\", \"abs_floor\", \"warn_ulp\", \"max_fail_fraction\",\n"
                                         "\"unit\": component|vector|scale, \"ulp_format\", \"reason\"}}; the calibrated sdk11 sets are\n"
                                         "data/tolerances/sdk11-one-step.json and sdk11-sequence.json (docs/oracle.md)");
  std::string dpics;
  diff->add_option("--pictures", dpics, "Write difference pictures to this folder (image_diff.png, <buffer>_strands.png)");
  diff->add_option("--layout", dlayout, "Layout JSON of a raw binary candidate: {\"count\", \"stride\", \"fields\": [{\"name\", \"format\", \"offset\"}]};\n"
                                        "against a reference .npy it may give only a padded \"stride\" (the rest is the\n"
                                        "reference's), and 'reference' is the reference's layout as it stands");

  CLI::App* calib = app.add_subcommand("calibrate", "Tolerances from measurement (docs/oracle.md, \"Calibration\"): diff harmless\n"
                                                    "candidates against the reference frame by frame and write, per buffer, the\n"
                                                    "tolerance that passes what was measured and warns up to --margin times it.\n"
                                                    "scripts/calibrate_tolerances.sh makes the runs.");
  std::vector<std::string> cpairs;
  std::string cout_ = "tolerances.json", ctable, cmode = "one-step", cbase;
  double cmargin = 4;
  calib->add_option("pairs", cpairs, "NAME:REFERENCE_RUN:CANDIDATE_RUN, one per candidate (for one-step: the reference run\n"
                                     "is hairref run --one-step-from CANDIDATE_RUN)")->required();
  calib->add_option("--out", cout_, "Tolerances JSON to write (hairref diff --tolerances reads it; default tolerances.json)");
  calib->add_option("--table", ctable, "Also write the distributions as a markdown table");
  calib->add_option("--margin", cmargin, "Warn up to this many times the measured difference (default 4)")->check(CLI::Range(1.0, 1e6));
  calib->add_option("--mode", cmode, "The diff mode the tolerances are for (one-step, frame, sequence; default one-step):\n"
                                     "the failing shares start from that mode's defaults")
      ->check(CLI::IsMember({"frame", "sequence", "one-step"}));

  // Where independent tasks run (sequence chunks, study points): shared by sequence and converge.
  std::string seqFrames, executor = "local";
  uint32_t seqChunk = 6;
  int jobs = 1;
  bool dryRun = false;
  SlurmOptions slurm;
  CLI::App* conv = app.add_subcommand("converge", "Run convergence studies (data/studies/*.toml): sweep one scene key, measure the\n"
                                                  "error of a buffer against a reference run and the time; write CSV, JSON,\n"
                                                  "markdown and PNG plots to --out. With --report: the accuracy page\n"
                                                  "(docs/accuracy.md) from a folder of study JSON files, to stdout.");
  std::vector<std::string> studies;
  std::string convOut = "studies", convReport, convImages = "accuracy/";
  conv->add_option("study", studies, "Study files");
  conv->add_option("--report", convReport, "Write the accuracy page from the *.json results in this folder (no study runs)");
  conv->add_option("--images", convImages, "With --report: the plots' path prefix in the page (default accuracy/)");
  conv->add_option("--out", convOut, "Output folder (default: studies)");
  conv->add_option("--assets", assets, "Folder with the scenes' asset files");
  // The executor's options, the same for sequences and studies (`unit`: what one task is).
  auto executorOptions = [&](CLI::App* a, const std::string& where, const std::string& unit, const std::string& timeDefault,
                             const std::string& memDefault) {
    a->add_option("--executor", executor, where)->check(CLI::IsMember({"local", "slurm"}));
    a->add_option("--jobs", jobs, "local: " + unit + " at a time (default 1)")->check(CLI::Range(1, 1024));
    a->add_flag("--dry-run", dryRun, "slurm: write and print the batch scripts and the sbatch commands, submit nothing");
    a->add_option("--partition", slurm.partition, "slurm: sbatch --partition (default: the cluster's)");
    a->add_option("--time", slurm.time, "slurm: sbatch --time per task (default " + timeDefault + ")");
    a->add_option("--mem", slurm.mem, "slurm: sbatch --mem per task (default " + memDefault + ")");
    a->add_option("--cpus-per-task", slurm.cpusPerTask, "slurm: sbatch --cpus-per-task (default 2)")->check(CLI::Range(1, 1024));
  };
  executorOptions(conv,
                  "Where the points run: in this process (default), local (child processes, --jobs at a time) or slurm\n"
                  "(a job array per study); each point is a task, the merge writes the same CSV/JSON/plots",
                  "points", "01:00:00", "2G");
  CLI::App* convTask = app.add_subcommand("converge-task", "One task of a distributed study, as the executors run it: --task 0 the\n"
                                                           "reference, --task I value I-1, or --merge (the outputs into --out).");
  std::string ctStudy, ctDir;
  int ctIndex = -1;
  bool ctMerge = false;
  convTask->add_option("study", ctStudy, "Study file")->required();
  convTask->add_option("--points", ctDir, "Folder of the points' results")->required();
  convTask->add_option("--task", ctIndex, "0: the reference run; I: the study's value I-1")->check(CLI::Range(0, 100000));
  convTask->add_flag("--merge", ctMerge, "Assemble the points and write the study's outputs to --out");
  convTask->add_option("--out", convOut, "Output folder of the merge (default: studies)");
  convTask->add_option("--assets", assets, "Folder with the scenes' asset files");

  CLI::App* seqCmd = app.add_subcommand(
      "sequence", "A reference sequence in chunks (docs/cluster.md): simulate frames 0..B-1 once, storing each frame's\n"
                  "state, render frames A..B-1 from those states in chunks, then merge them into OUT/<scene>/ with\n"
                  "OUT/sequence_manifest.json. Bit-identical to one 'hairref run'. A rerun of the same command\n"
                  "skips the chunks whose outputs still match their hashes.");
  seqCmd->add_option("scene", scene, "Scene file (TOML)")->required();
  seqCmd->add_option("--frames", seqFrames, "Frames A:B (A, A+1, ..., B-1)")->required();
  seqCmd->add_option("--out", out, "Sequence folder (default: out)");
  seqCmd->add_option("--chunk-frames", seqChunk, "Frames per chunk (one local job or Slurm array task each; default 6)")
      ->check(CLI::Range(1, 1000000));
  executorOptions(seqCmd, "local (child processes here, the default) or slurm (sbatch job arrays)", "chunks",
                  "3x a timed frame times the chunk, at least 5 min", "twice a timed frame's peak memory, at least 1G");
  seqCmd->add_option("--threads", threads, "Worker threads per task (default: all the task's cores)")->check(CLI::Range(0, 1024));
  seqCmd->add_option("--assets", assets, "Folder with the scene's asset files");
  seqCmd->add_option("--set", gSet, "Override a scene key (as for run)");
  seqCmd->add_flag("--quiet", quiet, "No progress output");
  CLI::App* seqTask = app.add_subcommand("sequence-task", "One task of a planned sequence, as the executors run it: sim, chunk:I,\n"
                                                          "merge, or status (which chunks are done, how to rerun the rest).");
  std::string seqDir, seqTaskName;
  seqTask->add_option("dir", seqDir, "Sequence folder (with sequence.json)")->required();
  seqTask->add_option("--task", seqTaskName, "sim | chunk:I | merge | status")->required();
  seqTask->add_flag("--quiet", quiet, "No progress output");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (*run) return cmdRun(scene, assets, frames, out, threads, dump, quiet, simOnly);
    if (*info) return cmdInfo(scene, assets);
    if (*seqCmd) return cmdSequence(scene, seqFrames, out, seqChunk, executor, jobs, dryRun, slurm, threads, assets, quiet);
    if (*seqTask) return cmdSequenceTask(seqDir, seqTaskName, quiet);
    if (*calib) {
      std::vector<CalibrationPair> pairs;
      for (const std::string& p : cpairs) {
        const size_t a = p.find(':'), b = a == std::string::npos ? a : p.find(':', a + 1);
        if (b == std::string::npos) throw Error(cat("calibrate: '", p, "' is not NAME:REFERENCE_RUN:CANDIDATE_RUN"));
        pairs.push_back({p.substr(0, a), p.substr(a + 1, b - a - 1), p.substr(b + 1)});
      }
      const Calibration c = calibrate(pairs, tolerancesForMode(cmode), cmargin, cmode);
      const std::string table = calibrationTable(c);
      auto writeOut = [](const std::string& path, const std::string& text) {
        std::ofstream f(path);
        f << text;
        if (!f) throw Error(cat(path, ": cannot write (does the folder exist?)"));
      };
      writeOut(cout_, calibrationJson(c));
      if (!ctable.empty()) writeOut(ctable, table);
      std::printf("%swrote %s\n", table.c_str(), cout_.c_str());
      return 0;
    }
    if (*conv) {
      if (!convReport.empty()) {
        std::vector<std::string> files;
        if (!fs::is_directory(convReport)) throw Error(cat(convReport, ": not a folder (give the folder of study JSON files)"));
        for (auto& e : fs::directory_iterator(convReport))
          if (e.path().extension() == ".json") files.push_back(e.path().string());
        std::sort(files.begin(), files.end());
        if (files.empty()) throw Error(cat(convReport, ": no study results (*.json) in it; run hairref converge --out there first"));
        std::vector<StudyResult> results;
        for (auto& f : files) results.push_back(readStudyJson(f));
        std::printf("%s", accuracyReport(results, convImages).c_str());
        return 0;
      }
      if (studies.empty()) throw Error("converge: give study files (data/studies/*.toml) or --report FOLDER");
      if (conv->count("--executor")) {
        // Each study as a task set: the reference and every point independent, then the merge.
        if (slurm.time.empty()) slurm.time = "01:00:00";
        if (slurm.mem.empty()) slurm.mem = "2G";
        int rc = 0;
        for (auto& f : studies) {
          const StudySpec spec = loadStudy(f);
          const std::string out = fs::absolute(convOut).string(), points = out + "/points";
          const std::string study = fs::absolute(f).string();
          std::vector<std::string> common{"--points", points};
          if (!assets.empty()) common.insert(common.end(), {"--assets", fs::absolute(assets).string()});
          TaskSet t;
          t.name = "study-" + spec.name;
          t.dir = points + "/" + spec.name;  // its scripts and logs: one folder per study
          t.array = {"converge-task", study, "--task", "{i}"};
          t.array.insert(t.array.end(), common.begin(), common.end());
          t.count = spec.values.size() + 1;
          t.merge = {"converge-task", study, "--merge", "--out", out};
          t.merge.insert(t.merge.end(), common.begin(), common.end());
          t.done = [spec, points](size_t i) { return studyPointDone(spec, int(i) - 1, points); };
          fs::create_directories(points);
          rc = std::max(rc, executeTasks(t, executor, jobs, dryRun, slurm, cat("converge ", spec.name, ": task(s)")));
        }
        return rc;
      }
      for (auto& f : studies) {
        StudySpec spec = loadStudy(f);
        StudyResult r = runStudy(spec, assets, [](const std::string& m) { std::fprintf(stderr, "%s\n", m.c_str()); });
        writeStudyOutputs(r, convOut);
        std::printf("%s", studyMarkdown(r, "").c_str());
      }
      return 0;
    }
    if (*convTask) {
      const StudySpec spec = loadStudy(ctStudy);
      if (ctMerge) {
        const StudyResult r = assembleStudy(spec, ctDir);
        writeStudyOutputs(r, convOut);
        std::printf("%s", studyMarkdown(r, "").c_str());
        return 0;
      }
      if (ctIndex < 0) throw Error("converge-task: give --task I (0: the reference, I: value I-1) or --merge");
      ThreadLimit limit(taskThreads(0));
      runStudyPoint(spec, assets, ctIndex - 1, ctDir);
      return 0;
    }
    if (*diff) {
      const std::map<std::string, Tolerance> base = tolerancesForMode(dmode.empty() ? "frame" : dmode);
      std::map<std::string, Tolerance> tol = dtol.empty() ? base : loadTolerances(dtol, base);
      RunDiff r;
      if (!dlayout.empty()) {
        try {
          // The reference's name, strand index and layout from its frame's manifest, when it
          // lies in one: the candidate's layout may then give only what differs (a padded stride).
          Buffer ref = readNpy(dref);
          ref.name = fs::path(dref).stem().string();
          const fs::path manifest = fs::path(dref).parent_path() / "manifest.json";
          if (fs::exists(manifest))
            for (const auto& b : nlohmann::json::parse(readWholeFile(manifest.string())).value("buffers", nlohmann::json::array()))
              if (b.value("name", std::string()) == ref.name) ref.indexedBy = b.value("indexed_by", std::string());
          Buffer cand = readRawBuffer(dcand, dlayout, &ref);
          ref.name = cand.name;
          std::optional<Buffer> offsets;
          const fs::path offsetFile = fs::path(dref).parent_path() / (cand.indexedBy + ".npy");
          if (!cand.indexedBy.empty() && fs::exists(offsetFile)) offsets = readNpy(offsetFile.string());
          r.buffers.push_back(diffBuffers(ref, cand, toleranceFor(tol, cand.name), offsets ? &*offsets : nullptr));
        } catch (const Error& e) {
          r.buffers.push_back({dcand, Verdict::kUnusable, e.what(), {}, tol.at("*")});
        }
        r.verdict = r.buffers.back().verdict;
      }
      // Two runs of many frames, or one pair of paths.
      std::string refFrames = dref, candFrames = dcand;
      const bool runs = dlayout.empty() && !fs::exists(fs::path(dref) / "manifest.json") && !runFrames(dref, &refFrames).empty() &&
                        !runFrames(dcand, &candFrames).empty();
      if (dmode == "sequence" && !runs) throw Error(cat("--mode sequence compares two runs (folders of frame_NNNN); ", dref, " and ", dcand, " are not both runs"));
      SequenceDiff seq;
      if (runs) {
        seq = diffRuns(dref, dcand, tol);
      } else {
        if (dlayout.empty()) r = diffPaths(dref, dcand, tol);
        seq = singleDiff(r);
        refFrames = dref;
        candFrames = dcand;
      }
      const size_t shown = size_t(frameToShow(seq));
      const std::string refShown = runs ? (fs::path(refFrames) / seq.frames[shown]).string() : dref;
      const std::string candShown = runs ? (fs::path(candFrames) / seq.frames[shown]).string() : dcand;
      if (runs) std::printf("%s\n%s:\n", sequenceTable(seq).c_str(), seq.frames[shown].c_str());
      std::printf("%s", diffTable(seq.diffs[shown]).c_str());
      if (!djson.empty()) std::ofstream(djson) << (runs ? sequenceJson(seq) : diffJson(r));
      if (!djunit.empty()) std::ofstream(djunit) << junitXml(seq);
      if (!dsummary.empty()) std::ofstream(dsummary) << summaryJson(seq, dref, dcand);
      if (!dhtml.empty()) std::ofstream(dhtml) << htmlReport(seq, refFrames, candFrames, tol);
      if (!dpics.empty() && dlayout.empty()) writeDiffPictures(refShown, candShown, seq.diffs[shown], dpics, tol);
      if (!dusda.empty()) {
        if (!fs::is_directory(refShown)) throw Error("--usda needs frame or run folders (their manifests say which buffers are strands)");
        const std::string b = writeStrandsUsda(refShown, candShown, seq.diffs[shown], tol, dusda);
        std::printf("%s: %s of %s\n", dusda.c_str(), b.c_str(), refShown.c_str());
      }
      const Verdict v = seq.verdict;
      return v == Verdict::kFail ? 1 : v == Verdict::kUnusable ? 2 : 0;
    }
    if (*errs) {
      RenderStudyOptions o;
      o.scenePath = scene;
      o.base.assetsDir = assets;
      o.base.set = gSet;
      o.width = studyW;
      o.height = studyH;
      o.outDir = studyOut;
      std::printf("%s", renderErrorTable(renderErrorStudy(o)).c_str());
      return 0;
    }
  } catch (const std::exception& e) {
    // diff's input it cannot read is "unusable" (2), never "fail" (1): a CI reading the
    // status must not take a broken reference for a broken candidate.
    std::fprintf(stderr, "hairref: error: %s\n", e.what());
    return *diff ? 2 : 1;
  }
  return 0;
}
