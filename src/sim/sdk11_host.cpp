#include "sim/sdk11_host.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace hairref::sdk11 {

std::string HostParams::str() const {
  std::string s = cat("UpdateParticlesSimulate dt=", g_timeStep, " iterations=", g_NumTotalConstraintIterations,
                      " gravity_strength=", g_GravityStrength, g_addGravity ? "" : " (gravity off)",
                      " spring_multiplier=", g_angularSpringStiffnessMultiplier, " blend_axis=", g_blendAxis,
                      g_applyHForce ? " wind" : "", g_useShortHair ? " short_hair" : "");
  if (fixes.sphereCentre) s += " fix_sphere_centre";
  if (fixes.cylinderAxis) s += " fix_cylinder_axis";
  if (fixes.frameAngle) s += " fix_frame_angle";
  if (fixes.filterFractionBits) s += cat(" filter_fraction_bits=", fixes.filterFractionBits);
  return s;
}

Float4x4 d3dxScaling(float sx, float sy, float sz) {
  Float4x4 r;
  r.m[0][0] = sx;
  r.m[1][1] = sy;
  r.m[2][2] = sz;
  return r;
}
Float4x4 d3dxRotationX(float a) {
  Float4x4 r;
  const float c = std::cos(a), s = std::sin(a);
  r.m[1][1] = c; r.m[1][2] = s; r.m[2][1] = -s; r.m[2][2] = c;
  return r;
}
Float4x4 d3dxRotationY(float a) {
  Float4x4 r;
  const float c = std::cos(a), s = std::sin(a);
  r.m[0][0] = c; r.m[0][2] = -s; r.m[2][0] = s; r.m[2][2] = c;
  return r;
}
Float4x4 d3dxRotationZ(float a) {
  Float4x4 r;
  const float c = std::cos(a), s = std::sin(a);
  r.m[0][0] = c; r.m[0][1] = s; r.m[1][0] = -s; r.m[1][1] = c;
  return r;
}
Float4x4 d3dxTranslation(float tx, float ty, float tz) {
  Float4x4 r;
  r.m[3] = {tx, ty, tz, 1.0f};
  return r;
}
Float4x4 fromRowMajor(const std::array<float, 16>& v) {
  Float4x4 r;
  for (size_t i = 0; i < 4; ++i)
    for (size_t j = 0; j < 4; ++j) r.m[i][j] = v[i * 4 + j];
  return r;
}

namespace {
Float4x4 toFloat(const Mat4& d) {
  Float4x4 r;
  for (size_t i = 0; i < 4; ++i)
    for (size_t j = 0; j < 4; ++j) r.m[i][j] = float(d.m[i][j]);
  return r;
}
// The host's rotateVector (Hair.cpp): the shader's matrix, 1e-5 thresholds (SMALL_NUMBER),
// and its own left-to-right vectorMatrixMultiply.
Vec3f hostRotateVector(const Vec3f& axis, float theta, const Vec3f& prev) {
  if (d3dxLength(axis - prev) < 0.00001f || theta < 0.00001f) return prev;
  return mulPointHost(prev, rotationMatrix(axis, theta));
}
}  // namespace

