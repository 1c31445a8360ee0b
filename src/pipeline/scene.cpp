#include "pipeline/scene.h"

#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "core/error.h"
#include "io/text.h"

namespace fs = std::filesystem;

namespace hairref {


namespace {

// Strict reader over one TOML table: every key must be read or it is reported unknown.
class Section {
 public:
  Section(const std::string& file, const toml::table* t, std::string prefix)
      : file_(file), t_(t), prefix_(std::move(prefix)) {}

  bool has(const std::string& k) const { return t_ && t_->contains(k); }

  [[noreturn]] void failAt(const toml::node* n, const std::string& key, const std::string& what) const {
    std::string place;
    if (!n) n = t_;
    if (n && n->source().begin.line) place = cat(n->source().begin.line, ":", n->source().begin.column);
    fail(file_, place, cat("key '", prefix_, key, "': ", what));
  }

  const toml::node* node(const std::string& k) {
    used_.insert(k);
    return t_ ? t_->get(k) : nullptr;
  }

  double number(const std::string& k, double def, double lo, double hi, bool loOpen = false) {
    const toml::node* n = node(k);
    if (!n) return def;
    if (!n->is_number()) failAt(n, k, cat("expected a number, found ", typeName(n)));
    double v = n->value<double>().value();
    if (!(loOpen ? v > lo : v >= lo) || !(v <= hi) || !std::isfinite(v))
      failAt(n, k, cat(v, " is out of range ", loOpen ? "(" : "[", lo, ", ", hi, "]"));
    return v;
  }
  int64_t integer(const std::string& k, int64_t def, int64_t lo, int64_t hi) {
    const toml::node* n = node(k);
    if (!n) return def;
    if (!n->is_integer()) failAt(n, k, cat("expected an integer, found ", typeName(n)));
    int64_t v = n->value<int64_t>().value();
    if (v < lo || v > hi) failAt(n, k, cat(v, " is out of range [", lo, ", ", hi, "]"));
    return v;
  }
  bool boolean(const std::string& k, bool def) {
    const toml::node* n = node(k);
    if (!n) return def;
    if (!n->is_boolean()) failAt(n, k, cat("expected true or false, found ", typeName(n)));
    return n->value<bool>().value();
  }
  std::string string(const std::string& k, const std::string& def, const std::vector<std::string>& allowed = {}) {
    const toml::node* n = node(k);
    if (!n) return def;
    if (!n->is_string()) failAt(n, k, cat("expected a string, found ", typeName(n)));
    std::string v = n->value<std::string>().value();
    if (!allowed.empty()) {
      bool ok = false;
      std::string list;
      for (auto& a : allowed) { ok |= a == v; list += (list.empty() ? "" : ", ") + a; }
      if (!ok) failAt(n, k, cat("'", v, "' is not one of: ", list));
    }
    return v;
  }
  Vec3d vec3(const std::string& k, const Vec3d& def, double lo = -1e30, double hi = 1e30) {
    const toml::node* n = node(k);
    if (!n) return def;
    const toml::array* a = n->as_array();
    if (!a || a->size() != 3) failAt(n, k, "expected an array of 3 numbers, e.g. [0.0, 1.0, 0.0]");
    Vec3d v;
    for (int i = 0; i < 3; ++i) {
      const toml::node& e = *a->get(size_t(i));
      if (!e.is_number()) failAt(&e, k, cat("element ", i, " is ", typeName(&e), ", expected a number"));
      v[i] = e.value<double>().value();
      if (!std::isfinite(v[i]) || v[i] < lo || v[i] > hi) failAt(&e, k, cat("element ", i, " = ", v[i], " is out of range [", lo, ", ", hi, "]"));
    }
    return v;
  }
  std::vector<std::string> strings(const std::string& k) {
    const toml::node* n = node(k);
    std::vector<std::string> out;
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) failAt(n, k, cat("expected an array of strings, found ", typeName(n)));
    for (auto& e : *a) {
      if (!e.is_string()) failAt(&e, k, cat("expected strings in the array, found ", typeName(&e)));
      out.push_back(e.value<std::string>().value());
    }
    return out;
  }
  Section sub(const std::string& k) {
    const toml::node* n = node(k);
    if (n && !n->is_table()) failAt(n, k, cat("expected a table [", prefix_, k, "], found ", typeName(n)));
    return Section(file_, n ? n->as_table() : nullptr, prefix_ + k + ".");
  }
  const toml::array* tableArray(const std::string& k) {
    const toml::node* n = node(k);
    if (!n) return nullptr;
    const toml::array* a = n->as_array();
    if (!a || !a->is_array_of_tables()) failAt(n, k, "expected an array of tables ([[" + prefix_ + k + "]])");
    return a;
  }
  bool present() const { return t_ != nullptr; }
  const toml::table* table() const { return t_; }
  const std::string& file() const { return file_; }
  const std::string& prefix() const { return prefix_; }

