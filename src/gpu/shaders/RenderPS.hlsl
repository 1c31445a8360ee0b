// Hair.fx RenderPS's twin (render/sdk11_render.cpp::renderPS): Kajiya-Kay with a primary
// and a secondary highlight and sparkles, the tangent shifted by the spec map, the
// strand's jitter and the specular noise; the base colour from the hair texture at the
// strand's scalp uv; the per-vertex shadow. Texture derivatives: ddx_fine / ddy_fine of
// the (side, length) coordinates (the CPU's are forward differences, render/sdk11_raster.h).
#include "sdk11_frame.hlsli"

struct HairVertex
{
    float4 position : SV_Position;
    float3 tangent : TEXCOORD0;
    float shadow : TEXCOORD1;
    float2 tex : TEXCOORD2;
    nointerpolation uint vertexA : TEXCOORD3;
};

FrameOutput RenderPS(HairVertex v)
{
    float texX = v.tex.x, texY = v.tex.y;
    float4 dTex = float4(ddx_fine(texX), ddx_fine(texY), ddy_fine(texX), ddy_fine(texY));
    int ID = int(asuint(g_InterpolatedIdAlphaTex[v.vertexA].x));
    float2 scalp = float2(g_InterpolatedIdAlphaTex[v.vertexA].w, g_InterpolatedTangent[v.vertexA].w);
    float ksP = ksKdKa.x, ksS = ksKdKa.y, kd = ksKdKa.z, ka = ksKdKa.w;
    float4 baseColor = sampleLinearWrap(0, scalp);
    float4 sc = float4((specColor.x + baseColor.x) * 0.5, (specColor.y + baseColor.y) * 0.5, (specColor.z + baseColor.z) * 0.5,
                       (specColor.w + baseColor.w) * 0.5);
    float2 tj = g_TangentJitter[ID & 1023];
    float3 outc = baseColor.xyz;
    float4 hairSpecTex = sampleAniso(ID & 3, float2(texX, texY), dTex);
    float4 specNoise = sampleLinearWrap(1, float2(texX, texY));
    hairSpecTex.x = hairSpecTex.x + 0.5;
    kd *= hairSpecTex.x;
    if (texY < 0.025)
    {
        kd *= 0.75;
        ka *= 0.75;
        ksP *= 0.75;
        ksS *= 0.75;
    }
    float3 V = viewVector.xyz, L = lightDirHair.xyz;
    float3 T = v.tangent;
    float3 sideVec = normalize3(cross3(V, T));
    float3 N = normalize3(cross3(T, sideVec));
    T = T + (N * (hairSpecTex.x - 0.5)) * 0.2;
    T = normalize3(T);
    float3 TP = T;
#ifdef HAIRREF_BUG_PRIMARY_SHIFT_SIGN  // injected bug (gpu/sdk11_vulkan.h): the primary highlight shifted the other way
    TP = TP - N * (0.3 * tj.x);
#else
    TP = TP + N * (0.3 * tj.x);
#endif
    TP = TP + (N * (specNoise.x - 0.5)) * 0.1;
    TP = normalize3(TP);
    float3 TS = T;
    TS = TS + N * (-0.3 + 0.4 * tj.y);
    TS = TS + (N * (specNoise.x - 0.5)) * 0.1;
    TS = normalize3(TS);
    float TdotL = dot(T, L), sinTL = sqrt(1 - TdotL * TdotL);
    float TPdotL = dot(TP, L), sinTPL = sqrt(1 - TPdotL * TPdotL);
    float TPdotE = dot(TP, V), sinTPE = sqrt(1 - TPdotE * TPdotE);
    float TSdotL = dot(TS, L), sinTSL = sqrt(1 - TSdotL * TSdotL);
    float TSdotE = dot(TS, V), sinTSE = sqrt(1 - TSdotE * TSdotE);
    float lightDiffuse = 1 - v.shadow;
    float lightSpec = hlslPow(lightDiffuse, 2);
    float specPrimary = abs(TPdotL * TPdotE + sinTPL * sinTPE);
    float primary = lightSpec * (ksP * hlslPow(specPrimary, specPowers.x));
    float secondary = lightSpec * (ksS * hlslPow(abs(TSdotL * TSdotE + sinTSL * sinTSE), specPowers.y));
    float sparkles = lightSpec * (specPowers.z * hlslPow(specPrimary, specPowers.w));
    float kdSin = kd * sinTL;
    outc = float3((((ka * outc.x + lightDiffuse * (kdSin * outc.x)) + primary) + secondary * sc.x) + sparkles,
                  (((ka * outc.y + lightDiffuse * (kdSin * outc.y)) + primary) + secondary * sc.y) + sparkles,
                  (((ka * outc.z + lightDiffuse * (kdSin * outc.z)) + primary) + secondary * sc.z) + sparkles);
    FrameOutput o;
    o.color = float4(outc, 1.0);
    o.hair = 1;
    return o;
}