std::vector<float> createForceVB(const HairAsset& a, const Image8* map, bool shortHair) {
  const int shortStiffHairLength = shortHair ? 10 : 15;
  const float flex = 0.0f, stiff = 1.0f;
  const int blendRegion = 8, stiffRegion = shortHair ? 5 : 9;
  const float hairStiffnessMultiplier = shortHair ? 0.15f : 1.0f;
  const int blendBegin = int(stiffRegion - blendRegion / 2.0), blendEnd = int(stiffRegion + blendRegion / 2.0);
  std::vector<float> k(a.positions.size(), 0.0f);
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    float hairTexStiffness = 0.0f;
    if (map && map->width > 0 && map->height > 0 && s < a.rootUv.size()) {
      // Truncation, no half-texel offset; a negative coordinate clamps to 0 here.
      auto texel = [](float uv, int size) {
        const float t = uv * float(size);
        const unsigned x = t <= 0.0f ? 0u : unsigned(t);
        return std::min(x, unsigned(size - 1));
      };
      const unsigned x = texel(a.rootUv[s].x, map->width), y = texel(a.rootUv[s].y, map->height);
      const uint8_t red = map->texels[(size_t(y) * size_t(map->width) + x) * size_t(map->channels)];
      hairTexStiffness = (float(red) * (1.0f / 255.0f)) * hairStiffnessMultiplier;
    }
    const uint32_t rootV = a.strandOffsets[s];
    const int strandLength = int(a.strandSize(s));
    for (uint32_t v = rootV; v < a.strandOffsets[s + 1]; ++v) {
      const int local = int(v - rootV);
      if (strandLength < shortStiffHairLength && double(hairTexStiffness) > 0.1) {
        k[v] = 1.0f;
        continue;
      }
      // (1 - t) * 0.1 is a float times a double literal: the sum is in double.
      const float localStiff = float(double(hairTexStiffness * stiff) + double(1.0f - hairTexStiffness) * 0.1);
      if (local < blendBegin) {
        k[v] = localStiff;
      } else if (local >= blendEnd) {
        k[v] = flex;
      } else {
        const float blend = float(local - blendBegin) / float(blendRegion);
        k[v] = blend * flex + (1.0f - blend) * localStiff;
      }
    }
  }
  return k;
}

void createSpringLengths(const HairAsset& a, const HostParams& p, std::vector<float>* linear,
                         std::vector<std::array<float, 2>>* angular) {
  const auto& P = a.positions;
  const size_t N = P.size();
  linear->assign(N, 0.0f);
  angular->assign(N, {0.0f, 0.0f});
  auto dist = [&](size_t i, size_t j) { return d3dxLength(P[i].xyz() - P[j].xyz()); };
  for (size_t i = 0; i + 1 < N; ++i) {
    (*linear)[i] = dist(i, i + 1);
    if (i + 2 < N) (*angular)[i][0] = dist(i, i + 2);  // i = N-2 reads past the array in the SDK
  }
  const float lt = 0.25f, ht = 0.4f;
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    const int lastEndVertex = int(a.strandOffsets[s]);
    const int last = int(a.strandOffsets[s + 1]) - 1;
    for (int v = lastEndVertex; v <= last; ++v) {
      float& y = (*angular)[size_t(v)][1];
      const float ratio = float(v - lastEndVertex) / float(last - lastEndVertex);
      if (last - lastEndVertex < 5) y = 0.0f;
      else if (ratio < lt) y = p.g_AngularSpringStiffness;
      else if (ratio > ht) y = 0.0f;
      else y = float(double(p.g_AngularSpringStiffness) * (1.0 - double((ratio - lt) / (ht - lt))));
      if (!p.g_useShortHair) y = 1.0f;  // "maximum stiffness for long demo hair"
    }
  }
}

std::vector<Vec4f> initialCoordinateFrames(const HairAsset& a, MsvcRand* rand) {
  const bool haveDouble = a.sourcePositions.size() == a.positions.size();
  std::vector<Vec4f> cf(3 * a.positions.size(), Vec4f(0, 0, 0, 0));
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    for (uint32_t i = a.strandOffsets[s]; i + 1 < a.strandOffsets[s + 1]; ++i) {
      // The difference in double, then float3 (the loader's vertices are double).
      Vec3f x = haveDouble ? Vec3f(a.sourcePositions[i + 1] - a.sourcePositions[i]) : a.positions[i + 1].xyz() - a.positions[i].xyz();
      x = d3dxNormalize(x);
      Vec3f y, z;
      if (i == a.strandOffsets[s]) {
        const float rz = float(rand->next()), ry = float(rand->next()), rx = float(rand->next());
        const Vec3f randVec = d3dxNormalize(Vec3f(rx, ry, rz));
        z = d3dxNormalize(cross(x, randVec));
        y = d3dxNormalize(cross(x, z));
      } else {
        const Vec3f prevX = cf[3 * (i - 1)].xyz(), prevY = cf[3 * (i - 1) + 1].xyz(), prevZ = cf[3 * (i - 1) + 2].xyz();
        Vec3f axis = cross(x, prevX);
        const float theta = std::asin(d3dxLength(axis));
        axis = d3dxNormalize(axis);
        y = d3dxNormalize(hostRotateVector(axis, theta, prevY));
        z = d3dxNormalize(hostRotateVector(axis, theta, prevZ));
      }
      cf[3 * i] = Vec4f(x, 0.0f);
      cf[3 * i + 1] = Vec4f(y, 0.0f);
      cf[3 * i + 2] = Vec4f(z, 0.0f);
    }
  }
  return cf;
}

