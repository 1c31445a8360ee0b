// Shared by the wind fluid's twins (fluid*.hlsl, one per pass of sim/sdk11_fluid.cpp, the
// SDK's FluidSim.fx passes as compute): the grid, its textures as buffers under the SDK's
// render-target names, [(z n + y) n + x], and the R16 store rule. One thread per cell;
// only the inner cells 1..n-2 are drawn, as Grid::InitSlice's quads.
#include "sdk11_math.hlsli"

cbuffer Fluid : register(b0)
{
    row_major float4x4 GridToWorld;
    row_major float4x4 CollisionSphereInverseTransformations[10];
    row_major float4x4 CollisionCylinderInverseTransformations[10];
    int g_NumSphereImplicits;
    int g_NumCylinderImplicits;
    int gridSize;          // n
    int halfFloatStorage;  // 1: every write rounds to R16 by D3D's rule
    float timestep;
    float invRho;
    float impulseRadius;
    int jacobiDirection;   // 0: PRESSURE -> TEMPSCALAR, 1: back
    float4 impulseCenter;  // xyz
    float4 impulseColor;   // xyz
}

static const float kObstacleExterior = 1.0;
static const float kObstacleBoundary = 128.0 / 255.0;
static const float kObstacleInterior = 0.0;

uint cellIndex(int3 c) { return uint((c.z * gridSize + c.y) * gridSize + c.x); }
bool isInner(int3 c) { return all(c >= 1) && all(c <= gridSize - 2); }

// float -> R16 -> float by D3D's rule (sdk11_fluid.cpp roundToHalf): toward zero, past the
// range clamped to 65504, NaN, Inf and 0 kept.
float roundToHalf(float x)
{
    if (halfFloatStorage == 0 || x == 0 || !(abs(x) <= 3.402823466e38)) return x;
    float a = abs(x), r;
    if (a >= 65504) r = 65504;
    else if (a >= 6.103515625e-05) r = asfloat(asuint(a) & 0xFFFFE000u);  // normal half: 10 mantissa bits
    else r = trunc(a * 16777216.0) * 5.9604644775390625e-08;             // denormal half: multiples of 2^-24
    return x < 0 ? -r : r;
}
float4 roundToHalf4(float4 v) { return float4(roundToHalf(v.x), roundToHalf(v.y), roundToHalf(v.z), roundToHalf(v.w)); }
