// GPU twin of sim/sdk11_simulate.cpp::updateParticlesSimulate: the SDK 11 guide-hair
// simulation (Hair/HairSimulateCS.hlsl's UpdateParticlesSimulate), one thread group per
// guide strand, one thread per vertex, the strand in group-shared memory. Each function
// below has the CPU function of the same name beside it; both evaluate the same float
// expressions in the same order (the runner marks every float operation NoContraction).
//
// Injected bugs for the oracle's discrimination suite (one define each; CMake builds one
// module per define, gpu/sdk11_vulkan.h lists them):
//   HAIRREF_BUG_ODD_BEFORE_EVEN   the odd distance batch runs before the even one
//   HAIRREF_BUG_COLLISION_SIGN    the sphere push points inward
//   HAIRREF_BUG_ROOT_FREE         the second pinned vertex of a strand integrates as free
//   HAIRREF_BUG_TIME_STEP         TimeStep x 1.001 in the Verlet step
//   HAIRREF_BUG_REST_LENGTH       strand 10's fourth rest length 1% long
#include "sdk11_math.hlsli"

#define BLOCK_SIZE 64
#define MAX_IMPLICITS 10

cbuffer cbPerFrame : register(b0)
{
    row_major float4x4 additionalTransformation;
    row_major float4x4 RootTransformation;
    row_major float4x4 currentHairTransformation;
    row_major float4x4 WorldToGrid;
    int g_bApplyHorizontalForce;
    int g_bAddGravity;
    int g_numConstraintIterations;
    int g_numCFIterations;
    float g_angularStiffness;
    float g_gravityStrength;
    float TimeStep;
    int g_integrate;
    int g_bApplyAdditionalTransform;
    int g_restoreToDefault;
    float g_blendAxis;
    int g_addAngularForces;
}

cbuffer cbOnceOnly : register(b1)
{
    int g_NumSphereImplicits;
    int g_NumCylinderImplicits;
    int g_NumSphereNoMoveImplicits;
    int g_OnceOnlyPadding;  // the host's struct pads the three counts to 16 bytes
    row_major float4x4 CollisionSphereTransformations[MAX_IMPLICITS];
    row_major float4x4 CollisionSphereInverseTransformations[MAX_IMPLICITS];
    row_major float4x4 CollisionCylinderTransformations[MAX_IMPLICITS];
    row_major float4x4 CollisionCylinderInverseTransformations[MAX_IMPLICITS];
    row_major float4x4 SphereNoMoveImplicitInverseTransform[MAX_IMPLICITS];
}

RWStructuredBuffer<float4> particlePositions : register(u0);
RWStructuredBuffer<float4> previousParticlePositions : register(u1);
RWStructuredBuffer<float4> g_coordinateFrames : register(u2);
// The counts SimulateDiagnostics keeps: non-finite vertices, sphere centres, cylinder axes.
RWStructuredBuffer<uint> g_SimulateDiagnostics : register(u3);

Buffer<int> g_SimulationStrandOffsets : register(t0);
Buffer<float> particleDistanceConstraintLengths : register(t1);
Buffer<float> g_stiffness : register(t2);
Buffer<float4> g_OriginalMasterStrand : register(t3);
StructuredBuffer<float4> g_FluidVelocityTexture : register(t4);  // the fluid's VELOCITY0, read texel by texel
Buffer<float2> particleAngularLengthAndStiffness : register(t5);
Buffer<float4> g_OriginalVectors : register(t6);  // xyz (float4 texels: RGB32 texel buffers are optional in Vulkan)
cbuffer cbWind : register(b2)  // hairref's: the fluid grid's size (the SDK's texture knows its own)
{
    int g_FluidGridSize;
}
#define TRILINEAR_TEXTURE g_FluidVelocityTexture
#define TRILINEAR_SIZE g_FluidGridSize
#include "sdk11_trilinear.hlsli"

groupshared float4 sharedPos[BLOCK_SIZE];
groupshared float4 sharedForce[BLOCK_SIZE];
groupshared float4 sharedCFx[BLOCK_SIZE];
groupshared float4 sharedCFy[BLOCK_SIZE];
groupshared float4 sharedCFz[BLOCK_SIZE];
groupshared float sharedLength[BLOCK_SIZE];
groupshared float sharedAngularStiffness[BLOCK_SIZE];
groupshared float sharedAngularDistance[BLOCK_SIZE];

