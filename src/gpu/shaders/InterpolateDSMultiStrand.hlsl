// GPU twin of geom/sdk11_interpolate.cpp::interpolateDSMultiStrand (Hair.fx
// InterpolateDSMultiStrand with InterpolateConstHSMultiStrand's per-patch values): the M
// strands, barycentric in their wisp, blended toward a clump of the closest guide from
// 60 vertices before their group's first collision.
#include "sdk11_interpolate.hlsli"

StructuredBuffer<uint4> g_indices : register(t13);                    // each wisp's three guides
StructuredBuffer<float4> g_MasterStrandRootIndices : register(t14);   // their first tessellated vertex, as floats
StructuredBuffer<float4> g_MasterStrandLengths : register(t15);       // (count - 1) each, .w the least

uint findClosestIndex(float x, float y, float z)
{
    if (y > x) return z > y ? 2 : 1;
    return z > x ? 2 : 0;
}
float3 lerp3(float3 a, float3 b, float wa, float wb) { return a * wa + b * wb; }

[numthreads(128, 1, 1)]
void InterpolateDSMultiStrand(uint3 groupId : SV_GroupID, uint3 threadId : SV_GroupThreadID)
{
    StrandDraw d = g_StrandDraws[groupId.x];
    uint v = threadId.x;
    if (v >= d.vertices) return;
    uint iWisp = d.patch;
    uint4 g = g_indices[iWisp];
    float4 roots = g_MasterStrandRootIndices[iWisp];
    float lengthsw = g_MasterStrandLengths[iWisp].w;
    uint e = uint(d.ID) & 1023;
    float2 c = g_StrandCoordinates[e];
    float cx = c.x, cy = c.y, cz = (1 - c.x) - c.y;
#ifdef HAIRREF_BUG_BARY_SWAP  // injected bug (gpu/sdk11_vulkan.h): two weights swapped
    cx = c.y;
    cy = c.x;
#endif
    float2 uv0 = g_Attributes[g.x], uv1 = g_Attributes[g.y], uv2 = g_Attributes[g.z];
    float2 baryUv = float2((cx * uv0.x + cy * uv1.x) + cz * uv2.x, (cx * uv0.y + cy * uv1.y) + cz * uv2.y);
    float density = sampleLinearWrap(baryUv).x;
    uint vi[3];
    float ltr[3];
    float3 pm[3];
    for (int q = 0; q < 3; ++q)
    {
        vi[q] = uint(floor(roots[q])) + v;
        ltr[q] = g_TessellatedLengthsToRoots[vi[q]];
        pm[q] = g_TessellatedMasterStrand[vi[q]].xyz;
    }
    float3 baryP = (pm[0] * cx + pm[1] * cy) + pm[2] * cz;
    uint closest = findClosestIndex(cx, cy, cz);
    float baryL = (cx * ltr[0] + cy * ltr[1]) + cz * ltr[2];
    const int buffer = 60;
    float clumpWeight = 0, barycentricWeight = 1, l;
    float2 texcoords;
    float3 P;
    float collisions = d.collision;
    if (collisions < float(int(v) + buffer))
    {
        float2 cc = g_StrandCircularCoordinates[e];
        float cl = ltr[closest];
        float2 cuv = g_Attributes[g[closest]];
        float3 Y = g_tessellatedCoordinateFrames[3 * vi[closest] + 1].xyz;
        float3 Z = g_tessellatedCoordinateFrames[3 * vi[closest] + 2].xyz;
        float radius = g_clumpWidth * (g_topWidth * (1 - cl) + g_bottomWidth * cl);
        float3 clumpP = (pm[closest] + (Y * cc.x) * radius) + (Z * cc.y) * radius;
        clumpWeight = ((float(v) - collisions) + float(buffer)) / float(buffer);
        clumpWeight = clamp(clumpWeight, 0.0, 1.0);
        clumpWeight = sin((clumpWeight - 0.5) * PI) * 0.5 + 0.5;
        barycentricWeight = 1.0 - clumpWeight;
        P = lerp3(baryP, clumpP, barycentricWeight, clumpWeight);
        texcoords = float2(baryUv.x * barycentricWeight + cuv.x * clumpWeight, baryUv.y * barycentricWeight + cuv.y * clumpWeight);
        l = baryL * barycentricWeight + cl * clumpWeight;
    }
    else
    {
        P = baryP;
        texcoords = baryUv;
        l = baryL;
    }
    if (v == 0) P = P - g_tessellatedCoordinateFrames[3 * vi[closest]].xyz * 0.25;
    float width = density;
    float lt = g_lt + density * ((g_lt - 0.2) - g_lt);
    if (l > lt) width = width * ((1 + (lt * (1 - g_lv)) / (1 - lt)) - ((1 - g_lv) * l) / (1 - lt));
    width = width * g_fWidthHairsLOD;
    float baryTotal = (cx * g_Lengths[g.x] + cy * g_Lengths[g.y]) + cz * g_Lengths[g.z];
    float totalLength = baryTotal * barycentricWeight + g_Lengths[g[closest]] * clumpWeight;
    float tex = (l * totalLength) / g_maxLengthToRoot;
    float maxLength = (1.0 - g_thinning) + g_thinning * g_StrandLengths[e];
    if (l > maxLength || int(v) == int(lengthsw) - 1) width = EPSILON;
    float3 t0 = g_TessellatedTangents[vi[0]].xyz, t1 = g_TessellatedTangents[vi[1]].xyz, t2 = g_TessellatedTangents[vi[2]].xyz;
    float3 tc = g_TessellatedTangents[vi[closest]].xyz;
    float3 T = normalize3(lerp3((t0 * cx + t1 * cy) + t2 * cz, tc, barycentricWeight, clumpWeight));
    writeVertex(d.first + v, P, width, d.ID, tex, texcoords, T);
}