StrandVariables createStrandVariables(MsvcRand* rand, const HairAsset& a, bool shortHair, float thinning) {
  StrandVariables v;
  const int kN = StrandVariables::kCount;
  uint32_t maxCv = 0;
  for (uint32_t s = 0; s < a.strandCount(); ++s) maxCv = std::max(maxCv, a.strandSize(s));
  v.lengthMax = 2 * maxCv - 1;  // LoadHairFile.cpp: NUM_TESSELLATION_SEGMENTS (n - 1) + 1
  const int L = int(v.lengthMax);
  auto random01 = [&] { ++v.draws; return float(double(rand->next()) / (32767.0 + 1.0)); };
  auto boxMuller = [&](float& var1, float& var2) {
    const float u1 = random01(), u2 = random01();
    const float t = std::sqrt(-2.0f * std::log(u1));
    const float pi = 3.141592654f;  // D3DX_PI
    var1 = t * std::cos(2.0f * pi * u2);
    var2 = t * std::sin(2.0f * pi * u2);
  };
  // The host's uniform cubic B-spline over 2D control points: basis = the rows of its
  // matrix dotted with (u^3, u^2, u, 1) (vectorMatrixMultiply, left to right), points
  // summed from 0; u steps by float(1.0 / perSegment) in float from 0 while u < 1.
  const float M[4][4] = {{-1 / 6.0f, 3 / 6.0f, -3 / 6.0f, 1 / 6.0f},
                         {3 / 6.0f, -6 / 6.0f, 0.0f, 4 / 6.0f},
                         {-3 / 6.0f, 3 / 6.0f, 3 / 6.0f, 1 / 6.0f},
                         {1 / 6.0f, 0.0f, 0.0f, 0.0f}};
  auto sampleCurve = [&](const std::vector<std::array<float, 2>>& cvs, std::vector<std::array<float, 2>>* out) {
    const int segments = int(cvs.size()) - 3;
    const int perSegment = int(std::ceil(float(L) / float(segments)));
    const float uStep = float(1.0 / perSegment);
    const size_t start = out->size();
    for (int s = 0; s < segments; ++s)
      for (float u = 0; u < 1.0f; u += uStep) {
        const float in[4] = {u * u * u, u * u, u, 1.0f};
        std::array<float, 2> pos{0.0f, 0.0f};
        for (int c = 0; c < 4; ++c) {
          const float b = ((in[0] * M[c][0] + in[1] * M[c][1]) + in[2] * M[c][2]) + in[3] * M[c][3];
          pos[0] += b * cvs[size_t(s + c)][0];
          pos[1] += b * cvs[size_t(s + c)][1];
        }
        if (out->size() - start < size_t(L)) out->push_back(pos);
      }
  };
  // CreateStrandColors: two Box-Muller pairs per entry (the colours themselves unused).
  for (int i = 0; i < kN; ++i) {
    float h, s, val, t;
    boxMuller(h, s);
    boxMuller(val, t);
  }
  // CreateStrandLengths.
  const float minLength = 0.2f;
  for (int i = 0; i < kN; ++i) v.g_StrandLengths.push_back(random01() * (1 - minLength) + minLength);
  // CreateDeviantStrandsAndStrandSizes.
  const int numCVs = 7, numSegments = numCVs - 3;
  const float sdScale = shortHair ? 0.6f : 1.0f;
  std::vector<std::array<float, 2>> cvs(size_t(numCVs), {0.0f, 0.0f});
  for (int i = 0; i < kN; ++i) {
    const float choice = random01();
    if (choice > 0.6) {
      const float maxLength = float((1.0 - thinning) + thinning * v.g_StrandLengths[size_t(i)]);
      const int maxCV = int(std::floor(maxLength * numSegments)) + 2;
      for (int j = 2; j < numCVs; ++j) {
        float sd;
        if (choice > 0.95) sd = 1.2f;
        else if (choice > 0.8) sd = 0.8f;
        else if (maxLength > ((numCVs - 1) / numCVs) && j == numCVs - 1) sd = 100.0f;  // integer 6 / 7 = 0
        else if (j >= maxCV) sd = 4.0f;
        else sd = 0.12f;
        float x, y;
        boxMuller(x, y);
        x *= sd * sdScale;
        y *= sd * sdScale;
        cvs[size_t(j)] = {x, y};
      }
      sampleCurve(cvs, &v.g_strandDeviations);
    } else {
      v.g_strandDeviations.insert(v.g_strandDeviations.end(), size_t(L), {0.0f, 0.0f});
    }
    float size = 0.06f;  // minSize
    const float variance = 0.0208f, threshold = 0.75f;
    if (choice > 0.9) size -= variance;
    else if (choice > threshold) size = float(double(size) + (double(random01()) - 0.5) * double(variance));
    v.g_StrandSizes.push_back(size);
  }
  // CreateCurlDeviations.
  const int curlCVs = shortHair ? 10 : 13;
  const float curlSd = shortHair ? 1.2f : 1.5f;
  std::vector<std::array<float, 2>> curl(size_t(curlCVs), {0.0f, 0.0f});
  for (uint32_t g = 0; g < a.strandCount(); ++g) {
    for (int j = 4; j < curlCVs; ++j) {
      float x, y;
      boxMuller(x, y);
      curl[size_t(j)] = {x * curlSd, y * curlSd};
    }
    sampleCurve(curl, &v.g_curlDeviations);
  }
  // CreateStrandBarycentricCoordinates.
  for (int i = 0; i < kN; ++i) {
    float c1 = random01(), c2 = random01();
    if (c1 + c2 > 1) {
      c1 = float(1.0 - c1);
      c2 = float(1.0 - c2);
    }
    v.g_StrandCoordinates.push_back({c1, c2});
  }
  // CreateRandomCircularCoordinates.
  v.g_StrandCircularCoordinates.push_back({0.0f, 0.0f});
  while (v.g_StrandCircularCoordinates.size() < size_t(kN)) {
    float c1, c2;
    boxMuller(c1, c2);
    const float sd = 0.25f;
    c1 *= sd;
    c2 *= sd;
    if (std::sqrt(c1 * c1 + c2 * c2) < 1) v.g_StrandCircularCoordinates.push_back({c1, c2});
  }
  // CreateTangentJitter.
  for (int i = 0; i < kN; ++i) {
    const float j1 = float(random01() - 0.5), j2 = float(random01() - 0.5);
    v.g_TangentJitter.push_back({j1, j2});
  }
  return v;
}