bool isFree(float4 particle) { return particle.w >= 0; }

void distanceConstraint(inout float4 particle0, inout float4 particle1, float targetDistance, float stiffness)
{
    float3 delta = particle1.xyz - particle0.xyz;
    float distance = max(length3(delta), 1e-7);
    float stretching = 1 - targetDistance / distance;
    delta = delta * stretching;
    float r0 = 0, r1 = 0;
    if (isFree(particle0))
    {
        r0 = isFree(particle1) ? 0.5 : 1.0;
        r1 = isFree(particle1) ? 0.5 : 0.0;
    }
    else
    {
        r1 = isFree(particle1) ? 1.0 : 0.0;
    }
    particle0.xyz = particle0.xyz + (delta * r0) * stiffness;
    particle1.xyz = particle1.xyz - (delta * r1) * stiffness;
}

float3 sphereConstraint(float4 position, int i)
{
    if (!isFree(position)) return float3(0, 0, 0);
    float3 tp = mulPoint(position.xyz, CollisionSphereInverseTransformations[i]);
    float3 force = float3(0, 0, 0);
    float len = length3(tp);
    if (len < 1)
    {
        if (len == 0)
        {
            InterlockedAdd(g_SimulateDiagnostics[1], 1);
            force = tp / len;
        }
        else
        {
            force = (tp / len) * (1 - len);
        }
#ifdef HAIRREF_BUG_COLLISION_SIGN
        force = -force;
#endif
        force = mulNoTranslation(force, CollisionSphereTransformations[i]);
    }
    return force;
}

float3 cylinderConstraint(float4 position, int i)
{
    if (!isFree(position)) return float3(0, 0, 0);
    float3 tp = mulPoint(position.xyz, CollisionCylinderInverseTransformations[i]);
    float3 force = float3(0, 0, 0);
    if (abs(tp.y) < 0.5)
    {
        float hmy = 0.5 - abs(tp.y);
        float cpy = tp.y;
        tp.y = 0;
        float l = length3(tp);
        if (l < 1)
        {
            float3 forceX = cpy < 0 ? float3(0, -hmy, 0) : float3(0, hmy, 0);
            forceX = mulNoTranslation(forceX, CollisionCylinderTransformations[i]);
            if (l == 0) InterlockedAdd(g_SimulateDiagnostics[2], 1);
            float3 forceY = mulNoTranslation(normalize3(tp) * (1 - l), CollisionCylinderTransformations[i]);
            force = length3(forceX) < length3(forceY) ? forceX : forceY;
        }
    }
    return force;
}

void addObstacleCollisionResponse(inout float4 position)
{
    for (int i = 0; i < g_NumSphereImplicits; ++i) position.xyz = position.xyz + sphereConstraint(position, i);
    for (int j = 0; j < g_NumCylinderImplicits; ++j) position.xyz = position.xyz + cylinderConstraint(position, j);
}

bool isInsideSphere(float3 position, row_major float4x4 inverseTransform)
{
    return length3(mulPoint(position, inverseTransform)) < 1;
}

// The CPU folds 0.05 - 0.02 and 1.2 - 0.07 in double and rounds once: the same floats as these literals.
static const float kDampingPerStiffness = 0.03;  // 0.05 - 0.02
static const float kGravityPerSoftness = 1.13;   // 1.2 - 0.07

float4 scaled(float4 f, float s) { return float4(f.x * s, f.y * s, f.z * s, f.w * s); }

