// GPU twin of the shadow map's geometry in render/sdk11_render.cpp::renderSdk11Frame (the
// light's depth pass): Hair.fx InterpolateGS's camera-facing strips, here facing the light
// centre and built in a vertex shader (six vertices per segment, the strip's triangles
// (0 1 2), (2 1 3)), then the face's triangles; RenderDepthPSSmall.hlsl writes the
// light-view depth. Vertices are pulled by SV_VertexID from the interpolated buffers.
#include "sdk11_math.hlsli"

cbuffer ShadowPass : register(b0)
{
    row_major float4x4 hairToLightWorld;  // HairToWorld (identity with fix_shadow_mirror)
    row_major float4x4 totalTransform;    // the face's world matrix
    row_major float4x4 mLightViewProj;
    row_major float4x4 mLightView;
    float4 lightCenter;                   // the strips face it (xyz)
    uint segmentCount;
}

StructuredBuffer<uint> g_Segments : register(t0);                        // each segment's first vertex
StructuredBuffer<float4> g_InterpolatedPositionAndWidth : register(t1);  // (P, width)
StructuredBuffer<float4> g_InterpolatedIdAlphaTex : register(t2);        // (asfloat(ID), ...)
StructuredBuffer<float> g_StrandSizes : register(t3);
StructuredBuffer<float4> g_FacePositions : register(t4);                 // three per triangle, object space

struct DepthVertex
{
    float4 position : SV_Position;
    float lightZ : TEXCOORD0;
};

static const uint kStrip[6] = { 0, 1, 2, 2, 1, 3 };

DepthVertex InterpolateGSDepthVS(uint id : SV_VertexID)
{
    float3 pos;
    if (id < 6 * segmentCount)
    {
        uint i = g_Segments[id / 6], corner = kStrip[id % 6];
        float4 a = g_InterpolatedPositionAndWidth[i], b = g_InterpolatedPositionAndWidth[i + 1];
        float width = g_StrandSizes[asuint(g_InterpolatedIdAlphaTex[i].x) & 1023] * 0.95;  // g_widthMulGS
#ifdef HAIRREF_BUG_SHADOW_STRIP_WIDTH  // injected bug (gpu/sdk11_vulkan.h): strips twice as wide in the light's view
        width = width * 2;
#endif
        float3 tangent = normalize3(b.xyz - a.xyz);
        float3 sideVec = normalize3(cross3(lightCenter.xyz - a.xyz, tangent));
        float3 w0 = ((sideVec * 0.5) * width) * a.w, w1 = ((sideVec * 0.5) * width) * b.w;
        float3 c = corner == 0 ? a.xyz - w0 : corner == 1 ? a.xyz + w0 : corner == 2 ? b.xyz - w1 : b.xyz + w1;
        pos = mulPoint(c, hairToLightWorld);
    }
    else
    {
        pos = mulPoint(g_FacePositions[id - 6 * segmentCount].xyz, totalTransform);
    }
    DepthVertex o;
    o.position = mulPoint4(pos, mLightViewProj);
    o.lightZ = mulPoint4(pos, mLightView).z;
    return o;
}
