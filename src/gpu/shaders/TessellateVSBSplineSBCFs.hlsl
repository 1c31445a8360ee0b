// GPU twin of geom/sdk11_tessellate.cpp::tessellateVSBSplineSBCFs (Hair.fx
// TessellateVSBSplineSBCFs as a compute pass): frames from the simulated frames, x the
// chord to the next tessellated vertex (0 past the buffer's end, as Load returns), then
// GramSchmidtOrthoNormalize.
#include "sdk11_bspline.hlsli"
#include "sdk11_math.hlsli"

StructuredBuffer<float4> g_coordinateFramesSB : register(t1);
StructuredBuffer<float4> g_TessellatedMasterStrand : register(t2);
RWStructuredBuffer<float4> g_tessellatedCoordinateFrames : register(u0);

[numthreads(64, 1, 1)]
void TessellateVSBSplineSBCFs(uint3 id : SV_DispatchThreadID)
{
    uint n = g_NumTessellatedMasterStrandVertices;
    if (id.x >= n) return;
    uint4 i;
    float4 b;
    float u;
    tessellationWindow(id.x, i, b, u);
    float3 next = id.x + 1 < n ? g_TessellatedMasterStrand[id.x + 1].xyz : float3(0, 0, 0);
    float3 x = normalize3(next - g_TessellatedMasterStrand[id.x].xyz);
    float3 y = float3(0, 0, 0), z = float3(0, 0, 0);
    for (int c = 0; c < 4; ++c) y = y + g_coordinateFramesSB[3 * i[c] + 1].xyz * b[c];
    for (int k = 0; k < 4; ++k) z = z + g_coordinateFramesSB[3 * i[k] + 2].xyz * b[k];
#ifndef HAIRREF_BUG_NO_GRAM_SCHMIDT  // injected bug (gpu/sdk11_vulkan.h): y not made orthogonal to x
    y = y - x * dot(x, y);
#endif
    y = normalize3(y);
    z = (z - x * dot(x, z)) - y * dot(y, z);
    z = normalize3(z);
    g_tessellatedCoordinateFrames[3 * id.x + 0] = float4(x, 0);
    g_tessellatedCoordinateFrames[3 * id.x + 1] = float4(y, 0);
    g_tessellatedCoordinateFrames[3 * id.x + 2] = float4(z, 0);
}
