// GPU twin of geom/sdk11_interpolate.cpp::renderCollisions (Hair.fx
// InterpolateDSMultiStrandCollisionsWithGS, its GS and InterpolatePSMultiStrandCollisions
// into g_CollisionsTexture with a min blend): each M strand's vertices 0 .. n - 2 at their
// barycentric point, tested against the obstacle voxels; the least colliding vertex of each
// group of strands, as float bits (non-negative floats order as unsigned integers).
#include "sdk11_interpolate.hlsli"

StructuredBuffer<float4> g_MasterStrandRootIndices : register(t14);
StructuredBuffer<float> Texture_Voxelized_Obstacles : register(t16);  // [(slice 32 + row) 32 + column]
RWStructuredBuffer<uint> g_CollisionsTexture : register(u3);          // [wisp 200 + column], cleared to 1000

float nearestEven(float x)  // rint
{
    float r = floor(x), d = x - r;
    if (d > 0.5 || (d == 0.5 && fmod(r, 2.0) != 0)) r = r + 1;
    return r;
}

// ObstacleTexture::sample: bilinear in x, y (clamp), the slice the nearest.
float sampleObstacles(float x, float y, float slice)
{
    const int n = 32;
    int k = clamp(int(nearestEven(slice)), 0, n - 1);
    float tx = clamp(x * float(n) - 0.5, 0.0, float(n - 1)), ty = clamp(y * float(n) - 0.5, 0.0, float(n - 1));
    int i0 = min(int(tx), n - 2), j0 = min(int(ty), n - 2);
    float ax = tx - float(i0), ay = ty - float(j0);
    uint base = uint(k * n);
    float a = Texture_Voxelized_Obstacles[(base + j0) * n + i0], b = Texture_Voxelized_Obstacles[(base + j0) * n + i0 + 1];
    float c = Texture_Voxelized_Obstacles[(base + j0 + 1) * n + i0], d = Texture_Voxelized_Obstacles[(base + j0 + 1) * n + i0 + 1];
    float top = a + (b - a) * ax;
    float bottom = c + (d - c) * ax;
    return top + (bottom - top) * ay;
}

[numthreads(128, 1, 1)]
void InterpolateDSMultiStrandCollisionsWithGS(uint3 groupId : SV_GroupID, uint3 threadId : SV_GroupThreadID)
{
    StrandDraw d = g_StrandDraws[groupId.x];
    uint v = threadId.x;
    if (v + 1 >= d.vertices) return;
    float2 c = g_StrandCoordinates[uint(d.ID) & 1023];
    float cz = (1 - c.x) - c.y;
    float4 roots = g_MasterStrandRootIndices[d.patch];
    float3 m0 = g_TessellatedMasterStrand[uint(floor(roots.x)) + v].xyz;
    float3 m1 = g_TessellatedMasterStrand[uint(floor(roots.y)) + v].xyz;
    float3 m2 = g_TessellatedMasterStrand[uint(floor(roots.z)) + v].xyz;
    float3 p = (m0 * c.x + m1 * c.y) + m2 * cz;
    float4 g = mulPoint4(p, WorldToGrid);
    float gx = g.x + 0.5, gy = g.y + 0.5, gz = g.z + 0.5;
    float dens = sampleObstacles(gx, 1 - gy, gz * 32.0);
    float threshold = collisionThreshold;
#ifdef HAIRREF_BUG_COLLISION_THRESHOLD  // injected bug (gpu/sdk11_vulkan.h): any density collides
    threshold = 0;
#endif
    if (dens > threshold) InterlockedMin(g_CollisionsTexture[d.patch * 200 + d.column], asuint(float(v)));
}