std::vector<Vec3f> originalVectors(const HairAsset& a, const std::vector<Vec4f>& cf) {
  const auto& P = a.positions;
  std::vector<Vec3f> o(P.size(), Vec3f(0, 0, 0));
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    const uint32_t first = a.strandOffsets[s], end = a.strandOffsets[s + 1];
    if (end - first < 2) continue;
    o[first] = P[first + 1].xyz() - P[first].xyz();
    for (uint32_t v = first + 1; v + 1 < end; ++v) {
      // TrasformFromWorldToLocalCF(v - 1, d): (d.X, d.Y, d.Z) in the parent's initial frame.
      const Vec3f d = P[v + 1].xyz() - P[v].xyz();
      Float4x4 m;
      for (int c = 0; c < 3; ++c) {
        const Vec3f axis = cf[3 * (v - 1) + uint32_t(c)].xyz();
        m.m[0][size_t(c)] = axis.x;
        m.m[1][size_t(c)] = axis.y;
        m.m[2][size_t(c)] = axis.z;
      }
      o[v] = mulPointHost(d, m);
    }
  }
  return o;
}

std::vector<Implicit> collisionImplicits(const HairAsset& a) {
  std::vector<Implicit> out;
  bool ok = true;
  const Float4x4 invInit = inverse(toFloat(a.initialTotalTransform), &ok);
  int counts[3] = {0, 0, 0};
  for (const Obstacle& o : a.obstacles) {
    Implicit im;
    if (o.kind == Obstacle::Kind::kCapsule)
      throw Error(cat("sdk11 profile: obstacle '", o.name, "' is a capsule; the SDK's shader has spheres and cylinders only"));
    im.type = o.kind == Obstacle::Kind::kCylinder ? Implicit::Type::kCylinder
            : o.noMove() ? Implicit::Type::kSphereNoMove : Implicit::Type::kSphere;
    im.barycentricObstacle = o.interpolationObstacle();
    if (o.hasSdkRecord) {
      Float4x4 t = multiply(d3dxScaling(o.sdkScale.x, o.sdkScale.y, o.sdkScale.z), d3dxRotationX(o.sdkRotation.x));
      t = multiply(t, d3dxRotationY(o.sdkRotation.y));
      t = multiply(t, d3dxRotationZ(o.sdkRotation.z));
      t = multiply(t, d3dxTranslation(o.sdkTranslation.x, o.sdkTranslation.y, o.sdkTranslation.z));
      im.InitialTransform = multiply(t, invInit);
    } else {
      im.InitialTransform = toFloat(o.toHair);
    }
    // The host asserts size() < MAX_IMPLICITS: at most 9 of a kind.
    if (++counts[int(im.type)] >= kMaxImplicits)
      throw Error(cat("sdk11 profile: ", kMaxImplicits, " or more implicits of one kind; the SDK host takes at most ",
                      kMaxImplicits - 1, " (MAX_IMPLICITS)"));
    out.push_back(im);
  }
  return out;
}

