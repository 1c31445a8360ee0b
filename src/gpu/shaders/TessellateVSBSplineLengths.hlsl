// GPU twin of geom/sdk11_tessellate.cpp::tessellateVSBSplineLengths (Hair.fx
// TessellateVSBSplineLengths as a compute pass): the basis over the rest fractions.
#include "sdk11_bspline.hlsli"

StructuredBuffer<float> g_LengthsToRoots : register(t1);
RWStructuredBuffer<float> g_TessellatedLengthsToRoots : register(u0);

[numthreads(64, 1, 1)]
void TessellateVSBSplineLengths(uint3 id : SV_DispatchThreadID)
{
    if (id.x >= g_NumTessellatedMasterStrandVertices) return;
    uint4 i;
    float4 b;
    float u;
    tessellationWindow(id.x, i, b, u);
    float L[4] = { g_LengthsToRoots[i.x], g_LengthsToRoots[i.y], g_LengthsToRoots[i.z], g_LengthsToRoots[i.w] };
    float length = 0;
    for (int c = 0; c < 4; ++c) length += b[c] * L[c];
    g_TessellatedLengthsToRoots[id.x] = length;
}
