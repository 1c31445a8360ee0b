// GPU twin of sim/sdk11_fluid.cpp::Fluid::gaussianImpulse (FluidSim.fx's Gaussian, alpha
// blended into VELOCITY1: SRC_ALPHA / INV_SRC_ALPHA on rgb, ONE / ONE on alpha).
#include "sdk11_fluid.hlsli"

StructuredBuffer<float> OBSTACLES : register(t0);
RWStructuredBuffer<float4> VELOCITY1 : register(u0);

[numthreads(32, 1, 1)]
void fluidGaussianImpulse(uint3 id : SV_DispatchThreadID)
{
    int3 c = int3(id);
    if (c.x >= gridSize || !isInner(c)) return;
    uint ci = cellIndex(c);
    if (OBSTACLES[ci] <= kObstacleBoundary) return;
    float3 cell0 = float3(float(c.x) + 0.5, float(c.y) + 0.5, float(c.z));
    float dist = length3(cell0 - impulseCenter.xyz) * impulseRadius;
    float a = exp(-dist * dist);
    float4 d = VELOCITY1[ci];
    float ia = 1 - a;
    float3 color = impulseColor.xyz;
    VELOCITY1[ci] = roundToHalf4(float4(color.x * a + d.x * ia, color.y * a + d.y * ia, color.z * a + d.z * ia, a + d.w));
}
