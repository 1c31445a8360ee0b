// Hair.fx RenderDepthPSSmall's twin: the light-view depth into the R32F shadow map
// (InterpolateGSDepthVS.hlsl draws the strips and the face).
struct DepthVertex
{
    float4 position : SV_Position;
    float lightZ : TEXCOORD0;
};

float4 RenderDepthPSSmall(DepthVertex v) : SV_Target
{
    return float4(v.lightZ, 0, 0, 0);
}