CbOnceOnly extractCollisionImplicitMatrices(const std::vector<Implicit>& implicits, const Float4x4& total) {
  CbOnceOnly cb;
  for (const Implicit& im : implicits) {
    const Float4x4 t = multiply(im.InitialTransform, total);
    const Float4x4 inv = inverse(t);
    switch (im.type) {
      case Implicit::Type::kSphere: {
        const size_t i = size_t(cb.g_NumSphereImplicits++);
        cb.CollisionSphereTransformations[i] = t;
        cb.CollisionSphereInverseTransformations[i] = inv;
        break;
      }
      case Implicit::Type::kCylinder: {
        const size_t i = size_t(cb.g_NumCylinderImplicits++);
        cb.CollisionCylinderTransformations[i] = t;
        cb.CollisionCylinderInverseTransformations[i] = inv;
        break;
      }
      case Implicit::Type::kSphereNoMove:
        cb.SphereNoMoveImplicitInverseTransform[size_t(cb.g_NumSphereNoMoveImplicits++)] = inv;
        break;
    }
  }
  return cb;
}

float scalpMaxRadius(const HairAsset& a) {
  // The head record's largest scale, times the largest diagonal entry of
  // inverse(InitialTotalTransform) (1 for the long hair's z flip).
  float radius = 0.0f;
  const Float4x4 inv = inverse(toFloat(a.initialTotalTransform));
  const float invScale = std::max({inv.m[0][0], inv.m[1][1], inv.m[2][2]});
  for (const Obstacle& o : a.obstacles)
    if (o.isHead() && o.hasSdkRecord) radius = std::max({o.sdkScale.x, o.sdkScale.y, o.sdkScale.z}) * invScale;
  return radius;
}

Float4x4 initialTotalTransform(const HairAsset& a) { return toFloat(a.initialTotalTransform); }

