// Hair.fx MeshVS / MeshVSShadows' twin for the main pass (render/sdk11_render.cpp, the
// meshes' vertices): the face and the scalp through g_TotalTransform, for the depth
// pre-pass (RenderMeshDepthPass) and the Equal passes (MeshPSShadows.hlsl, MeshPS.hlsl).
#include "sdk11_frame.hlsli"

MeshVertex MeshVS(uint id : SV_VertexID)
{
    float4 p = g_MeshPositions[id], n = g_MeshNormals[id];
    MeshVertex o;
    o.position = mulPoint4(p.xyz, faceViewProj);
    o.world = mulPoint(p.xyz, totalTransform);
    o.normal = n.xyz;
    o.uv = float2(p.w, n.w);
    return o;
}
