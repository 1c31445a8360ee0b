// The floor's vertex shader (Hair.fx's plane: CreatePlane(30, -10); render/sdk11_render.cpp):
// the per-vertex vector to the light point, interpolated for PSDrawPlane.hlsl.
#include "sdk11_frame.hlsli"

struct PlaneVertex
{
    float4 position : SV_Position;
    float3 world : TEXCOORD0;
    float3 toLight : TEXCOORD1;
};

PlaneVertex VSDrawPlane(uint id : SV_VertexID)
{
    float3 q = g_PlaneCorners[id].xyz;
    PlaneVertex o;
    o.position = mulPoint4(q, viewProj);
    o.world = q;
    o.toLight = normalize3(lightPos.xyz - q);
    return o;
}