float4 addForcesAndIntegrate(float4 position, float4 oldPosition, float4 force, uint vertexID, uint localIndex)
{
    float4 outputPos = position;
    bool free = isFree(position);
#ifdef HAIRREF_BUG_ROOT_FREE
    free = free || localIndex == 1;
#endif
    if (!free)
    {
        outputPos.xyz = mulPoint(outputPos.xyz, RootTransformation);
        return outputPos;
    }
    if (g_bApplyAdditionalTransform)
    {
        position.xyz = mulPoint(position.xyz, additionalTransformation);
        oldPosition.xyz = mulPoint(oldPosition.xyz, additionalTransformation);
    }
    float4 originalPosition = g_OriginalMasterStrand.Load(vertexID);
    float4 transformedPos = float4(mulPoint(originalPosition.xyz, currentHairTransformation), originalPosition.w);
    addObstacleCollisionResponse(transformedPos);

    float internalSpeedCoefficient = force.w * kDampingPerStiffness + 0.02;
    float3 velocity = (position.xyz - oldPosition.xyz) * (1 - internalSpeedCoefficient);
    float stiffness = force.w;
    if (length3(velocity) < 0.01)
    {
        stiffness = clamp(stiffness * 5, 0, 1);
        float stiffnessIncrease = stiffness - force.w;
        if (stiffnessIncrease > 0) force = scaled(force, stiffnessIncrease * 6);
    }
    if (length3(velocity) > 0.5) force = scaled(force, 0.5);

    float gravityStrength = (1 - stiffness) * kGravityPerSoftness + 0.07;
    gravityStrength = gravityStrength * g_gravityStrength;

    if (g_bApplyHorizontalForce)  // the CPU also checks the texture is there; the host binds one whenever the flag is set
    {
        float4 posInGrid = mulPoint4(outputPos.xyz, WorldToGrid);
        posInGrid.x = posInGrid.x + 0.5;
        posInGrid.y = posInGrid.y + 0.5;
        posInGrid.z = posInGrid.z + 0.5;
        float3 texcoords = float3(posInGrid.x, 1 - posInGrid.y, posInGrid.z);
        float3 windForce = sampleLinearClamp(texcoords).xyz;  // SampleLevel(samLinearClamp, texcoords, 0), exact weights
        windForce = windForce * ((1 - stiffness) * 5 + 5);
        force.xyz = force.xyz + windForce;
    }
    if (g_bAddGravity) force.xyz = force.xyz + float3(0, -gravityStrength, 0);

    for (int i = 0; i < g_NumSphereNoMoveImplicits; ++i)
        if (stiffness < 0.9 && isInsideSphere(position.xyz, SphereNoMoveImplicitInverseTransform[i]))
        {
            float3 vectorToOriginal = transformedPos.xyz - position.xyz;
            float lengthToOriginal = length3(vectorToOriginal);
            if (lengthToOriginal > 1) vectorToOriginal = vectorToOriginal / lengthToOriginal;
            force.xyz = force.xyz + vectorToOriginal * 0.525;
        }

    float timeStep = TimeStep;
#ifdef HAIRREF_BUG_TIME_STEP
    timeStep = TimeStep * 1.001;
#endif
    outputPos.xyz = (position.xyz + velocity) + (force.xyz * timeStep) * timeStep;
    float staticky = force.w * 0.0475;
    if (length3(outputPos.xyz - transformedPos.xyz) < 1.6)
        outputPos.xyz = outputPos.xyz * (1 - staticky) + transformedPos.xyz * staticky;
    return outputPos;
}

float3 transformOldVectorToNewVector(float3 vM1X, float3 vM1Y, float3 vM1Z, float3 oldVector)
{
    if (length3(vM1X) < 0.01) return oldVector;
    row_major float4x4 m = float4x4(vM1X, 0, vM1Y, 0, vM1Z, 0, 0, 0, 0, 1);
    return mulPoint(oldVector, m);
}

void addAngularForces(inout float4 force0, inout float4 force1, uint threadReadIndex, float4 positionV1, float4 positionV2,
                      float3 parentX, float3 parentY, float3 parentZ)
{
    float3 bPOriginal = g_OriginalVectors.Load(threadReadIndex).xyz;
    if (length3(bPOriginal) == 0) return;
    float3 bP = transformOldVectorToNewVector(parentX, parentY, parentZ, bPOriginal);
    float k = force0.w * 9 + 1;
    float3 bv = positionV2.xyz - positionV1.xyz;
    float lengthbP = length3(bP), lengthB = length3(bv);
    float dotBBp = dot(bP, bv);
    float c = k / ((2 * lengthbP) * lengthB);
    float3 bDoubleNorm = bv / (lengthB * lengthB);
    force0.xyz = force0.xyz + (-bP + bDoubleNorm * dotBBp) * c;
    force1.xyz = force1.xyz + (bP - bDoubleNorm * dotBBp) * c;
}

