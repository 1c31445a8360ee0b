// GPU twin of the main pass's hair geometry in render/sdk11_render.cpp::renderSdk11Frame:
// Hair.fx InterpolateGS's camera-facing strips (facing TransformedEyePosition) built in a
// vertex shader, six vertices per segment (the strip's triangles (0 1 2), (2 1 3)), pulled
// by SV_VertexID from the interpolated buffers; RenderPS.hlsl shades them.
#include "sdk11_frame.hlsli"

struct HairVertex
{
    float4 position : SV_Position;
    float3 tangent : TEXCOORD0;              // the end's normalized tangent
    float shadow : TEXCOORD1;                // the end's ShadowPCF
    float2 tex : TEXCOORD2;                  // (ribbon side 0 | 1, length along the strand)
    nointerpolation uint vertexA : TEXCOORD3;  // the segment's first vertex: ID and scalp uv
};

static const uint kStrip[6] = { 0, 1, 2, 2, 1, 3 };

HairVertex InterpolateGSVS(uint id : SV_VertexID)
{
    uint i = g_Segments[id / 6], corner = kStrip[id % 6];
    float4 a = g_InterpolatedPositionAndWidth[i], b = g_InterpolatedPositionAndWidth[i + 1];
    float width = g_StrandSizes[asuint(g_InterpolatedIdAlphaTex[i].x) & 1023] * 0.95;  // g_widthMulGS
    float3 tangent = normalize3(b.xyz - a.xyz);
    float3 sideVec = normalize3(cross3(eyeHair.xyz - a.xyz, tangent));
    float3 w0 = ((sideVec * 0.5) * width) * a.w, w1 = ((sideVec * 0.5) * width) * b.w;
    float3 c = corner == 0 ? a.xyz - w0 : corner == 1 ? a.xyz + w0 : corner == 2 ? b.xyz - w1 : b.xyz + w1;
    bool second = corner >= 2;
    uint end = second ? i + 1 : i;
    HairVertex o;
    o.position = mulPoint4(c, viewProj);
    o.tangent = normalize3(g_InterpolatedTangent[end].xyz);
    o.shadow = g_HairVertexShadow[end];
    o.tex = float2(float(corner & 1), g_InterpolatedIdAlphaTex[end].z);
    o.vertexA = i;
    return o;
}
