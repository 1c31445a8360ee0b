// GPU twin of geom/sdk11_interpolate.cpp::interpolateDSSingleStrand (Hair.fx
// InterpolateDSSingleStrand_NORMAL with InterpolateConstHSSingleStrand's per-patch values):
// the S strands, clumped around their guide.
#include "sdk11_interpolate.hlsli"

StructuredBuffer<int2> g_GuideVertices : register(t13);  // each guide's first tessellated vertex and count

[numthreads(128, 1, 1)]
void InterpolateDSSingleStrand(uint3 groupId : SV_GroupID, uint3 threadId : SV_GroupThreadID)
{
    StrandDraw d = g_StrandDraws[groupId.x];
    uint v = threadId.x;
    if (v >= d.vertices) return;
    uint guide = d.patch;
    int2 gv = g_GuideVertices[guide];
    uint root = uint(gv.x);
    int masterStrandLength = gv.y;
    float2 texcoords = g_Attributes[guide];
    float totalLength = g_Lengths[guide];
    float hairDensity = sampleLinearWrap(texcoords).x;
    uint e = uint(d.ID) & 1023;
    uint vi = root + v;
    float l = g_TessellatedLengthsToRoots[vi];
    float2 cc = g_StrandCircularCoordinates[e];
    float2 jitter = g_strandDeviations[e * lengthMax + v];
    if (g_bCurlyHair)
    {
        float2 curl = g_curlDeviations[guide * lengthMax + v];
        jitter = float2(jitter.x + curl.x, jitter.y + curl.y);
    }
    cc = float2(cc.x + jitter.x, cc.y + jitter.y);
    float3 Y = g_tessellatedCoordinateFrames[3 * vi + 1].xyz, Z = g_tessellatedCoordinateFrames[3 * vi + 2].xyz;
#ifdef HAIRREF_BUG_CLUMP_RADIUS_FLIP  // injected bug (gpu/sdk11_vulkan.h): the taper reversed
    float radius = g_clumpWidth * (g_bottomWidth * (1 - l) + g_topWidth * l);
#else
    float radius = g_clumpWidth * (g_topWidth * (1 - l) + g_bottomWidth * l);
#endif
    float3 P = (g_TessellatedMasterStrand[vi].xyz + (Y * cc.x) * radius) + (Z * cc.y) * radius;
    if (v == 0) P = P - g_tessellatedCoordinateFrames[3 * vi].xyz * 0.25;
    float width = hairDensity;
    float maxLength = (1.0 - g_thinning) + g_thinning * g_StrandLengths[e];
    if (l > maxLength || int(v) == masterStrandLength - 2) width = EPSILON;
    float lt = g_lt * maxLength;
    if (l > lt) width = width * ((1 + (lt * (1 - g_lv)) / (1 - lt)) - ((1 - g_lv) * l) / (1 - lt));
    width = width * g_fWidthHairsLOD;
    float tex = (l * totalLength) / g_maxLengthToRoot;
    writeVertex(d.first + v, P, width, d.ID, tex, texcoords, normalize3(g_TessellatedTangents[vi].xyz));
}
