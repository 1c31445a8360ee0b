// GPU twin of sim/sdk11_fluid.cpp::Fluid::project (FluidSim.fx's Project): VELOCITY0 =
// VELOCITY1 - grad(p) / rho, the normal component masked at boundary neighbours.
#include "sdk11_fluid.hlsli"

StructuredBuffer<float4> VELOCITY1 : register(t0);
StructuredBuffer<float> OBSTACLES : register(t1);
StructuredBuffer<float> PRESSURE : register(t2);
RWStructuredBuffer<float4> VELOCITY0 : register(u0);

bool isBoundary(int3 c) { return OBSTACLES[cellIndex(clamp(c, 0, gridSize - 1))] == kObstacleBoundary; }
float pressureAt(int3 c, float pC, inout float mask)
{
    if (isBoundary(c)) { mask = 0; return pC; }
    return PRESSURE[cellIndex(c)];
}

[numthreads(32, 1, 1)]
void fluidProject(uint3 id : SV_DispatchThreadID)
{
    int3 c = int3(id);
    if (c.x >= gridSize || !isInner(c)) return;
    uint ci = cellIndex(c);
    if (isBoundary(c))
    {
        VELOCITY0[ci] = float4(0, 0, 0, 0);
        return;
    }
    float pC = PRESSURE[ci];
    float3 mask = float3(1, 1, 1);
    float pL = pressureAt(c - int3(1, 0, 0), pC, mask.x), pR = pressureAt(c + int3(1, 0, 0), pC, mask.x);
    float pB = pressureAt(c - int3(0, 1, 0), pC, mask.y), pT = pressureAt(c + int3(0, 1, 0), pC, mask.y);
    float pD = pressureAt(c - int3(0, 0, 1), pC, mask.z), pU = pressureAt(c + int3(0, 0, 1), pC, mask.z);
    float3 grad = float3(0.5 * (pR - pL), 0.5 * (pT - pB), 0.5 * (pU - pD));
    float3 v = VELOCITY1[ci].xyz - grad * invRho;
    float3 o = float3(mask.x * v.x, mask.y * v.y, mask.z * v.z) + float3(0, 0, 0);
    VELOCITY0[ci] = roundToHalf4(float4(o, 0));
}
