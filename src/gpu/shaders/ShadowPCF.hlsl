// GPU twin of render/sdk11_render.cpp::shadowPCF per hair vertex (Hair.fx ShadowPCF, as
// SHADOWS_VS evaluates it for every interpolated vertex): 36 taps of the shadow map at
// +-1, +-3, +-5 texels, each 1 - exp(-8 max(z - z0, 0)) where z >= z0, averaged.
#include "sdk11_math.hlsli"

cbuffer ShadowPCFConstants : register(b0)
{
    row_major float4x4 hairToLightWorld;
    row_major float4x4 mLightViewProjClip2Tex;
    row_major float4x4 mLightView;
    int mapSize;
    uint vertexCount;
}

StructuredBuffer<float4> g_InterpolatedPositionAndWidth : register(t0);
StructuredBuffer<float> g_ShadowMap : register(t1);  // size^2, row 0 the top
RWStructuredBuffer<float> g_HairVertexShadow : register(u0);

float shadowPCF(float u, float v, float z)
{
    int i0 = int(floor(u * float(mapSize))), j0 = int(floor(v * float(mapSize)));
    float shadow = 0;
    for (int dx = -5; dx <= 5; dx += 2)
        for (int dy = -5; dy <= 5; dy += 2)
        {
            int i = clamp(i0 + dx, 0, mapSize - 1), j = clamp(j0 + dy, 0, mapSize - 1);
            float z0 = g_ShadowMap[j * mapSize + i];
            shadow += z >= z0 ? 1.0 - exp2((-8.0 * max(z - z0, 0.0)) * 1.44269504) : 0.0;
        }
    return shadow * (1.0 / 36.0);
}

[numthreads(64, 1, 1)]
void ShadowPCF(uint3 id : SV_DispatchThreadID)
{
    if (id.x >= vertexCount) return;
    float3 pos = mulPoint(g_InterpolatedPositionAndWidth[id.x].xyz, hairToLightWorld);
    float4 tc = mulPoint4(pos, mLightViewProjClip2Tex);
    g_HairVertexShadow[id.x] = shadowPCF(tc.x, tc.y, mulPoint4(pos, mLightView).z);
}