row_major float4x4 rotationMatrix(float3 rotationAxis, float theta)
{
    float c = cos(theta), s = sin(theta);
    float t = 1 - c;
    float x = rotationAxis.x, y = rotationAxis.y, z = rotationAxis.z;
    return float4x4(t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0,
                    t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0,
                    t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0,
                    0, 0, 0, 1);
}

float3 rotateVector(float3 rotationAxis, float theta, float3 prevVec)
{
    if (length3(rotationAxis - prevVec) < 0.0001 || theta < 0.0001) return prevVec;
    return mulPoint(prevVec, rotationMatrix(rotationAxis, theta));
}

// The rotation that takes a unit x axis `from` to `to`, applied to the frame (y, z).
void rotateFrame(float3 to, float3 from, float3 srcY, float3 srcZ, out float3 y, out float3 z)
{
    float3 xRotationVector = cross3(normalize3(to), normalize3(from));
    float sinTheta = length3(xRotationVector);
    float theta = asin(sinTheta);
    xRotationVector = normalize3(xRotationVector);
    y = normalize3(rotateVector(xRotationVector, theta, srcY));
    z = normalize3(rotateVector(xRotationVector, theta, srcZ));
}

void updateCoordinateFrame(uint t, float4 vertex1, float4 vertex2)
{
    float3 cx = sharedCFx[t].xyz;
    if (length3(cx) < 0.001) return;  // the tip's frame: zero, never updated
    float3 x = normalize3(vertex2.xyz - vertex1.xyz) * g_blendAxis + cx * (1 - g_blendAxis);
    x = normalize3(x);
    float3 y, z;
    rotateFrame(x, cx, sharedCFy[t].xyz, sharedCFz[t].xyz, y, z);
    sharedCFx[t] = float4(x, 0);
    sharedCFy[t] = float4(y, 0);
    sharedCFz[t] = float4(z, 0);
}

void propagateCoordinateFrame(uint t)
{
    float3 x = sharedCFx[t].xyz;
    if (length3(x) < 0.01) return;
    float3 y, z;
    rotateFrame(x, sharedCFx[t - 1].xyz, sharedCFy[t - 1].xyz, sharedCFz[t - 1].xyz, y, z);
    sharedCFy[t] = float4(y, 0);
    sharedCFz[t] = float4(z, 0);
}

void evenConstraints(uint t, int evenCount)
{
    if ((int)t < evenCount) distanceConstraint(sharedPos[2 * t], sharedPos[2 * t + 1], sharedLength[2 * t], 1);
}
void oddConstraints(uint t, int oddCount)
{
    if ((int)t < oddCount) distanceConstraint(sharedPos[2 * t + 1], sharedPos[2 * t + 2], sharedLength[2 * t + 1], 1);
}
void springConstraint(int id)
{
    float stiffness = sharedAngularStiffness[id] * g_angularStiffness;
    if (stiffness > 0) distanceConstraint(sharedPos[id], sharedPos[id + 2], sharedAngularDistance[id], stiffness);
}

