// Hair.fx PSDrawPlane's twin (render/sdk11_render.cpp, the floor): white x the
// interpolated light vector (renormalized) against the normal x 16 x 16 PCF, alpha too.
#include "sdk11_frame.hlsli"

struct PlaneVertex
{
    float4 position : SV_Position;
    float3 world : TEXCOORD0;
    float3 toLight : TEXCOORD1;
};

FrameOutput PSDrawPlane(PlaneVertex v)
{
    float c = dot(float3(0, 1, 0), normalize3(v.toLight)) * lit(v.world, 16);
    FrameOutput o;
    o.color = float4(c, c, c, c);
    o.hair = 0;
    return o;
}
