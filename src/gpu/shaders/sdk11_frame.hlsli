// The main pass of render/sdk11_render.cpp::renderSdk11Frame on Vulkan's graphics pipeline
// (Hair.fx's RenderMeshDepthPass, PSDrawPlane, MeshPSShadows, MeshPS, InterpolateGS +
// RenderPS): the constants and resources every shader of the pass shares (one register
// each, so one descriptor set serves all five pipelines), and the pixel shaders' helpers in
// the CPU's arithmetic order. Textures are float4 texels as the CPU reads them (byte /
// 255), one buffer with a table of (offset, width, height) per texture and level:
//   0 the hair texture, 1 specNoise, 2 + 16 m + l level l of HairSpecMap0(m+1).
// A width of 0 is a missing texture, read as white (the CPU's rule).
#ifndef HAIRREF_SDK11_FRAME_HLSLI
#define HAIRREF_SDK11_FRAME_HLSLI
#include "sdk11_math.hlsli"

cbuffer FramePass : register(b0)
{
    row_major float4x4 viewProj;                 // the camera's; the hair and the floor
    row_major float4x4 faceViewProj;             // g_TotalTransform x viewProj: the meshes
    row_major float4x4 totalTransform;           // the meshes' world matrix
    row_major float4x4 mLightView;
    row_major float4x4 mLightViewProjClip2Tex;
    float4 eyeHair;                              // TransformedEyePosition: the strips face it; the meshes' E
    float4 viewVector;                           // RenderPS's constant V
    float4 lightDirHair;                         // vLightDirObjectSpace: RenderPS's L
    float4 vLightDir;                            // the light's propagation direction (world)
    float4 lightPos;                             // the floor's light point, g_Center - vLightDir
    float4 specColor;                            // g_specColor
    float4 ksKdKa;                               // ksP, ksS, kd, ka
    float4 specPowers;                           // specPowerPrimary, specPowerSecondary, ksP_sparkles, specPowerPrimarySparkles
    int4 specLevelCounts;                        // levels of HairSpecMap01..04 (0: white)
    int shadows;                                 // g_renderShadows
    int shadowMapSize;
}

StructuredBuffer<uint> g_Segments : register(t0);                        // each segment's first vertex, in draw order
StructuredBuffer<float4> g_InterpolatedPositionAndWidth : register(t1);  // (P, width)
StructuredBuffer<float4> g_InterpolatedIdAlphaTex : register(t2);        // (asfloat(ID), 1, tex, scalp u)
StructuredBuffer<float4> g_InterpolatedTangent : register(t3);           // (T, scalp v)
StructuredBuffer<float> g_StrandSizes : register(t4);
StructuredBuffer<float> g_HairVertexShadow : register(t5);               // ShadowPCF per vertex (0 without shadows)
StructuredBuffer<float2> g_TangentJitter : register(t6);
StructuredBuffer<float4> g_MeshPositions : register(t7);                 // face then scalp, three per triangle: (object P, u)
StructuredBuffer<float4> g_MeshNormals : register(t8);                   // (normalized N, v)
StructuredBuffer<float4> g_PlaneCorners : register(t9);                  // the floor's six vertices
StructuredBuffer<float> g_ShadowMap : register(t10);                     // size^2, row 0 the top
StructuredBuffer<float4> g_Texels : register(t11);
StructuredBuffer<int4> g_TextureLevels : register(t12);                  // (offset, width, height, 0)

struct FrameOutput
{
    float4 color : SV_Target0;  // the back buffer (R8G8B8A8_UNORM)
    float hair : SV_Target1;    // 1 where the hair wrote last: resolved, the hair coverage
};

float hlslPow(float x, float y) { return exp2(y * log2(x)); }
float saturate1(float x) { return clamp(x, 0.0, 1.0); }
float4 lerp4(float4 a, float4 b, float t) { return float4(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t, a.w + (b.w - a.w) * t); }

// samLinear (wrap, bilinear) on one texture level (geom/sdk11_interpolate.cpp sampleLinearWrap).
float4 sampleLinearWrap(int entry, float2 uv)
{
    int4 t = g_TextureLevels[entry];
    int W = t.y, H = t.z;
    if (W == 0) return float4(1, 1, 1, 1);
    float tx = uv.x * float(W) - 0.5, ty = uv.y * float(H) - 0.5;
    float fx = floor(tx), fy = floor(ty);
    int i0 = int(fx), j0 = int(fy);
    float ax = tx - fx, ay = ty - fy;
    int i1 = ((i0 + 1) % W + W) % W, j1 = ((j0 + 1) % H + H) % H;
    i0 = (i0 % W + W) % W;
    j0 = (j0 % H + H) % H;
    float4 a = g_Texels[t.x + j0 * W + i0], b = g_Texels[t.x + j0 * W + i1];
    float4 c = g_Texels[t.x + j1 * W + i0], d = g_Texels[t.x + j1 * W + i1];
    return lerp4(lerp4(a, b, ax), lerp4(c, d, ax), ay);
}

