// GPU twin of sim/sdk11_fluid.cpp::Fluid::advectVelocity (FluidSim.fx's Advect): VELOCITY1
// is VELOCITY0 traced back by dt v, trilinear with the CPU's exact weights and clamping
// (sdk11_trilinear.hlsli; the SDK's sampler is the hardware's).
#include "sdk11_fluid.hlsli"

StructuredBuffer<float4> VELOCITY0 : register(t0);
StructuredBuffer<float> OBSTACLES : register(t1);
RWStructuredBuffer<float4> VELOCITY1 : register(u0);

#define TRILINEAR_TEXTURE VELOCITY0
#define TRILINEAR_SIZE gridSize
#include "sdk11_trilinear.hlsli"

[numthreads(32, 1, 1)]
void fluidAdvectVelocity(uint3 id : SV_DispatchThreadID)
{
    int3 c = int3(id);
    if (c.x >= gridSize || !isInner(c)) return;
    uint ci = cellIndex(c);
    if (OBSTACLES[ci] <= kObstacleBoundary)
    {
        VELOCITY1[ci] = float4(0, 0, 0, 0);
        return;
    }
    float N = float(gridSize), dt = timestep;
#ifdef HAIRREF_BUG_ADVECT_FORWARD  // injected bug (gpu/sdk11_vulkan.h): traced forward
    dt = -dt;
#endif
    float4 v = VELOCITY0[ci];
    float3 pos = float3(float(c.x) + 0.5 - dt * v.x, float(c.y) + 0.5 - dt * v.y, float(c.z) - dt * v.z);
    float3 npos = float3(pos.x / N, pos.y / N, (pos.z + 0.5) / N);
    float4 r = sampleLinearClamp(npos);
    VELOCITY1[ci] = roundToHalf4(float4(r.x * 1.0, r.y * 1.0, r.z * 1.0, r.w * 1.0));
}