  void finish() const {
    if (!t_) return;
    for (auto&& [k, v] : *t_) {
      std::string key(k.str());
      if (!used_.count(key)) {
        std::string known;
        for (auto& u : used_) known += (known.empty() ? "" : ", ") + u;
        failAt(&v, key, "unknown key" + (known.empty() ? std::string() : " (known here: " + known + ")"));
      }
    }
  }

 private:
  static std::string typeName(const toml::node* n) {
    switch (n->type()) {
      case toml::node_type::string: return "a string";
      case toml::node_type::integer: return "an integer";
      case toml::node_type::floating_point: return "a float";
      case toml::node_type::boolean: return "a boolean";
      case toml::node_type::array: return "an array";
      case toml::node_type::table: return "a table";
      default: return "a date/time";
    }
  }
  std::string file_;
  const toml::table* t_;
  std::string prefix_;
  std::set<std::string> used_;
};

}  // namespace

Scene loadScene(const std::string& path, const SceneOverrides& ov) { return parseScene(path, readWholeFile(path), ov); }

Scene parseScene(const std::string& path, const std::string& text, const SceneOverrides& ov) {
  toml::table root;
  try {
    root = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    fail(path, cat(e.source().begin.line, ":", e.source().begin.column), cat("TOML syntax: ", e.description()));
  }
  // --set overrides: KEY=VALUE with a dotted key and a TOML value.
  std::string applied;
  for (const std::string& kv : ov.set) {
    size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) fail("--set", kv, "expected KEY=VALUE, e.g. sim.iterations=40 or interpolate.method=\"multi\"");
    std::string key(trim(kv.substr(0, eq))), value(trim(kv.substr(eq + 1)));
    toml::table parsed;
    try {
      const std::string doc = "v = " + value;
      parsed = toml::parse(std::string_view(doc), std::string_view("--set"));
    } catch (const toml::parse_error& e) {
      fail("--set", key, cat("value '", value, "' is not TOML (strings need quotes: key=\"text\"): ", e.description()));
    }
    toml::table* t = &root;
    size_t start = 0;
    for (size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1) {
      std::string part = key.substr(start, dot - start);
      if (!t->contains(part)) t->insert(part, toml::table{});
      toml::node* n = t->get(part);
      if (!n->is_table()) fail("--set", key, "'" + part + "' is not a table");
      t = n->as_table();
    }
    t->insert_or_assign(key.substr(start), *parsed.get("v"));
    applied += (applied.empty() ? "" : " ") + kv;
  }
  Scene sc;
  sc.path = path;
  sc.text = applied.empty() ? text : text + "\n# --set " + applied + "\n";
  Section top(path, &root, "");

  // [scene]
  {
    Section s = top.sub("scene");
    sc.name = s.string("name", fs::path(path).stem().string());
    sc.frames = uint32_t(s.integer("frames", 1, 1, 1000000));
    sc.seed = uint64_t(s.integer("seed", 1, 0, INT64_MAX));
    sc.precision = s.string("precision", "float", {"float", "double"});
    s.finish();
  }
  if (ov.frames) sc.frames = *ov.frames;

  // [assets]
  {
    Section s = top.sub("assets");
    auto& a = sc.assets;
    a.kind = s.string("kind", "procedural", {"procedural", "sdk11", "cyhair", "tfx"});
    a.dirKey = s.string("dir", "");
    a.files = s.strings("files");
    a.meshes = s.strings("meshes");
    a.triangulation = s.string("triangulation", "");
    a.scale = s.number("scale", 1.0, 0.0, 1e6, true);
    a.replicate = uint32_t(s.integer("replicate", 1, 1, 1000));
    a.replicateOffset = s.vec3("replicate_offset", {0, 0, 0});
    Section p = s.sub("procedural");
    if (p.present() && a.kind != "procedural") p.failAt(nullptr, "", "an [assets.procedural] table needs assets.kind = \"procedural\"");
    a.procedural.guides = uint32_t(p.integer("guides", 166, 1, 100000));
    a.procedural.verticesMin = uint32_t(p.integer("vertices_min", 12, 3, 4096));
    a.procedural.verticesMax = uint32_t(p.integer("vertices_max", 20, 3, 4096));
    if (a.procedural.verticesMax < a.procedural.verticesMin)
      p.failAt(p.node("vertices_max"), "vertices_max", "must be at least vertices_min");
    a.procedural.length = p.number("length", 9.0, 0.0, 1e6, true);
    p.finish();
    Section k = s.sub("sdk11");
    if (k.present() && a.kind != "sdk11") k.failAt(nullptr, "", "an [assets.sdk11] table needs assets.kind = \"sdk11\"");
    a.hairFile = k.string("hair", "hair_vertices.txt");
    a.collisionFile = k.string("collisions", "collision_objects.txt");
    a.flipZ = k.boolean("flip_z", true);
    a.shortHair = k.boolean("short_hair", false);
    k.finish();
    s.finish();
    if ((a.kind == "cyhair" || a.kind == "tfx") && a.files.empty())
      fail(path, "", cat("key 'assets.files': assets.kind = \"", a.kind, "\" needs at least one strand file"));
    // Folder resolution: --assets, HAIRREF_ASSETS (non-procedural scenes), assets.dir.
    fs::path sceneDir = fs::path(path).parent_path();
    if (!ov.assetsDir.empty()) a.dir = ov.assetsDir;
    else if (const char* env = std::getenv("HAIRREF_ASSETS"); env && *env && a.kind != "procedural") a.dir = env;
    else if (!a.dirKey.empty()) a.dir = (fs::path(a.dirKey).is_absolute() ? fs::path(a.dirKey) : sceneDir / a.dirKey).lexically_normal().string();
    if (a.kind != "procedural" && a.dir.empty())
      fail(path, "", "this scene reads asset files but names no folder: pass --assets DIR, set HAIRREF_ASSETS, or set assets.dir");
  }

  // [[obstacles]]
  if (const toml::array* arr = top.tableArray("obstacles")) {
    int i = 0;
    for (auto& e : *arr) {
      Section o(path, e.as_table(), cat("obstacles[", i++, "]."));
      ObstacleSpec os;
      os.kind = o.string("kind", "sphere", {"sphere", "cylinder", "capsule"});
      os.name = o.string("name", cat("obstacle", i - 1));
      os.centre = o.vec3("centre", {0, 0, 0});
      if (o.has("radius")) {
        double r = o.number("radius", 1, 0, 1e9, true);
        os.radii = {r, r, r};
      }
      os.radii = o.vec3("radii", os.radii, 1e-9, 1e9);
      os.rotationRad = o.vec3("rotation", {0, 0, 0}, -100, 100);
      os.halfLength = o.number("half_length", 0.5, 0.0, 1e6);
      os.labels = o.strings("labels");
      o.finish();
      sc.extraObstacles.push_back(os);
    }
  }

  // [animation]
  {
    Section s = top.sub("animation");
    auto& a = sc.animation;
    a.kind = s.string("kind", "none", {"none", "recorded", "scripted"});
    a.file = s.string("file", "");
    a.accumulate = s.string("mode", "delta", {"delta", "absolute"}) == "delta";
    a.amplitudeDeg = s.number("amplitude_deg", 20.0, -3600, 3600);
    a.translation = s.vec3("translation", {0, 0, 0});
    a.periodFrames = s.number("period_frames", 60.0, 0.0, 1e9, true);
    if (a.kind == "recorded" && a.file.empty()) s.failAt(s.node("kind"), "kind", "animation.kind = \"recorded\" needs animation.file");
    s.finish();
  }

  // [effects]
  bool windOn = false, interhairOn = false, curlsEffect = false;
  SimConfig& sim = sc.sim;
  {
    Section s = top.sub("effects");
    sc.gravity = s.boolean("gravity", true);
    sim.collisions = s.boolean("collisions", true);
    windOn = s.boolean("wind", false);
    interhairOn = s.boolean("interhair", false);
    curlsEffect = s.boolean("curls", false);
    s.finish();
  }

  // [sim]
  {
    Section s = top.sub("sim");
    auto& ip = sim.integrate;
    sc.profile = s.string("profile", "custom", {"custom", "sdk11", "talk"});
    const bool sdk = sc.profile == "sdk11";
    if (sdk) {
      // The sdk11 profile is the SDK's passes with the SDK's constants; a generic knob
      // there would be silently meaningless, so it is an error.
      for (const char* k : {"substeps", "damping", "damping_per_stiffness", "gravity", "gravity_base", "gravity_per_softness",
                            "wind_base", "wind_per_softness", "slow_speed", "slow_stiffness_scale", "fast_speed",
                            "fast_force_scale", "rest_pull", "rest_pull_range", "order", "tolerance", "max_iterations",
                            "compliance", "jacobi_relax", "stiffness", "tip_stiffness_scale", "no_move_pull",
                            "initial_projection", "skip_static", "perturb_seed"})
        if (s.has(k))
          s.failAt(s.node(k), k,
                   "belongs to the generic solvers; the sdk11 profile runs the SDK's own passes with its constants "
                   "(set sim.profile = \"custom\" to tune it, or see docs/sdk11.md for the sdk11 keys)");
      sim.profile = SimProfile::kSdk11;
      auto& h = sim.sdk11;
      h.g_GravityStrength = float(s.number("gravity_strength", 0.5, 0.0, 1e6));
      h.fixes.sphereCentre = s.boolean("fix_sphere_centre", false);
      h.fixes.cylinderAxis = s.boolean("fix_cylinder_axis", false);
      h.fixes.frameAngle = s.boolean("fix_frame_angle", false);
      h.fixes.filterFractionBits = int(s.integer("filter_fraction_bits", 0, 0, 23));
      h.g_addGravity = sc.gravity;
      h.g_collisions = sim.collisions;
      h.g_applyHForce = windOn;
      h.g_useShortHair = sc.assets.shortHair;
    }
    ip.dt = s.number("dt", 0.1, 0.0, 10.0, true);
    ip.substeps = int(s.integer("substeps", 1, 1, 1000));
    ip.damping = s.number("damping", 0.02, 0.0, 1.0);
    ip.dampingPerStiffness = s.number("damping_per_stiffness", 0.0, 0.0, 1.0);
    ip.gravity = s.vec3("gravity", {0.0, -9.8, 0.0}, -1e6, 1e6);
    if (!sc.gravity) ip.gravity = {0, 0, 0};
    ip.gravityBase = s.number("gravity_base", 1.0, 0.0, 1e3);
    ip.gravityPerSoftness = s.number("gravity_per_softness", 0.0, -1e3, 1e3);
    ip.windBase = s.number("wind_base", 1.0, 0.0, 1e3);
    ip.windPerSoftness = s.number("wind_per_softness", 0.0, -1e3, 1e3);
    ip.slowSpeed = s.number("slow_speed", 0.0, 0.0, 1e6);
    ip.slowStiffnessScale = s.number("slow_stiffness_scale", 1.0, 0.0, 1e3);
    ip.fastSpeed = s.number("fast_speed", 1e30, 0.0, 1e30);
    ip.fastForceScale = s.number("fast_force_scale", 1.0, 0.0, 1e3);
    ip.restPull = s.number("rest_pull", 0.0, 0.0, 1.0);
    ip.restPullRange = s.number("rest_pull_range", 0.0, 0.0, 1e6);
    auto& dp = sim.distance;
    dp.iterations = int(s.integer("iterations", 20, 0, 100000));
    std::string order = s.string("order", "even_odd", {"even_odd", "odd_even", "gauss_seidel", "jacobi", "xpbd"});
    dp.order = order == "even_odd" ? DistanceOrder::kEvenOdd : order == "odd_even" ? DistanceOrder::kOddEven
             : order == "gauss_seidel" ? DistanceOrder::kGaussSeidel : order == "jacobi" ? DistanceOrder::kJacobi : DistanceOrder::kXpbd;
    dp.tolerance = s.number("tolerance", 0.0, 0.0, 1.0);
    dp.maxIterations = int(s.integer("max_iterations", 100000, 1, 10000000));
    dp.compliance = s.number("compliance", 0.0, 0.0, 1e6);
    dp.jacobiRelax = s.number("jacobi_relax", 1.0, 0.0, 2.0, true);
    sim.stiffness = s.number("stiffness", 0.0, 0.0, 1.0);
    sim.tipStiffnessScale = s.number("tip_stiffness_scale", 1.0, 0.0, 10.0);
    sc.stiffnessMap = s.string("stiffness_map", "");
    sim.noMovePull = s.number("no_move_pull", 0.525, 0.0, 1.0);
    sim.skipStatic = s.boolean("skip_static", true);
    sim.diagnostics = s.boolean("diagnostics", true);
    sim.skipUnmovedHead = sim.skipStatic;  // one key: skip what cannot change a bit
    sim.initialProjection = int(s.integer("initial_projection", 0, 0, 1000000));
    sim.perturbSeed = uint64_t(s.integer("perturb_seed", 0, 0, INT64_MAX));
    sim.updateFrames = s.boolean("frames", false);
    sim.seed = sc.seed;
    if (sdk) {
      sim.sdk11.g_timeStep = float(ip.dt);
      sim.sdk11.g_NumTotalConstraintIterations = dp.iterations;
      sim.updateFrames = true;  // the shader always maintains g_coordinateFrames
    }
    s.finish();
  }

  // [inject]: numerical variants a GPU build may legitimately use, and deliberate bugs;
  // for the oracle's discrimination suite (tests/discrimination_test.cpp), never a profile.
  {
    Section s = top.sub("inject");
    sim.integrate.fma = s.boolean("fma", false);
    sim.integrate.reassociate = s.boolean("reassociate", false);
    sim.distance.approxRsqrt = s.boolean("approx_rsqrt", false);
    sim.collisionPushSign = s.boolean("collision_sign_flip", false) ? -1.0 : 1.0;
    sc.interpolate.strandIndexOffset = int(s.integer("strand_index_offset", 0, -1000000, 1000000));
    s.finish();
  }

  // [shape]
  {
    Section s = top.sub("shape");
    auto& sp = sim.shape;
    std::string m = s.string("method", "none", {"none", "angular", "sdk11_springs"});
    sp.method = m == "none" ? ShapeMethod::kNone : m == "angular" ? ShapeMethod::kAngular : ShapeMethod::kSdk11Springs;
    sp.stiffness = s.number("stiffness", 0.5, 0.0, 1.0);
    sp.scaleByVertexStiffness = s.boolean("scale_by_vertex_stiffness", false);
    sp.frameBlend = s.number("frame_blend", 0.1, 0.0, 1.0);
    s.finish();
  }

  // [collide]
  {
    Section s = top.sub("collide");
    if (s.boolean("mesh_sdf", false)) {
      MeshSdfParams mp;
      mp.voxel = s.number("sdf_voxel", 0.0, 0.0, 1e6);
      mp.bandVoxels = s.number("sdf_band", 3.0, 1.0, 100.0);
      sim.meshSdf = mp;
    } else {
      s.number("sdf_voxel", 0.0, 0.0, 1e6);
      s.number("sdf_band", 3.0, 1.0, 100.0);
    }
    s.finish();
  }

  // [interhair]
  {
    Section s = top.sub("interhair");
    // A table with its effect off is validated but builds nothing (so --set can switch it off).
    if (interhairOn || s.present()) {
      DensityParams d;
      d.grid = int(s.integer("grid", 32, 2, 512));
      d.pad = s.number("pad", 0.15, 0.0, 10.0);
      d.blurRadius = int(s.integer("blur_radius", 5, 0, 64));
      d.blurSigma = s.number("blur_sigma", 4.0, 0.0, 1e3, true);
      d.threshold = s.number("threshold", 10.4, 0.0, 1e9);
      d.strength = s.number("strength", 0.001, 0.0, 1e6);
      std::string f = s.string("force", "gradient", {"gradient", "bertails", "off"});
      d.force = f == "gradient" ? DensityForce::kGradient : f == "bertails" ? DensityForce::kBertails : DensityForce::kOff;
      d.obstacles = s.boolean("obstacles", false);
      d.obstacleDensity = s.number("obstacle_density", 20.0, 0.0, 1e9);
      d.worldUnits = s.string("units", "cell", {"cell", "world"}) == "world";
      if (interhairOn) sim.density = d;
    }
    s.finish();
  }

  // [wind]
  if (sim.profile == SimProfile::kSdk11) {
    // The SDK's fluid (sdk11_fluid.h): its host values, under the same key names.
    Section s = top.sub("wind");
    sdk11::FluidParams& f = sim.sdk11.fluid;
    f.size = int(s.integer("grid", 32, 4, 256));
    const Vec3d d = s.vec3("direction", {0.75089055, 0.12556140, 0.64838076}, -1e6, 1e6);
    if (length(d) == 0) s.failAt(s.node("direction"), "direction", "wind direction is the zero vector");
    f.g_windVector = Vec3f(float(d.x), float(d.y), float(d.z));
    f.g_WindForce = float(s.number("impulse", 0.05, 0.0, 1e6));
    f.g_windImpulseRandomness = float(s.number("variation", 0.16, 0.0, 10.0));
    f.g_windImpulseRandomnessSmoothingInterval = int(s.integer("smooth_frames", 15, 1, 100000));
    f.timestep = float(s.number("time_step", 2.0, 0.0, 1e3, true));
    f.jacobiIterations = int(s.integer("jacobi_iterations", 2, 0, 1000000));
    f.halfFloatStorage = s.boolean("half_float", true);
    f.filterFractionBits = sim.sdk11.fixes.filterFractionBits;
    s.finish();
  } else {
    Section s = top.sub("wind");
    if (windOn || s.present()) {
      WindParams w;
      w.grid = int(s.integer("grid", 32, 4, 512));
      w.pad = s.number("pad", 0.15, 0.0, 10.0);
      w.ambient = s.vec3("ambient", {0, 0, 0}, -1e6, 1e6);
      w.direction = s.vec3("direction", {1, 0, 0}, -1e6, 1e6);
      if (length(w.direction) == 0) s.failAt(s.node("direction"), "direction", "wind direction is the zero vector");
      w.impulse = s.number("impulse", 0.08, 0.0, 1e6);
      w.variation = s.number("variation", 0.5, 0.0, 10.0);
      w.smoothFrames = int(s.integer("smooth_frames", 15, 1, 100000));
      w.sourceRadius = s.number("source_radius", 4.0, 1e-3, 1e3);
      w.timeStep = s.number("time_step", 2.0, 0.0, 1e3, true);
      w.jacobiIterations = int(s.integer("jacobi_iterations", 6, 0, 1000000));
      w.pressureTolerance = s.number("pressure_tolerance", 0.0, 0.0, 1e3);
      w.maxPressureIterations = int(s.integer("max_pressure_iterations", 20000, 1, 10000000));
      w.hairObstacles = s.boolean("hair_obstacles", true);
      w.hairObstacleDensity = s.number("hair_obstacle_density", 4.0, 0.0, 1e9);
      w.implicitObstacles = s.boolean("implicit_obstacles", true);
      w.strength = s.number("strength", 1.0, 0.0, 1e6);
      w.worldUnits = s.string("units", "cell", {"cell", "world"}) == "world";
      w.seed = sc.seed;
      if (windOn) sim.wind = w;
    }
    s.finish();
  }

  // What the SDK 11 simulation does not have.
  if (sim.profile == SimProfile::kSdk11) {
    if (sim.shape.method != ShapeMethod::kNone)
      fail(sc.path, "shape", "the sdk11 profile has the shader's own i -> i+2 springs; remove the [shape] table (docs/sdk11.md)");
    if (sim.density)
      fail(sc.path, "effects.interhair", "the SDK 11 simulation has no inter-hair force (HairSimulateCS reads no density); "
                                         "set effects.interhair = false or use a generic profile");
    if (sim.meshSdf) fail(sc.path, "collide.mesh_sdf", "the SDK 11 shader collides with its implicits only");
    if (sim.integrate.fma || sim.integrate.reassociate || sim.distance.approxRsqrt || sim.collisionPushSign < 0)
      fail(sc.path, "inject", "the simulation variants of [inject] act on the generic solvers, not on the sdk11 passes");
  }

  // [tessellate], [interpolate] and [curls] under the sdk11 profile: the SDK's passes
  // with their constants; the generic knobs are errors, the inputs are files.
  const bool sdkGeometry = sim.profile == SimProfile::kSdk11;
  if (sdkGeometry) {
    for (const char* table : {"tessellate", "curls"})
      if (top.sub(table).present())
        top.sub(table).failAt(nullptr, "", "the sdk11 profile tessellates with the SDK's B-spline passes and takes curls from "
                                           "its own tables; remove this table (interpolate.curly turns the SDK's curls on)");
    Section s = top.sub("interpolate");
    for (const char* k : {"method", "strands_per_guide", "strands_per_triangle", "clump_width", "clump_root", "clump_tip", "width",
                          "tip_width", "width_jitter", "deviations", "deviation_scale", "density_map", "thickness_map",
                          "lod_density_map", "lod_thickness_map", "density_channel", "thickness_channel", "lod", "lod_distance",
                          "collision_fix", "blend_vertices", "table_size"})
      if (s.has(k))
        s.failAt(s.node(k), k,
                 "belongs to the generic interpolation; the sdk11 profile runs the SDK's HYBRID passes with its constants "
                 "(keys: clump_counts, wisp_counts, thickness_clump, thickness_barycentric, curly; docs/sdk11.md)");
    Sdk11GeometrySpec& g = sc.sdk11Geometry;
    for (const char* k : {"clump_counts", "wisp_counts", "thickness_clump", "thickness_barycentric"}) g.filesNamed |= s.has(k);
    g.clumpCounts = s.string("clump_counts", g.clumpCounts);
    g.wispCounts = s.string("wisp_counts", g.wispCounts);
    g.thicknessClump = s.string("thickness_clump", g.thicknessClump);
    g.thicknessBarycentric = s.string("thickness_barycentric", g.thicknessBarycentric);
    g.curly = s.boolean("curly", false);
    s.finish();
    if (curlsEffect) fail(sc.path, "effects.curls", "the sdk11 profile's curls are interpolate.curly (the SDK's g_bCurlyHair)");
  }
  // [tessellate]
  if (!sdkGeometry) {
    Section s = top.sub("tessellate");
    std::string m = s.string("method", "catmull_rom", {"catmull_rom", "bspline", "linear"});
    sc.tessellate.basis = m == "catmull_rom" ? CurveBasis::kCatmullRom : m == "bspline" ? CurveBasis::kBSpline : CurveBasis::kLinear;
    std::string par = s.string("parameterization", "uniform", {"uniform", "centripetal", "chordal"});
    sc.tessellate.alpha = par == "uniform" ? 0.0 : par == "centripetal" ? 0.5 : 1.0;
    sc.tessellate.segments = int(s.integer("segments", 2, 1, 256));
    s.finish();
  }

  // [interpolate]
  bool curlsOn = false;
  if (!sdkGeometry) {
    Section s = top.sub("interpolate");
    auto& p = sc.interpolate;
    std::string m = s.string("method", "clump", {"clump", "multi", "both"});
    p.method = m == "clump" ? InterpMethod::kClump : m == "multi" ? InterpMethod::kMulti : InterpMethod::kBoth;
    p.strandsPerGuide = int(s.integer("strands_per_guide", 16, 0, 4096));
    p.strandsPerTriangle = int(s.integer("strands_per_triangle", 16, 0, 4096));
    p.clumpWidth = s.number("clump_width", 0.5, 0.0, 1e6);
    p.clumpRoot = s.number("clump_root", 0.7, 0.0, 100.0);
    p.clumpTip = s.number("clump_tip", 0.05, 0.0, 100.0);
    p.width = s.number("width", 0.02, 0.0, 1e6, true);
    p.tipWidth = s.number("tip_width", 0.3, 0.0, 10.0);
    p.widthJitter = s.number("width_jitter", 0.25, 0.0, 0.99);
    p.deviations = s.boolean("deviations", false);
    p.deviationScale = s.number("deviation_scale", 0.1, 0.0, 1e6);
    sc.densityMap = s.string("density_map", "");
    sc.thicknessMap = s.string("thickness_map", "");
    sc.lodDensityMap = s.string("lod_density_map", "");
    sc.lodThicknessMap = s.string("lod_thickness_map", "");
    p.densityChannel = int(s.integer("density_channel", 0, 0, 3));
    p.thicknessChannel = int(s.integer("thickness_channel", 1, 0, 3));
    p.lod = s.boolean("lod", false);
    p.lodDistance = s.number("lod_distance", 20.0, 0.0, 1e9, true);
    p.collisionFix = s.boolean("collision_fix", false);
    p.blendVertices = int(s.integer("blend_vertices", 60, 1, 100000));
    p.tableSize = int(s.integer("table_size", 1024, 1, 1 << 24));
    p.seed = sc.seed;
    s.finish();
    curlsOn = curlsEffect;
  }
  // [curls]
  if (!sdkGeometry) {
    Section s = top.sub("curls");
    auto& p = sc.interpolate;
    p.curls = curlsOn;
    p.curlTable = s.string("mode", "helix", {"helix", "table"}) == "table";
    p.curlRadius = s.number("radius", 0.1, 0.0, 1e6);
    p.curlTurns = s.number("turns", 6.0, 0.0, 1e6);
    if (const toml::node* n = s.node("points")) {
      const toml::array* a = n->as_array();
      if (!a) s.failAt(n, "points", "expected an array of [x, y] pairs");
      for (auto& e : *a) {
        const toml::array* xy = e.as_array();
        if (!xy || xy->size() != 2 || !xy->get(0)->is_number() || !xy->get(1)->is_number())
          s.failAt(&e, "points", "each curl control point is [x, y]");
        p.curlPoints.push_back({float(xy->get(0)->value<double>().value()), float(xy->get(1)->value<double>().value())});
      }
    }
    if (p.curls && p.curlTable && p.curlPoints.size() < 4)
      s.failAt(s.node("mode"), "mode", "curls.mode = \"table\" needs curls.points with at least 4 control points (SDK 11: 13)");
    s.finish();
  }

  // [render] under the sdk11 profile: the sample's frame (render/sdk11_render.h), its
  // camera, light and shading presets fixed in code.
  if (sdkGeometry) {
    for (const char* table : {"camera", "light", "shading", "shadows"})
      if (top.sub(table).present())
        top.sub(table).failAt(nullptr, "", "the sdk11 profile renders with the SDK's camera, light, presets and shadows; "
                                           "remove this table (render.preset, render.shadows choose among the SDK's own)");
    Section s = top.sub("render");
    for (const char* k : {"ssaa", "geometry", "draw_obstacles", "transparency", "hair_alpha", "peel_layers", "embree_isa"})
      if (s.has(k)) s.failAt(s.node(k), k, "belongs to the generic renderer; the sdk11 frame is the SDK's (MSAA, opaque hair)");
    sdk11::Sdk11RenderParams& r = sc.sdk11Render;
    // The SDK's 8x MSAA by default; 4 for a device without 8x (lavapipe draws 1 or 4 samples).
    const int64_t samples = s.integer("samples", 8, 1, 16);
    if (standardSamplePattern(int(samples)).empty())
      s.failAt(s.node("samples"), "samples", cat(samples, " is not a D3D11 standard sample count (1, 2, 4, 8, 16)"));
    r.samples = int(samples);
    r.width = int(s.integer("width", 1024, 1, 16384));
    r.height = int(s.integer("height", 768, 1, 16384));
    r.preset = int(s.integer("preset", 0, 0, 2));
    r.shadows = s.boolean("shadows", true);
    r.floor = s.boolean("floor", true);
    r.face = s.boolean("face", true);
    r.fixShadowMirror = s.boolean("fix_shadow_mirror", false);
    s.finish();
    sc.render.width = r.width;
    sc.render.height = r.height;
  }
  // [render], [camera], [light], [shading]
  if (!sdkGeometry) {
    Section s = top.sub("render");
    auto& r = sc.render;
    r.width = int(s.integer("width", 640, 1, 16384));
    r.height = int(s.integer("height", 480, 1, 16384));
    int64_t samples = s.integer("samples", 4, 1, 16);
    if (standardSamplePattern(int(samples)).empty())
      s.failAt(s.node("samples"), "samples", cat(samples, " is not a D3D11 standard sample count (1, 2, 4, 8, 16)"));
    r.samples = int(samples);
    r.ssaa = int(s.integer("ssaa", 1, 1, 8));
    r.hairGeometry = s.string("geometry", "ribbons", {"ribbons", "curves"}) == "curves" ? HairGeometry::kCurves : HairGeometry::kRibbons;
    r.drawObstacles = s.boolean("draw_obstacles", true);
    std::string tr = s.string("transparency", "opaque", {"opaque", "exact", "peel", "a2c"});
    r.transparency = tr == "opaque" ? Transparency::kOpaque : tr == "exact" ? Transparency::kExact : tr == "peel" ? Transparency::kPeel
                                                                                                              : Transparency::kAlphaToCoverage;
    r.hairAlpha = s.number("hair_alpha", 1.0, 0.0, 1.0);
    r.peelLayers = int(s.integer("peel_layers", 4, 1, 1000));
    r.embreeIsa = s.string("embree_isa", "sse4.2", {"sse2", "sse4.2", "avx", "avx2", "avx512", "native"});
    s.finish();
    Section sh = top.sub("shadows");
    auto& sp = r.shadow;
    std::string m = sh.string("method", "none", {"none", "pcf", "osm", "dom", "transmittance"});
    sp.method = m == "none" ? ShadowMethod::kNone : m == "pcf" ? ShadowMethod::kPcf : m == "osm" ? ShadowMethod::kOsm
              : m == "dom" ? ShadowMethod::kDom : ShadowMethod::kTransmittance;
    sp.osmSlices = int(sh.integer("osm_slices", 16, 1, 1024));
    sp.domLayers = int(sh.integer("dom_layers", 3, 1, 64));
    sp.domSpacing = sh.number("dom_spacing", 0.5, 0.0, 1e6, true);
    sp.excludeSelf = sh.boolean("exclude_self", false);
    sp.mapSize = int(sh.integer("map_size", 1024, 8, 16384));
    sp.pcfTaps = int(sh.integer("pcf_taps", 36, 1, 1024));
    sp.weighted = sh.boolean("weighted", true);
    sp.sigma = sh.number("sigma", 8.0, 0.0, 1e6);
    sp.bias = sh.number("bias", 1e-3, 0.0, 1e6);
    sp.perVertex = sh.boolean("per_vertex", false);
    sp.opacity = sh.number("opacity", 0.3, 0.0, 1.0);
    sp.rayOffset = sh.number("ray_offset", 1e-4, 0.0, 1e6);
    sh.finish();
    Section c = top.sub("camera");
    sc.cameraAuto = c.boolean("auto", false);
    r.camera.eye = c.vec3("eye", r.camera.eye);
    r.camera.target = c.vec3("target", r.camera.target);
    r.camera.up = c.vec3("up", r.camera.up);
    r.camera.fovYDeg = c.number("fov_deg", 40, 0.0, 179.0, true);
    if (length(r.camera.target - r.camera.eye) == 0) c.failAt(c.node("eye"), "eye", "camera eye and target coincide");
    c.finish();
    Section l = top.sub("light");
    r.light.direction = l.vec3("direction", r.light.direction);
    if (length(r.light.direction) == 0) l.failAt(l.node("direction"), "direction", "light direction is the zero vector");
    r.light.color = l.vec3("color", r.light.color, 0.0, 1e6);
    l.finish();
    Section h = top.sub("shading");
    r.shading.hairColor = h.vec3("hair_color", r.shading.hairColor, 0.0, 1e6);
    r.shading.ka = h.number("ka", r.shading.ka, 0.0, 1e6);
    r.shading.kd = h.number("kd", r.shading.kd, 0.0, 1e6);
    r.shading.ks = h.number("ks", r.shading.ks, 0.0, 1e6);
    std::string preset = h.string("preset", "", {"", "sdk11_6", "sdk11_30", "sdk11_60"});
    if (!preset.empty()) {
      // The primary specular powers of the SDK's three presets (6, 30, 60) with hairref's
      // generic highlight model; the SDK's full presets are the sdk11 frame's (render.preset).
      r.shading.specPower = preset == "sdk11_6" ? 6 : preset == "sdk11_30" ? 30 : 60;
      r.shading.primaryShift = 0.0;
      r.shading.primaryJitter = 0.3;
      r.shading.noiseAmount = 0.1;
      r.shading.secondaryShift = -0.3;
      r.shading.secondaryJitter = 0.4;
      r.shading.ks2 = 0.5 * r.shading.ks;
      r.shading.specPower2 = r.shading.specPower / 4;
    }
    r.shading.specPower = h.number("spec_power", r.shading.specPower, 0.0, 1e4, true);
    r.shading.ks2 = h.number("ks2", r.shading.ks2, 0.0, 1e6);
    r.shading.specPower2 = h.number("spec_power2", r.shading.specPower2, 0.0, 1e4, true);
    r.shading.primaryShift = h.number("primary_shift", r.shading.primaryShift, -10, 10);
    r.shading.secondaryShift = h.number("secondary_shift", r.shading.secondaryShift, -10, 10);
    r.shading.primaryJitter = h.number("primary_jitter", r.shading.primaryJitter, 0, 10);
    r.shading.secondaryJitter = h.number("secondary_jitter", r.shading.secondaryJitter, 0, 10);
    r.shading.noiseAmount = h.number("noise", r.shading.noiseAmount, 0, 10);
    sc.hairTexture = h.string("hair_texture", "");
    r.shading.meshColor = h.vec3("mesh_color", r.shading.meshColor, 0.0, 1e6);
    r.shading.background = h.vec3("background", r.shading.background, 0.0, 1e6);
    h.finish();
  }

  // [dump]
  {
    Section s = top.sub("dump");
    auto names = s.strings("buffers");
    if (!names.empty() && !(names.size() == 1 && names[0] == "all")) {
      sc.dump.all = false;
      sc.dump.names = names;
    }
    s.finish();
  }
  top.finish();
  return sc;
}

}  // namespace hairref
