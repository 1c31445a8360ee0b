#include "io/procedural.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/rng.h"

namespace hairref {

std::string ProceduralParams::str() const {
  std::ostringstream os;
  os << "guides=" << guides << " vertices=" << verticesMin << ".." << verticesMax << " length=" << length;
  return os.str();
}

namespace {
Obstacle ellipsoid(const std::string& name, Vec3d c, Vec3d r, bool head) {
  Obstacle o;
  o.kind = Obstacle::Kind::kSphere;
  o.name = name;
  o.labels = {name, "barycentricObstacle"};
  if (head) o.labels.insert("head");
  o.toHair = Mat4::scale(r.x, r.y, r.z) * Mat4::translation(c.x, c.y, c.z);
  o.toObject = o.toHair.inverse();
  return o;
}

// Scalp region: top and back of the head, away from the face (face toward -z).
bool onScalp(const Vec3d& n) { return n.y > -0.15 && !(n.z < -0.35 && n.y < 0.55); }
}  // namespace

HairAsset makeProceduralAsset(const ProceduralParams& p, uint64_t seed) {
  HairAsset a;
  a.name = "procedural";
  a.source = "built-in procedural head";
  const Vec3d headC(0.0, 1.1, 0.15), headR(2.4, 2.8, 3.0);
  a.obstacles.push_back(ellipsoid("head", headC, headR, true));
  a.obstacles.push_back(ellipsoid("neck", {0.0, -1.5, 0.5}, {1.6, 2.8, 1.6}, false));
  a.obstacles.push_back(ellipsoid("body", {0.0, -4.45, 1.3}, {4.5, 1.8, 1.95}, false));

  // Fibonacci points on the unit sphere, filtered to the scalp; N grows until enough
  // survive, then an evenly spaced subset of exactly `guides` is kept.
  const double golden = 3.14159265358979323846 * (3.0 - std::sqrt(5.0));
  std::vector<Vec3d> dirs;
  for (uint32_t n = p.guides; dirs.size() < p.guides; n += std::max(1u, p.guides / 8)) {
    dirs.clear();
    for (uint32_t i = 0; i < n; ++i) {
      double y = 1.0 - 2.0 * (double(i) + 0.5) / double(n);
      double r = std::sqrt(std::max(0.0, 1.0 - y * y));
      Vec3d d(std::cos(golden * i) * r, y, std::sin(golden * i) * r);
      if (onScalp(d)) dirs.push_back(d);
    }
  }
  const Vec3d fall = normalize(Vec3d(0.0, -1.0, 0.45));  // down and toward the back
  std::vector<Vec4f> strand;
  for (uint32_t g = 0; g < p.guides; ++g) {
    const Vec3d n = dirs[size_t(double(g) * double(dirs.size()) / double(p.guides))];
    RngKey key{seed, g, 0, Purpose::kProcedural};
    uint32_t span = p.verticesMax - p.verticesMin + 1;
    uint32_t count = p.verticesMin + uint32_t(uniform01(key, 0) * float(span)) % span;
    double len = p.length * (0.8 + 0.2 * double(uniform01(key, 1)));
    double seg = len / double(count - 1);
    // Root just outside the scalp, along the ellipsoid's normal.
    Vec3d root = headC + mul(n, headR) * 1.02;
    Vec3d normal = normalize(Vec3d(n.x / headR.x, n.y / headR.y, n.z / headR.z));
    strand.clear();
    Vec3d x = root;
    for (uint32_t k = 0; k < count; ++k) {
      strand.push_back(Vec4f(float(x.x), float(x.y), float(x.z), 0.0f));
      double t = double(k) / double(count - 1);
      double blend = std::min(1.0, std::sqrt(t * 2.2));
      Vec3d d = normalize(normal * (1.0 - blend) + fall * blend);
      x = x + d * seg;
    }
    setSdkPinFlags(strand);
    a.addStrand(strand);
    // Root uv: spherical coordinates of the scalp direction.
    a.rootUv.push_back({float(std::atan2(n.x, n.z) / (2.0 * 3.14159265358979323846) + 0.5),
                        float(std::acos(std::clamp(n.y, -1.0, 1.0)) / 3.14159265358979323846)});
  }
  a.notes.push_back("procedural asset: head/neck/body ellipsoids, guides on a Fibonacci lattice of the scalp");
  return a;
}

}  // namespace hairref