// samAniso's Sample (render/sdk11_render.cpp sampleAniso): the footprint's major axis in N
// trilinear taps. d = (ddx u, ddx v, ddy u, ddy v).
float4 sampleAniso(int map, float2 uv, float4 d)
{
    int levels = specLevelCounts[map];
    if (levels == 0) return float4(1, 1, 1, 1);
    int first = 2 + 16 * map;
    float W = float(g_TextureLevels[first].y), H = float(g_TextureLevels[first].z);
    float ax = d.x * W, ay = d.y * H, bx = d.z * W, by = d.w * H;
    float la = sqrt(ax * ax + ay * ay), lb = sqrt(bx * bx + by * by);
    float major = max(la, lb), minor = min(la, lb);
    int n = minor > 0.0 ? clamp(int(ceil(major / minor)), 1, 16) : (major > 0.0 ? 16 : 1);
    float lod = clamp(major > 0.0 ? log2(major / float(n)) : 0.0, 0.0, float(levels - 1));
    int l0 = int(floor(lod)), l1 = min(l0 + 1, levels - 1);
    float ft = lod - float(l0);
    float du = la >= lb ? d.x : d.z, dv = la >= lb ? d.y : d.w;
    float4 acc = float4(0, 0, 0, 0);
    for (int k = 0; k < n; ++k)
    {
        float s = (float(k) + 0.5) / float(n) - 0.5;
        float2 p = float2(uv.x + du * s, uv.y + dv * s);
        float4 c = lerp4(sampleLinearWrap(first + l0, p), sampleLinearWrap(first + l1, p), ft);
        acc = float4(acc.x + c.x, acc.y + c.y, acc.z + c.z, acc.w + c.w);
    }
    float inv = 1.0 / float(n);
    return float4(acc.x * inv, acc.y * inv, acc.z * inv, acc.w * inv);
}

// PCF_FILTER: W x W comparison taps (bilinear, clamp, LESS_EQUAL) with the 0.3 bias.
float cmpTap(int i, int j, float d)
{
    i = clamp(i, 0, shadowMapSize - 1);
    j = clamp(j, 0, shadowMapSize - 1);
    return d <= g_ShadowMap[j * shadowMapSize + i] ? 1.0 : 0.0;
}
float pcfFilter(float u, float v, float d, int W)
{
    d -= 0.3;
    float texel = 1.0 / float(shadowMapSize);
    u -= (float(W - 1) / 2.0) * texel;
    v -= (float(W - 1) / 2.0) * texel;
    float lit = 0.0;
    for (int i = 0; i < W; ++i)
        for (int j = 0; j < W; ++j)
        {
            float tx = (u + float(i) * texel) * float(shadowMapSize) - 0.5, ty = (v + float(j) * texel) * float(shadowMapSize) - 0.5;
            float fx = floor(tx), fy = floor(ty);
            int x0 = int(fx), y0 = int(fy);
            float ax = tx - fx, ay = ty - fy;
            float top = cmpTap(x0, y0, d) + (cmpTap(x0 + 1, y0, d) - cmpTap(x0, y0, d)) * ax;
            float bottom = cmpTap(x0, y0 + 1, d) + (cmpTap(x0 + 1, y0 + 1, d) - cmpTap(x0, y0 + 1, d)) * ax;
            lit += top + (bottom - top) * ay;
        }
    return lit * (1.0 / float(W * W));
}

// The light reaching world point w through the shadow map (1 without shadows).
float lit(float3 w, int W)
{
    if (shadows == 0) return 1.0;
    float4 tc = mulPoint4(w, mLightViewProjClip2Tex);
    return pcfFilter(tc.x, tc.y, mulPoint4(w, mLightView).z, W);
}

struct MeshVertex
{
    float4 position : SV_Position;
    float3 world : TEXCOORD0;
    float3 normal : TEXCOORD1;
    float2 uv : TEXCOORD2;
};

#endif
