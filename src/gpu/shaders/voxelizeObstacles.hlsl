// GPU twin of geom/sdk11_interpolate.cpp::voxelizeObstacles (DensityGrid.cpp's
// HairGrid::voxelizeObstacles with Hair.fx PS_VOXELIZE_OBSTACLES and
// evaluateVertexInsideImplicits, as a compute pass: one thread per texel of the 32 slices
// of 32 x 32). The tags are bit masks (bit s: implicit s is a 'barycentricObstacle').
cbuffer Obstacles : register(b0)
{
    row_major float4x4 GridToWorld;
    row_major float4x4 CollisionSphereInverseTransformations[10];
    row_major float4x4 CollisionCylinderInverseTransformations[10];
    row_major float4x4 SphereNoMoveImplicitInverseTransform;
    int g_NumSphereImplicits;
    int g_NumCylinderImplicits;
    int g_NumSphereNoMoveImplicits;
    uint sphereTags;
    uint cylinderTags;
    uint noMoveTags;
    float insideValue;   // g_densityThreshold 2 + 0.0001, as the R16F target stores it
}

RWStructuredBuffer<float> Texture_Voxelized_Obstacles : register(u0);  // [(slice 32 + row) 32 + column]

[numthreads(32, 1, 1)]
void voxelizeObstacles(uint3 id : SV_DispatchThreadID)
{
    const uint n = 32;
    uint i = id.x, j = id.y, k = id.z;
    float3 g = float3((i + 0.5) / n - 0.5, 0.5 - (j + 0.5) / n, float(k) / n - 0.5);
    float3 p = mul(float4(g, 1), GridToWorld).xyz;
#ifdef HAIRREF_BUG_NO_SHRINK  // injected bug (gpu/sdk11_vulkan.h): the spheres voxelized at full size
    const float shrink = 1.0;
#else
    const float shrink = 1.2;
#endif
    bool inside = false;
    for (int s = 0; s < 9 && !inside; ++s)
        if (s < g_NumSphereImplicits && ((sphereTags >> s) & 1))
            inside = length(mul(float4(p, 1), CollisionSphereInverseTransformations[s]).xyz * shrink) < 1;
    for (int c = 0; c < 3 && !inside; ++c)
        if (c < g_NumCylinderImplicits && ((cylinderTags >> c) & 1))
        {
            float3 q = mul(float4(p, 1), CollisionCylinderInverseTransformations[c]).xyz;
            inside = abs(q.y) < 0.5 && sqrt(q.x * q.x + q.z * q.z) < 1;
        }
    if (!inside && g_NumSphereNoMoveImplicits > 0 && (noMoveTags & 1))
        inside = length(mul(float4(p, 1), SphereNoMoveImplicitInverseTransform).xyz) < 1;
    Texture_Voxelized_Obstacles[(k * n + j) * n + i] = inside ? insideValue : 0;
}
