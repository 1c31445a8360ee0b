// GPU twin of sim/sdk11_fluid.cpp::Fluid::advectVelocity (FluidSim.fx's Advect): VELOCITY1
// is VELOCITY0 traced back by dt v, trilinear with the CPU's exact weights and clamping
// (VelocityTexture3D::sampleLinearClamp, written out; the SDK's sampler is the hardware's).
#include "sdk11_fluid.hlsli"

StructuredBuffer<float4> VELOCITY0 : register(t0);
StructuredBuffer<float> OBSTACLES : register(t1);
RWStructuredBuffer<float4> VELOCITY1 : register(u0);

float4 texel(int x, int y, int z) { return VELOCITY0[cellIndex(int3(x, y, z))]; }
float4 lerp4(float4 a, float4 b, float t) { return float4(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t, a.w + (b.w - a.w) * t); }

float4 sampleLinearClamp(float3 uvw)
{
    int i0[3], i1[3];
    float f[3];
    for (int a = 0; a < 3; ++a)
    {
        float t = uvw[a] * float(gridSize) - 0.5;
        t = isnan(t) ? t : clamp(t, 0.0, float(gridSize - 1));
        float fl = floor(t);
        f[a] = t - fl;
        int i = abs(fl) <= 3.402823466e38 ? int(clamp(fl, -1.0, float(gridSize))) : 0;
        i0[a] = clamp(i, 0, gridSize - 1);
        i1[a] = clamp(i + 1, 0, gridSize - 1);
    }
    float4 c00 = lerp4(texel(i0[0], i0[1], i0[2]), texel(i1[0], i0[1], i0[2]), f[0]);
    float4 c10 = lerp4(texel(i0[0], i1[1], i0[2]), texel(i1[0], i1[1], i0[2]), f[0]);
    float4 c01 = lerp4(texel(i0[0], i0[1], i1[2]), texel(i1[0], i0[1], i1[2]), f[0]);
    float4 c11 = lerp4(texel(i0[0], i1[1], i1[2]), texel(i1[0], i1[1], i1[2]), f[0]);
    return lerp4(lerp4(c00, c10, f[1]), lerp4(c01, c11, f[1]), f[2]);
}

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
