// GPU twin of sim/sdk11_fluid.cpp::Fluid::voxelizeObstacles (FluidSim.fx's obstacle demux):
// OBSTACLES cleared to exterior, each inner cell claimed by the first implicit it lies in.
#include "sdk11_fluid.hlsli"

RWStructuredBuffer<float> OBSTACLES : register(u0);

[numthreads(32, 1, 1)]
void fluidVoxelizeObstacles(uint3 id : SV_DispatchThreadID)
{
    int3 c = int3(id);
    if (c.x >= gridSize) return;
    float value = kObstacleExterior;
    if (isInner(c))
    {
        float N = float(gridSize);
        float3 local = float3((float(c.x) + 0.5) / N - 0.5, 0.5 - (float(c.y) + 0.5) / N, float(c.z) / N - 0.5);
        float3 p = mulPoint(local, GridToWorld);
        bool claimed = false;
        for (int s = 0; s < g_NumSphereImplicits && !claimed; ++s)
        {
            float distanceToPush = 1 - length3(mulPoint(p, CollisionSphereInverseTransformations[s]));
            if (distanceToPush < 0) continue;
            value = distanceToPush > 0.4 ? kObstacleInterior : kObstacleBoundary;
            claimed = true;
        }
        for (int k = 0; k < g_NumCylinderImplicits && !claimed; ++k)
        {
            float3 t = mulPoint(p, CollisionCylinderInverseTransformations[k]);
            if (!(abs(t.y) < 0.5)) continue;
            float hmy = 0.5 - abs(t.y);
            t.y = 0;
            float l = length3(t);
            if (!(l < 1)) continue;
            if (hmy < 0.5 && hmy > 0 && hmy < 1 - l) value = abs(hmy) > 0.2 ? kObstacleInterior : kObstacleBoundary;
            else value = (1 - l) > 0.2 ? kObstacleInterior : kObstacleBoundary;
            claimed = true;
        }
    }
    OBSTACLES[cellIndex(c)] = value;
}
