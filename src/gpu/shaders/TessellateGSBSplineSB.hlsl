// GPU twin of geom/sdk11_tessellate.cpp::tessellateGSBSplineSB (Hair.fx TessellateGSBSplineSB
// as a compute pass): positions and unnormalized tangents of every tessellated vertex.
#include "sdk11_bspline.hlsli"

StructuredBuffer<float4> g_MasterStrandSB : register(t1);
RWStructuredBuffer<float4> g_TessellatedMasterStrand : register(u0);
RWStructuredBuffer<float4> g_TessellatedTangents : register(u1);

[numthreads(64, 1, 1)]
void TessellateGSBSplineSB(uint3 id : SV_DispatchThreadID)
{
    if (id.x >= g_NumTessellatedMasterStrandVertices) return;
    uint4 i;
    float4 b;
    float u;
    tessellationWindow(id.x, i, b, u);
    float4 C[4] = { g_MasterStrandSB[i.x], g_MasterStrandSB[i.y], g_MasterStrandSB[i.z], g_MasterStrandSB[i.w] };
    float4 pos = float4(0, 0, 0, C[0].w);
    for (int c = 0; c < 4; ++c) pos += b[c] * C[c];
    // mul(float3(u * u, u, 1), basisMatrixQuadratic), the constant row first.
    float t0 = u * u, t1 = u;
    float3 bt = float3((0.5 + t1 * -1.0) + t0 * 0.5, (0.5 + t1 * 1.0) + t0 * -1.0, (0.0 + t1 * 0.0) + t0 * 0.5);
    float3 t = float3(0, 0, 0);
    for (int k = 0; k < 3; ++k) t = t + (C[k + 1].xyz - C[k].xyz) * bt[k];
    g_TessellatedMasterStrand[id.x] = pos;
    g_TessellatedTangents[id.x] = float4(t, 0);
}
