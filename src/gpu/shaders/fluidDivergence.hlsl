// GPU twin of sim/sdk11_fluid.cpp::Fluid::divergence (FluidSim.fx's Divergence): boundary
// neighbours contribute the obstacle velocity (0).
#include "sdk11_fluid.hlsli"

StructuredBuffer<float4> VELOCITY1 : register(t0);
StructuredBuffer<float> OBSTACLES : register(t1);
RWStructuredBuffer<float> DIVERGENCE : register(u0);

float4 field(int3 c)
{
    int3 k = clamp(c, 0, gridSize - 1);
    if (OBSTACLES[cellIndex(k)] == kObstacleBoundary) return float4(0, 0, 0, 0);
    return VELOCITY1[cellIndex(k)];
}

[numthreads(32, 1, 1)]
void fluidDivergence(uint3 id : SV_DispatchThreadID)
{
    int3 c = int3(id);
    if (c.x >= gridSize || !isInner(c)) return;
    float4 L = field(c - int3(1, 0, 0)), R = field(c + int3(1, 0, 0)), B = field(c - int3(0, 1, 0)), T = field(c + int3(0, 1, 0));
    float4 D = field(c - int3(0, 0, 1)), U = field(c + int3(0, 0, 1));
    DIVERGENCE[cellIndex(c)] = roundToHalf(0.5 * (((R.x - L.x) + (T.y - B.y)) + (U.z - D.z)));
}