[numthreads(BLOCK_SIZE, 1, 1)]
void UpdateParticlesSimulate(uint3 groupId : SV_GroupID, uint3 threadId : SV_GroupThreadID)
{
    const uint t = threadId.x;
    const int readStart = groupId.x > 0 ? g_SimulationStrandOffsets.Load(groupId.x - 1) : 0;
    const int n = g_SimulationStrandOffsets.Load(groupId.x) - readStart;
    const uint i = uint(readStart) + t;
    const bool mine = (int)t < n;
    float4 originalPosition = float4(0, 0, 0, 0);
    if (mine)
    {
        originalPosition = particlePositions[i];
        sharedPos[t] = originalPosition;
        sharedLength[t] = particleDistanceConstraintLengths.Load(i);
#ifdef HAIRREF_BUG_REST_LENGTH
        if (groupId.x == 10 && t == 3) sharedLength[t] = sharedLength[t] * 1.01;
#endif
        float2 angular = particleAngularLengthAndStiffness.Load(i);
        sharedAngularStiffness[t] = angular.y;
        sharedAngularDistance[t] = angular.x;
        sharedForce[t] = float4(0, 0, 0, g_stiffness.Load(i));
        sharedCFx[t] = g_coordinateFrames[3 * i];
        sharedCFy[t] = g_coordinateFrames[3 * i + 1];
        sharedCFz[t] = g_coordinateFrames[3 * i + 2];
    }
    GroupMemoryBarrierWithGroupSync();
    // Frames: updated from the step's start positions, then propagated root to tip.
    if ((int)t < n - 1) updateCoordinateFrame(t, sharedPos[t], sharedPos[t + 1]);
    GroupMemoryBarrierWithGroupSync();
    if (t == 0)
        for (int v = 1; v < n; ++v) propagateCoordinateFrame(v);
    GroupMemoryBarrierWithGroupSync();

    const int evenCount = n / 2, oddCount = (n - 1) / 2;
    if (g_addAngularForces)
    {
        if (t >= 1 && (int)t < evenCount)
            addAngularForces(sharedForce[2 * t], sharedForce[2 * t + 1], uint(readStart) + t, sharedPos[2 * t], sharedPos[2 * t + 1],
                             sharedCFx[2 * t - 1].xyz, sharedCFy[2 * t - 1].xyz, sharedCFz[2 * t - 1].xyz);
        GroupMemoryBarrierWithGroupSync();
        if ((int)t < oddCount)
            addAngularForces(sharedForce[2 * t + 1], sharedForce[2 * t + 2], uint(readStart) + t, sharedPos[2 * t + 1], sharedPos[2 * t + 2],
                             sharedCFx[2 * t].xyz, sharedCFy[2 * t].xyz, sharedCFz[2 * t].xyz);
        GroupMemoryBarrierWithGroupSync();
    }
    // Forces and integration; previousParticlePositions := the start positions.
    if (mine)
    {
        float4 prevPos;
        if (g_restoreToDefault)
        {
            prevPos = g_OriginalMasterStrand.Load(i);
            sharedPos[t] = prevPos;
        }
        else if (g_integrate) prevPos = previousParticlePositions[i];
        else prevPos = sharedPos[t];
        sharedPos[t] = addForcesAndIntegrate(sharedPos[t], prevPos, sharedForce[t], i, t);
        previousParticlePositions[i] = originalPosition;
    }
    GroupMemoryBarrierWithGroupSync();
    // Spring pairs (id, id + 2): threads s < halfAng1 at id = 4 floor(s / 2) + s mod 2, then id + 2 (springPairs).
    const int halfAng1 = max(0, oddCount - 3), halfAng2 = max(0, (n >= 3 ? (n - 3) / 2 : -1) - 3);
    const int springId = int(t / 2) * 4 + int(t % 2);
    for (int iteration = 0; iteration < g_numConstraintIterations; ++iteration)
    {
#ifdef HAIRREF_BUG_ODD_BEFORE_EVEN
        oddConstraints(t, oddCount);
        GroupMemoryBarrierWithGroupSync();
        evenConstraints(t, evenCount);
#else
        evenConstraints(t, evenCount);
        GroupMemoryBarrierWithGroupSync();
        oddConstraints(t, oddCount);
#endif
        GroupMemoryBarrierWithGroupSync();
        if ((int)t < halfAng1) springConstraint(springId);
        GroupMemoryBarrierWithGroupSync();
        if ((int)t < halfAng2) springConstraint(springId + 2);
        GroupMemoryBarrierWithGroupSync();
        if (mine)
        {
            float4 p = sharedPos[t];
            addObstacleCollisionResponse(p);
            sharedPos[t] = p;
        }
        GroupMemoryBarrierWithGroupSync();
    }
    if (mine)
    {
        float4 p = sharedPos[t];
        particlePositions[i] = p;
        g_coordinateFrames[3 * i] = sharedCFx[t];
        g_coordinateFrames[3 * i + 1] = sharedCFy[t];
        g_coordinateFrames[3 * i + 2] = sharedCFz[t];
        bool finite = all(abs(p.xyz) <= 3.402823466e38);
        if (!finite) InterlockedAdd(g_SimulateDiagnostics[0], 1);
    }
}
