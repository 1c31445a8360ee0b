// Shared by the interpolation twins (InterpolateDSSingleStrand.hlsl,
// InterpolateDSMultiStrand.hlsl, InterpolateDSMultiStrandCollisionsWithGS.hlsl): the
// tessellated guides, the strand variables and the draw table, as
// geom/sdk11_interpolate.cpp has them. The hull shaders' counts and the tessellator's
// isolines are the host's (layoutInterpolatedHair: one StrandDraw per drawn strand); the
// twins are the domain shaders as compute, one thread group per drawn strand and one
// thread per isoline vertex.
#include "sdk11_math.hlsli"

#define EPSILON 0.0001
#define PI 3.14159265

cbuffer Interpolate : register(b0)
{
    row_major float4x4 WorldToGrid;
    float g_clumpWidth;
    float g_topWidth;
    float g_bottomWidth;
    float g_thinning;
    float g_lt;
    float g_lv;
    float g_fWidthHairsLOD;
    float g_maxLengthToRoot;
    int g_bCurlyHair;
    int lengthMax;       // StrandVariables::lengthMax: the deviations' stride
    int mapWidth;        // the pass's density-thickness map (float RGBA texels)
    int mapHeight;
    float collisionThreshold;  // g_densityThreshold 1.8
}

struct StrandDraw
{
    uint patch;      // wisp (M) or guide (S)
    int ID;
    uint vertices;
    uint first;      // its first vertex in the output
    float collision; // M: the collision texture's first colliding vertex of its group
    uint column;     // M: its collision texture column
    uint pad0, pad1;
};

StructuredBuffer<StrandDraw> g_StrandDraws : register(t0);
StructuredBuffer<float4> g_TessellatedMasterStrand : register(t1);
StructuredBuffer<float4> g_TessellatedTangents : register(t2);
StructuredBuffer<float4> g_tessellatedCoordinateFrames : register(t3);
StructuredBuffer<float> g_TessellatedLengthsToRoots : register(t4);
StructuredBuffer<float2> g_StrandCircularCoordinates : register(t5);
StructuredBuffer<float2> g_StrandCoordinates : register(t6);
StructuredBuffer<float2> g_strandDeviations : register(t7);
StructuredBuffer<float2> g_curlDeviations : register(t8);
StructuredBuffer<float> g_StrandLengths : register(t9);
StructuredBuffer<float2> g_Attributes : register(t10);
StructuredBuffer<float> g_Lengths : register(t11);          // each guide's total length
StructuredBuffer<float4> densityThicknessMap : register(t12);  // texels, byte / 255
RWStructuredBuffer<float4> g_InterpolatedPositionAndWidth : register(u0);
RWStructuredBuffer<float4> g_InterpolatedIdAlphaTex : register(u1);
RWStructuredBuffer<float4> g_InterpolatedTangent : register(u2);

float4 lerp4(float4 a, float4 b, float t) { return float4(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t, a.w + (b.w - a.w) * t); }

// samLinear (wrap, bilinear, exact weights) at uv (sdk11_interpolate.cpp sampleLinearWrap).
float4 sampleLinearWrap(float2 uv)
{
    int W = mapWidth, H = mapHeight;
    float tx = uv.x * float(W) - 0.5, ty = uv.y * float(H) - 0.5;
    float fx = floor(tx), fy = floor(ty);
    int i0 = int(fx), j0 = int(fy);
    float ax = tx - fx, ay = ty - fy;
    int i1 = ((i0 + 1) % W + W) % W, j1 = ((j0 + 1) % H + H) % H;
    i0 = (i0 % W + W) % W;
    j0 = (j0 % H + H) % H;
    float4 a = densityThicknessMap[j0 * W + i0], b = densityThicknessMap[j0 * W + i1];
    float4 c = densityThicknessMap[j1 * W + i0], d = densityThicknessMap[j1 * W + i1];
    return lerp4(lerp4(a, b, ax), lerp4(c, d, ax), ay);
}

void writeVertex(uint o, float3 P, float width, int ID, float tex, float2 scalp, float3 T)
{
    g_InterpolatedPositionAndWidth[o] = float4(P, width);
    g_InterpolatedIdAlphaTex[o] = float4(asfloat(ID), 1, tex, scalp.x);
    g_InterpolatedTangent[o] = float4(T, scalp.y);
}
