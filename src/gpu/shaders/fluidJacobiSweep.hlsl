// GPU twin of sim/sdk11_fluid.cpp::Fluid::jacobiSweep (FluidSim.fx's Jacobi): one sweep,
// PRESSURE -> TEMPSCALAR (jacobiDirection 0) or back (1); boundary neighbours take the
// centre's pressure.
#include "sdk11_fluid.hlsli"

StructuredBuffer<float> OBSTACLES : register(t0);
StructuredBuffer<float> DIVERGENCE : register(t1);
RWStructuredBuffer<float> PRESSURE : register(u0);
RWStructuredBuffer<float> TEMPSCALAR : register(u1);

float source(uint i) { return jacobiDirection == 0 ? PRESSURE[i] : TEMPSCALAR[i]; }
float neighbour(int3 c, float pC)
{
    int3 k = clamp(c, 0, gridSize - 1);
#ifdef HAIRREF_BUG_JACOBI_NO_BOUNDARY  // injected bug (gpu/sdk11_vulkan.h): a boundary neighbour at pressure 0
    return OBSTACLES[cellIndex(k)] == kObstacleBoundary ? 0 : source(cellIndex(c));
#else
    return OBSTACLES[cellIndex(k)] == kObstacleBoundary ? pC : source(cellIndex(c));
#endif
}

[numthreads(32, 1, 1)]
void fluidJacobiSweep(uint3 id : SV_DispatchThreadID)
{
    int3 c = int3(id);
    if (c.x >= gridSize || !isInner(c)) return;
    uint ci = cellIndex(c);
    float pC = source(ci);
    float sum = ((((neighbour(c - int3(1, 0, 0), pC) + neighbour(c + int3(1, 0, 0), pC)) + neighbour(c - int3(0, 1, 0), pC)) +
                 neighbour(c + int3(0, 1, 0), pC)) + neighbour(c + int3(0, 0, 1), pC)) + neighbour(c - int3(0, 0, 1), pC);
    float p = roundToHalf((sum - DIVERGENCE[ci]) / 6.0);
    if (jacobiDirection == 0) TEMPSCALAR[ci] = p;
    else PRESSURE[ci] = p;
}
