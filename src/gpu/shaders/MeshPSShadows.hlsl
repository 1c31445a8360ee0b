// Hair.fx MeshPSShadows' twin (render/sdk11_render.cpp, the face): 22 x 22 PCF of the
// shadow map, a key light L2; meshAOMap.dds is not shipped, so ambientColor is white
// (docs/sdk11.md, G5).
#include "sdk11_frame.hlsli"

FrameOutput MeshPSShadows(MeshVertex v)
{
    float3 N = v.normal;
    float3 L2 = float3(-0.102307, -0.729127, 0.676688);
    float3 ambientColor = float3(1.0, 1.0, 1.0);
    float ambient = ambientColor.x * 0.15;
    float shadowLit = lit(v.world, 22);
    float diffuse = 0.5 * dot(-N, vLightDir.xyz) + 0.5;
    float key = 0.15 * (ambient + saturate1(dot(-N, L2)));
    float3 E = normalize3(eyeHair.xyz - v.world);
    float3 R = E - N * (2.0 * dot(N, E));
    float spec = hlslPow(max(dot(R, vLightDir.xyz), 0.0), 5.0);
    float k = (diffuse * 0.85 + spec * 0.1) * shadowLit;
    FrameOutput o;
    o.color = float4(k * ambientColor.x + key, k * ambientColor.y + key, k * ambientColor.z + key, 1.0);
    o.hair = 0;
    return o;
}