float gridDiameter(const HairAsset& a) {
  float maxLength = 0.0f;
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    float len = 0.0f;
    for (uint32_t i = a.strandOffsets[s] + 1; i < a.strandOffsets[s + 1]; ++i)
      len += d3dxLength(a.positions[i].xyz() - a.positions[i - 1].xyz());
    maxLength = std::max(maxLength, len);
  }
  return (maxLength + scalpMaxRadius(a)) * 2.0f;
}

Simulation::Simulation(const HostParams& p, const HairAsset& a, const Image8* stiffnessMap) : p_(p) {
  b_.particlePositions = a.positions;
  b_.previousParticlePositions = a.positions;
  b_.g_OriginalMasterStrand = a.positions;
  b_.g_SimulationStrandOffsets.resize(a.strandCount());
  for (uint32_t s = 0; s < a.strandCount(); ++s) b_.g_SimulationStrandOffsets[s] = int32_t(a.strandOffsets[s + 1]);
  b_.g_stiffness = createForceVB(a, stiffnessMap, p.g_useShortHair);
  createSpringLengths(a, p, &b_.particleDistanceConstraintLengths, &b_.particleAngularLengthAndStiffness);
  b_.g_coordinateFrames = initialCoordinateFrames(a, &rand_);
  vars_ = createStrandVariables(&rand_, a, p.g_useShortHair);
  b_.g_OriginalVectors = originalVectors(a, b_.g_coordinateFrames);
  if (p.g_collisions) implicits_ = collisionImplicits(a);
  gridDiameter_ = gridDiameter(a);
  if (p.g_applyHForce) fluid_ = std::make_unique<Fluid>(p.fluid);
}

void Simulation::skipFrame(const Float4x4& increment) {
  previousTotal_ = g_TotalTransform_;
  g_TotalTransform_ = multiply(g_TotalTransform_, increment);
  ++frame_;
  g_RootTransform_ = increment;
}

SimulateDiagnostics Simulation::frame(const Float4x4& increment) {
  // OnD3D11FrameRender: g_TotalTransform *= g_Transform; g_currentHairTransform = g_TotalTransform.
  previousTotal_ = g_TotalTransform_;
  g_TotalTransform_ = multiply(g_TotalTransform_, increment);
  once_ = extractCollisionImplicitMatrices(implicits_, g_TotalTransform_);
  // StepHairSimulation's counter and stepHairSimulationDX11's constants.
  ++frame_;
  cb_ = CbPerFrame{};
  cb_.RootTransformation = g_RootTransform_;
  cb_.currentHairTransformation = g_TotalTransform_;
  gridWorld_ = multiply(d3dxScaling(gridDiameter_, gridDiameter_, gridDiameter_), g_TotalTransform_);
  cb_.WorldToGrid = inverse(gridWorld_);
  // stepFluidSimulation runs before the dispatch, in the same frame.
  if (fluid_) fluidInfo_ = fluid_->step(once_, gridWorld_, &rand_);
  cb_.g_bApplyHorizontalForce = fluid_ ? 1 : 0;
  cb_.g_bAddGravity = p_.g_addGravity ? 1 : 0;
  cb_.g_numConstraintIterations = p_.g_NumTotalConstraintIterations;
  cb_.g_numCFIterations = p_.g_numCFIterations;
  cb_.g_angularStiffness = p_.g_angularSpringStiffnessMultiplier;
  cb_.g_gravityStrength = p_.g_GravityStrength;
  cb_.TimeStep = p_.g_timeStep;
  cb_.g_integrate = frame_ < 5 ? 0 : 1;
  cb_.g_blendAxis = p_.g_blendAxis;
  cb_.g_addAngularForces = p_.g_addAngularForces ? 1 : 0;
  const VelocityTexture3D* wind = fluid_ ? &fluid_->velocity() : nullptr;
  const SimulateDiagnostics d = dispatch_ ? dispatch_(cb_, once_, b_, wind) : updateParticlesSimulate(cb_, once_, b_, wind, p_.fixes);
  // End of the frame: g_RootTransform = g_Transform (the simulation ran this frame).
  g_RootTransform_ = increment;
  return d;
}

}  // namespace hairref::sdk11
