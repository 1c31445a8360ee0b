// The float arithmetic of core/sdk11_math.h written out in HLSL, so that a GPU twin and its
// CPU pass evaluate the same expressions in the same order. Driver built-ins whose inner
// order the SPIR-V does not fix (GLSL.std.450 Normalize, Cross) are spelled out here; the
// runner marks every float operation NoContraction (gpu/vk_compute.h).
#ifndef HAIRREF_SDK11_MATH_HLSLI
#define HAIRREF_SDK11_MATH_HLSLI

float length3(float3 v) { return sqrt(dot(v, v)); }
float3 normalize3(float3 v) { return v * (1.0 / sqrt(dot(v, v))); }
float3 cross3(float3 a, float3 b) { return float3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x); }

// mul(float4(p, 1), M) (the CPU's mulPoint4 / mulPoint).
float4 mulPoint4(float3 p, row_major float4x4 M) { return mul(float4(p, 1), M); }
float3 mulPoint(float3 p, row_major float4x4 M) { return mul(float4(p, 1), M).xyz; }
// mul(float4(v, 1), M) with M's translation row replaced by (0, 0, 0, 1).
float3 mulNoTranslation(float3 v, row_major float4x4 M)
{
    row_major float4x4 t = M;
    t._41 = 0; t._42 = 0; t._43 = 0; t._44 = 1;
    return mul(float4(v, 1), t).xyz;
}

#endif
