// GPU twin of geom/sdk11_tessellate.cpp::tessellateVSBSplineLengths (Hair.fx
// TessellateVSBSplineLengths as a compute pass): the basis over the rest fractions.
#include "sdk11_bspline.hlsli"

StructuredBuffer<float> g_LengthsToRoots : register(t1);
RWStructuredBuffer<float> g_TessellatedLengthsToRoots : register(u0);

[numthreads(64, 1, 1)]
void TessellateVSBSplineLengths(uint3 id : SV_DispatchThreadID)
{
    if (id.x >= g_NumTessellatedMasterStrandVertices) return;
    uint first, i0, i1, i2, i3;
    float u;
    int repeat;
    controlWindow(g_TessellatedMasterStrandVBInitial[id.x], first, u, repeat);
    windowIndices(first, repeat, i0, i1, i2, i3);
    float4 b = bsplineBasis(u);
    float L[4] = { g_LengthsToRoots[i0], g_LengthsToRoots[i1], g_LengthsToRoots[i2], g_LengthsToRoots[i3] };
    float length = 0;
    for (int c = 0; c < 4; ++c) length += b[c] * L[c];
    g_TessellatedLengthsToRoots[id.x] = length;
}
