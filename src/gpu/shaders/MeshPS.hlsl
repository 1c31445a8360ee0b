// Hair.fx MeshPS's twin with g_useScalpTexture (render/sdk11_render.cpp, the scalp): the
// hair texture at the scalp's uv, lit by the light's direction, no shadow. Also the depth
// pre-pass's pixel shader, with colour writes off.
#include "sdk11_frame.hlsli"

FrameOutput MeshPS(MeshVertex v)
{
    float4 ambientColor = sampleLinearWrap(0, v.uv);
    float3 N = v.normal;
    float diffuse = 0.5 * dot(-N, vLightDir.xyz) + 0.5;
    float3 E = normalize3(eyeHair.xyz - v.world);
    float3 R = E - N * (2.0 * dot(N, E));
    float spec = hlslPow(max(dot(R, vLightDir.xyz), 0.0), 5.0);
    float k = diffuse * 1.0 + spec * 0.1;
    FrameOutput o;
    o.color = float4(k * ambientColor.x, k * ambientColor.y, k * ambientColor.z, 1.0);
    o.hair = 0;
    return o;
}
