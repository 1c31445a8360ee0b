#include "sim/sdk11_simulate.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"

namespace hairref::sdk11 {

// ---- g_FluidVelocityTexture.SampleLevel(samLinearClamp, uvw, 0)

Vec4f VelocityTexture3D::sampleLinearClamp(const Vec3f& uvw, int fractionBits) const {
  const int size[3] = {width, height, depth};
  int i0[3], i1[3];
  float f[3];
  for (int a = 0; a < 3; ++a) {
    // Clamp to edge: the texel coordinate is clamped to [0, size - 1] before the split.
    float t = uvw[a] * float(size[a]) - 0.5f;
    t = std::isnan(t) ? t : std::clamp(t, 0.0f, float(size[a] - 1));
    const float fl = std::floor(t);
    f[a] = t - fl;
    if (fractionBits > 0) {
      const float q = float(1 << fractionBits);
      f[a] = std::nearbyint(f[a] * q) / q;
    }
    const int i = std::isfinite(fl) ? int(std::clamp(fl, -1.0f, float(size[a]))) : 0;
    i0[a] = std::clamp(i, 0, size[a] - 1);
    i1[a] = std::clamp(i + 1, 0, size[a] - 1);
  }
  auto at = [&](int x, int y, int z) { return texels[(size_t(z) * size_t(height) + size_t(y)) * size_t(width) + size_t(x)]; };
  auto lerp4 = [](const Vec4f& a, const Vec4f& b, float t) {
    return Vec4f(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t, a.w + (b.w - a.w) * t);
  };
  // x, then y, then z.
  Vec4f c00 = lerp4(at(i0[0], i0[1], i0[2]), at(i1[0], i0[1], i0[2]), f[0]);
  Vec4f c10 = lerp4(at(i0[0], i1[1], i0[2]), at(i1[0], i1[1], i0[2]), f[0]);
  Vec4f c01 = lerp4(at(i0[0], i0[1], i1[2]), at(i1[0], i0[1], i1[2]), f[0]);
  Vec4f c11 = lerp4(at(i0[0], i1[1], i1[2]), at(i1[0], i1[1], i1[2]), f[0]);
  return lerp4(lerp4(c00, c10, f[1]), lerp4(c01, c11, f[1]), f[2]);
}

// ---- HairSimulateCS.hlsl functions

bool isFree(const Vec4f& particle) { return particle.w >= 0.0f; }

void distanceConstraint(Vec4f& particle0, Vec4f& particle1, float targetDistance, float stiffness) {
  Vec3f delta = particle1.xyz() - particle0.xyz();
  const float distance = std::max(length3(delta), 1e-7f);
  const float stretching = 1.0f - targetDistance / distance;
  delta = delta * stretching;
  // Responsiveness: (0.5, 0.5) free/free, (1, 0) free/pinned, (0, 1) pinned/free, (0, 0).
  float r0 = 0.0f, r1 = 0.0f;
  if (isFree(particle0)) {
    r0 = isFree(particle1) ? 0.5f : 1.0f;
    r1 = isFree(particle1) ? 0.5f : 0.0f;
  } else {
    r1 = isFree(particle1) ? 1.0f : 0.0f;
  }
  particle0.setXyz(particle0.xyz() + (delta * r0) * stiffness);
  particle1.setXyz(particle1.xyz() - (delta * r1) * stiffness);
}

Vec3f sphereConstraint(const Vec4f& position, const CbOnceOnly& cb, int i, const SimulateFixes& fix, uint64_t* centres) {
  if (!isFree(position)) return {0, 0, 0};
  const Vec3f tp = mulPoint(position.xyz(), cb.CollisionSphereInverseTransformations[size_t(i)]);
  Vec3f force(0, 0, 0);
  const float len = length3(tp);
  if (len < 1.0f) {
    if (len == 0.0f) {
      if (centres) ++*centres;
      // The shader's tp / len is 0/0 (NaN); the fix pushes along +y.
      force = fix.sphereCentre ? Vec3f(0, 1, 0) : tp / len;
    } else {
      force = (tp / len) * (1.0f - len);
    }
    force = mulNoTranslation(force, cb.CollisionSphereTransformations[size_t(i)]);
  }
  return force;
}

Vec3f cylinderConstraint(const Vec4f& position, const CbOnceOnly& cb, int i, const SimulateFixes& fix, uint64_t* axes) {
  if (!isFree(position)) return {0, 0, 0};
  Vec3f tp = mulPoint(position.xyz(), cb.CollisionCylinderInverseTransformations[size_t(i)]);
  Vec3f force(0, 0, 0);
  if (std::fabs(tp.y) < 0.5f) {
    const float hmy = 0.5f - std::fabs(tp.y);
    const float cpy = tp.y;
    tp.y = 0.0f;
    const float l = length3(tp);
    if (l < 1.0f) {
      Vec3f forceX = cpy < 0.0f ? Vec3f(0, -hmy, 0) : Vec3f(0, hmy, 0);
      const Float4x4& T = cb.CollisionCylinderTransformations[size_t(i)];
      forceX = mulNoTranslation(forceX, T);
      if (l == 0.0f) {
        // On the axis normalize(0) is NaN in the shader; the fix takes the axial exit.
        if (axes) ++*axes;
        if (fix.cylinderAxis) return forceX;
      }
      const Vec3f forceY = mulNoTranslation(normalize3(tp) * (1.0f - l), T);
      // Compared after the mapping to hair space.
      force = length3(forceX) < length3(forceY) ? forceX : forceY;
    }
  }
  return force;
}

ImplicitCull ImplicitCull::of(const CbOnceOnly& cb) {
  // The implicit (object space within radius r0 of its origin) lies within |L|_F r0 of its
  // hair-space centre, L the linear part of its transform; 1e-3 relative and 1e-4 of the
  // coordinates' size absolute cover the float rounding of the shader's test many times.
  auto ball = [](const Float4x4& t, double r0) {
    double f = 0;
    for (size_t r = 0; r < 3; ++r)
      for (size_t c = 0; c < 3; ++c) f += double(t.m[r][c]) * double(t.m[r][c]);
    const double cx = t.m[3][0], cy = t.m[3][1], cz = t.m[3][2];
    const double rad = std::sqrt(f) * r0 * (1.0 + 1e-3) + 1e-4 * (std::fabs(cx) + std::fabs(cy) + std::fabs(cz) + 1.0);
    return std::array<double, 4>{cx, cy, cz, rad * rad};
  };
  ImplicitCull c;
  for (int i = 0; i < cb.g_NumSphereImplicits; ++i) c.sphere[size_t(i)] = ball(cb.CollisionSphereTransformations[size_t(i)], 1.0);
  for (int i = 0; i < cb.g_NumCylinderImplicits; ++i)
    c.cylinder[size_t(i)] = ball(cb.CollisionCylinderTransformations[size_t(i)], std::sqrt(1.25));  // radius 1, half height 0.5
  return c;
}

bool cullOutside(const std::array<double, 4>& b, const Vec4f& p) {
  const double dx = double(p.x) - b[0], dy = double(p.y) - b[1], dz = double(p.z) - b[2];
  return dx * dx + dy * dy + dz * dz > b[3];  // false for NaN: the shader's path runs
}

void addObstacleCollisionResponse(Vec4f& position, const CbOnceOnly& cb, const SimulateFixes& fix, SimulateDiagnostics* d,
                                  const ImplicitCull* cull) {
  uint64_t* centres = d ? &d->sphereCentres : nullptr;
  uint64_t* axes = d ? &d->cylinderAxes : nullptr;
  const Vec3f zero(0.0f, 0.0f, 0.0f);
  for (int i = 0; i < cb.g_NumSphereImplicits; ++i)
    position.setXyz(position.xyz() + (cull && cullOutside(cull->sphere[size_t(i)], position) ? zero : sphereConstraint(position, cb, i, fix, centres)));
  for (int i = 0; i < cb.g_NumCylinderImplicits; ++i)
    position.setXyz(position.xyz() + (cull && cullOutside(cull->cylinder[size_t(i)], position) ? zero : cylinderConstraint(position, cb, i, fix, axes)));
}

bool isInsideSphere(const Vec3f& position, const Float4x4& inverseTransform) {
  return length3(mulPoint(position, inverseTransform)) < 1.0f;
}

namespace {
// Literal expressions of the shader, folded as HLSL compilers fold literals (in double,
// then rounded once to float: docs/sdk11.md discusses the float-folded alternative).
constexpr float kDampingPerStiffness = float(0.05 - 0.02);  // internalSpeedCoefficient
constexpr float kGravityPerSoftness = float(1.2 - 0.07);    // gravityStrength
}  // namespace

Vec4f addForcesAndIntegrate(Vec4f position, Vec4f oldPosition, Vec4f force, uint32_t vertexID, const CbPerFrame& cb,
                            const CbOnceOnly& once, const SimulateBuffers& b, const VelocityTexture3D* wind,
                            const SimulateFixes& fix, SimulateDiagnostics* d, const ImplicitCull* cull) {
  Vec4f outputPos = position;
  // A root follows the scalp by the previous frame's head increment.
  if (!isFree(position)) {
    outputPos.setXyz(mulPoint(outputPos.xyz(), cb.RootTransformation));
    return outputPos;
  }
  if (cb.g_bApplyAdditionalTransform) {
    position.setXyz(mulPoint(position.xyz(), cb.additionalTransformation));
    oldPosition.setXyz(mulPoint(oldPosition.xyz(), cb.additionalTransformation));
  }
  // The rest target: the rest pose under the current head, itself pushed out of the implicits.
  const Vec4f originalPosition = b.g_OriginalMasterStrand[vertexID];
  Vec4f transformedPos(mulPoint(originalPosition.xyz(), cb.currentHairTransformation), originalPosition.w);
  addObstacleCollisionResponse(transformedPos, once, fix, d, cull);

  const float internalSpeedCoefficient = force.w * kDampingPerStiffness + 0.02f;
  const Vec3f velocity = (position.xyz() - oldPosition.xyz()) * (1.0f - internalSpeedCoefficient);
  float stiffness = force.w;
  auto scaleForce = [&](float s) { force = Vec4f(force.x * s, force.y * s, force.z * s, force.w * s); };
  // Slow: raise the stiffness, and scale the whole force (w included) by the increase.
  if (length3(velocity) < 0.01f) {
    stiffness = std::clamp(stiffness * 5.0f, 0.0f, 1.0f);
    const float stiffnessIncrease = stiffness - force.w;
    if (stiffnessIncrease > 0.0f) scaleForce(stiffnessIncrease * 6.0f);
  }
  // Fast: halve the force so far (angular forces and w), before wind and gravity.
  if (length3(velocity) > 0.5f) scaleForce(0.5f);

  float gravityStrength = (1.0f - stiffness) * kGravityPerSoftness + 0.07f;
  gravityStrength = gravityStrength * cb.g_gravityStrength;

  if (cb.g_bApplyHorizontalForce && wind) {
    Vec4f posInGrid = mulPoint4(outputPos.xyz(), cb.WorldToGrid);
    posInGrid.x = posInGrid.x + 0.5f;
    posInGrid.y = posInGrid.y + 0.5f;
    posInGrid.z = posInGrid.z + 0.5f;
    const Vec3f texcoords(posInGrid.x, 1.0f - posInGrid.y, posInGrid.z);
    Vec3f windForce = wind->sampleLinearClamp(texcoords, fix.filterFractionBits).xyz();
    windForce = windForce * ((1.0f - stiffness) * 5.0f + 5.0f);
    force.setXyz(force.xyz() + windForce);
  }
  if (cb.g_bAddGravity) force.setXyz(force.xyz() + Vec3f(0.0f, -gravityStrength, 0.0f));

  // No-move spheres keep soft hair off the face: a force toward the rest target, the
  // vector shortened to unit length first, tested at the pre-integration position.
  for (int i = 0; i < once.g_NumSphereNoMoveImplicits; ++i)
    if (stiffness < 0.9f && isInsideSphere(position.xyz(), once.SphereNoMoveImplicitInverseTransform[size_t(i)])) {
      Vec3f vectorToOriginal = transformedPos.xyz() - position.xyz();
      const float lengthToOriginal = length3(vectorToOriginal);
      if (lengthToOriginal > 1.0f) vectorToOriginal = vectorToOriginal / lengthToOriginal;
      force.setXyz(force.xyz() + vectorToOriginal * 0.525f);
    }

  // Verlet: x + v + (F dt) dt.
  outputPos.setXyz((position.xyz() + velocity) + (force.xyz() * cb.TimeStep) * cb.TimeStep);
  // Pull toward the rest target within 1.6 units, by 0.0475 of the (scaled) force.w.
  const float staticky = force.w * 0.0475f;
  if (length3(outputPos.xyz() - transformedPos.xyz()) < 1.6f)
    outputPos.setXyz(outputPos.xyz() * (1.0f - staticky) + transformedPos.xyz() * staticky);
  return outputPos;
}

namespace {
Vec3f transformOldVectorToNewVector(const Vec3f& vM1X, const Vec3f& vM1Y, const Vec3f& vM1Z, const Vec3f& oldVector) {
  if (length3(vM1X) < 0.01f) return oldVector;
  // Rows (x_i, y_i, z_i) of the world axes' dots with the frame axes: the frame's columns.
  Float4x4 m;
  m.m[0] = {vM1X.x, vM1X.y, vM1X.z, 0.0f};
  m.m[1] = {vM1Y.x, vM1Y.y, vM1Y.z, 0.0f};
  m.m[2] = {vM1Z.x, vM1Z.y, vM1Z.z, 0.0f};
  // dot(worldX, v) = (1 v.x + 0 v.y) + 0 v.z: exact, so the rows are the axes themselves.
  return mulPoint(oldVector, m);
}

// AddAngularForces (off in the SDK: g_addAngularForces = false).
void addAngularForces(Vec4f& force0, Vec4f& force1, uint32_t threadReadIndex, const Vec4f& positionV1,
                      const Vec4f& positionV2, const CoordinateFrame4& parent, const SimulateBuffers& b) {
  const Vec3f bPOriginal = b.g_OriginalVectors[threadReadIndex];
  if (length3(bPOriginal) == 0.0f) return;
  const Vec3f bP = transformOldVectorToNewVector(parent.xAxis.xyz(), parent.yAxis.xyz(), parent.zAxis.xyz(), bPOriginal);
  const float k = force0.w * 9.0f + 1.0f;
  const Vec3f bv = positionV2.xyz() - positionV1.xyz();
  const float lengthbP = length3(bP), lengthB = length3(bv);
  const float dotBBp = dot(bP, bv);
  const float constant = k / ((2.0f * lengthbP) * lengthB);
  const Vec3f bDoubleNorm = bv / (lengthB * lengthB);
  force0.setXyz(force0.xyz() + (-bP + bDoubleNorm * dotBBp) * constant);
  force1.setXyz(force1.xyz() + (bP - bDoubleNorm * dotBBp) * constant);
}
}  // namespace

Float4x4 rotationMatrix(const Vec3f& rotationAxis, float theta) {
  const float c = std::cos(theta), s = std::sin(theta);
  const float t = 1.0f - c;
  const float x = rotationAxis.x, y = rotationAxis.y, z = rotationAxis.z;
  Float4x4 r;
  r.m[0] = {t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0.0f};
  r.m[1] = {t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0.0f};
  r.m[2] = {t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0.0f};
  r.m[3] = {0.0f, 0.0f, 0.0f, 1.0f};
  return r;
}

Vec3f rotateVector(const Vec3f& rotationAxis, float theta, const Vec3f& prevVec) {
  const float SMALL_NUM = 0.0001f;
  if (length3(rotationAxis - prevVec) < SMALL_NUM || theta < SMALL_NUM) return prevVec;
  return mulPoint(prevVec, rotationMatrix(rotationAxis, theta));
}

namespace {
// The rotation that takes a unit x axis `from` to `to` applied to a frame's y and z.
void rotateFrame(const Vec3f& to, const Vec3f& from, const CoordinateFrame4& src, CoordinateFrame4& out,
                 const SimulateFixes& fix) {
  Vec3f xRotationVector = cross(normalize3(to), normalize3(from));
  const float sinTheta = length3(xRotationVector);
  float theta = std::asin(sinTheta);
  if (fix.frameAngle) theta = std::atan2(sinTheta, dot(normalize3(to), normalize3(from)));
  xRotationVector = normalize3(xRotationVector);
  const Vec3f y = normalize3(rotateVector(xRotationVector, theta, src.yAxis.xyz()));
  const Vec3f z = normalize3(rotateVector(xRotationVector, theta, src.zAxis.xyz()));
  out.yAxis = Vec4f(y, 0.0f);
  out.zAxis = Vec4f(z, 0.0f);
}
}  // namespace

CoordinateFrame4 updateCoordinateFrame(const CoordinateFrame4& cf, const Vec4f& vertex1, const Vec4f& vertex2,
                                       float blendAxis, const SimulateFixes& fix) {
  if (length3(cf.xAxis.xyz()) < 0.001f) return cf;  // the tip's frame: zero, never updated
  CoordinateFrame4 output;
  Vec3f x = normalize3(vertex2.xyz() - vertex1.xyz()) * blendAxis + cf.xAxis.xyz() * (1.0f - blendAxis);
  x = normalize3(x);
  output.xAxis = Vec4f(x, 0.0f);
  rotateFrame(x, cf.xAxis.xyz(), cf, output, fix);
  return output;
}

CoordinateFrame4 propagateCoordinateFrame(const CoordinateFrame4& cf, const CoordinateFrame4& prevCF,
                                          const SimulateFixes& fix) {
  if (length3(cf.xAxis.xyz()) < 0.01f) return cf;
  CoordinateFrame4 output;
  output.xAxis = cf.xAxis;
  rotateFrame(output.xAxis.xyz(), prevCF.xAxis.xyz(), prevCF, output, fix);
  return output;
}

void checkStrandsFitGroups(const SimulateBuffers& b, const char* who) {
  for (uint32_t g = 0; g < b.strandCount(); ++g) {
    const int32_t start = g > 0 ? b.g_SimulationStrandOffsets[g - 1] : 0;
    if (b.g_SimulationStrandOffsets[g] - start > kBlockSize)
      throw Error(cat(who, ": strand ", g, " has ", b.g_SimulationStrandOffsets[g] - start, " vertices; a thread group holds at most ",
                      kBlockSize, " (BLOCK_SIZE)"));
  }
}

std::vector<std::pair<int, int>> springPairs(int n) {
  // half2 = floor((n-1)/2), half3 = floor((n-3)/2), each less 3 (never below 0).
  const int half2 = (n - 1) / 2, half3 = n >= 3 ? (n - 3) / 2 : -1;
  const int halfAng1 = std::max(0, half2 - 3), halfAng2 = std::max(0, half3 - 3);
  std::vector<std::pair<int, int>> p;
  for (int t = 0; t < halfAng1; ++t) {
    const int id = (t / 2) * 4 + t % 2;
    p.push_back({id, id + 2});
  }
  for (int t = 0; t < halfAng2; ++t) {
    const int id = (t / 2) * 4 + t % 2 + 2;
    p.push_back({id, id + 2});
  }
  return p;
}

SimulateDiagnostics updateParticlesSimulate(const CbPerFrame& cb, const CbOnceOnly& once, SimulateBuffers& b,
                                            const VelocityTexture3D* wind, const SimulateFixes& fix) {
  const uint32_t groups = b.strandCount();
  checkStrandsFitGroups(b, "UpdateParticlesSimulate");
  std::vector<SimulateDiagnostics> perStrand(groups);
  const ImplicitCull cull = ImplicitCull::of(once);
  parallelFor(groups, [&](size_t g) {
    SimulateDiagnostics& d = perStrand[g];
    const int readStart = g > 0 ? b.g_SimulationStrandOffsets[g - 1] : 0;
    const int n = b.g_SimulationStrandOffsets[g] - readStart;
    // Group-shared memory.
    Vec4f originalPosition[kBlockSize], sharedPos[kBlockSize], sharedForce[kBlockSize];
    float sharedLength[kBlockSize], sharedAngularStiffness[kBlockSize], sharedAngularDistance[kBlockSize];
    CoordinateFrame4 sharedCFs[kBlockSize];
    for (int t = 0; t < n; ++t) {
      const size_t i = size_t(readStart + t);
      originalPosition[t] = sharedPos[t] = b.particlePositions[i];
      sharedLength[t] = b.particleDistanceConstraintLengths[i];
      sharedAngularStiffness[t] = b.particleAngularLengthAndStiffness[i][1];
      sharedAngularDistance[t] = b.particleAngularLengthAndStiffness[i][0];
      sharedForce[t] = Vec4f(0, 0, 0, b.g_stiffness[i]);
    }
    // Frames: updated from the step's start positions, then propagated root to tip.
    for (int t = 0; t < n; ++t) {
      const size_t i = size_t(readStart + t);
      sharedCFs[t] = {b.g_coordinateFrames[3 * i], b.g_coordinateFrames[3 * i + 1], b.g_coordinateFrames[3 * i + 2]};
      if (t < n - 1) sharedCFs[t] = updateCoordinateFrame(sharedCFs[t], sharedPos[t], sharedPos[t + 1], cb.g_blendAxis, fix);
    }
    for (int i = 1; i < n; ++i) sharedCFs[i] = propagateCoordinateFrame(sharedCFs[i], sharedCFs[i - 1], fix);

    const int half = n / 2, half2 = (n - 1) / 2;
    if (cb.g_addAngularForces) {
      for (int t = 1; t < half; ++t)
        addAngularForces(sharedForce[2 * t], sharedForce[2 * t + 1], uint32_t(readStart + t), sharedPos[2 * t],
                         sharedPos[2 * t + 1], sharedCFs[2 * t - 1], b);
      for (int t = 0; t < half2; ++t)
        addAngularForces(sharedForce[2 * t + 1], sharedForce[2 * t + 2], uint32_t(readStart + t), sharedPos[2 * t + 1],
                         sharedPos[2 * t + 2], sharedCFs[2 * t], b);
    }
    // Forces and integration; previousParticlePositions := the start positions.
    for (int t = 0; t < n; ++t) {
      const size_t i = size_t(readStart + t);
      Vec4f prevPos;
      if (cb.g_restoreToDefault) sharedPos[t] = prevPos = b.g_OriginalMasterStrand[i];
      else if (cb.g_integrate) prevPos = b.previousParticlePositions[i];
      else prevPos = sharedPos[t];
      sharedPos[t] = addForcesAndIntegrate(sharedPos[t], prevPos, sharedForce[t], uint32_t(i), cb, once, b, wind, fix, &d, &cull);
      b.previousParticlePositions[i] = originalPosition[t];
    }
    // Constraints: even, odd, springs 1, springs 2, collisions; pairs within a batch are
    // disjoint, so running a batch's threads in sequence is the group's result.
    const std::vector<std::pair<int, int>> springs = springPairs(n);
    for (int iteration = 0; iteration < cb.g_numConstraintIterations; ++iteration) {
      for (int t = 0; t < half; ++t) distanceConstraint(sharedPos[2 * t], sharedPos[2 * t + 1], sharedLength[2 * t]);
      for (int t = 0; t < half2; ++t) distanceConstraint(sharedPos[2 * t + 1], sharedPos[2 * t + 2], sharedLength[2 * t + 1]);
      for (const auto& [id, id2] : springs) {
        const float stiffness = sharedAngularStiffness[id] * cb.g_angularStiffness;
        if (stiffness > 0.0f) distanceConstraint(sharedPos[id], sharedPos[id2], sharedAngularDistance[id], stiffness);
      }
      for (int t = 0; t < n; ++t) addObstacleCollisionResponse(sharedPos[t], once, fix, &d, &cull);
    }
    for (int t = 0; t < n; ++t) {
      const size_t i = size_t(readStart + t);
      b.particlePositions[i] = sharedPos[t];
      b.g_coordinateFrames[3 * i] = sharedCFs[t].xAxis;
      b.g_coordinateFrames[3 * i + 1] = sharedCFs[t].yAxis;
      b.g_coordinateFrames[3 * i + 2] = sharedCFs[t].zAxis;
      if (!isFinite(sharedPos[t].xyz())) ++d.nonFinite;
    }
  }, 4);
  SimulateDiagnostics total;
  for (const auto& d : perStrand) {
    total.nonFinite += d.nonFinite;
    total.sphereCentres += d.sphereCentres;
    total.cylinderAxes += d.cylinderAxes;
  }
  return total;
}

}  // namespace hairref::sdk11
