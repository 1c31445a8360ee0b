// sim/sdk11_simulate.cpp VelocityTexture3D::sampleLinearClamp written out: a 3D texture's
// SampleLevel(linear, clamp, level 0) with exact weights, x then y then z. The SDK samples
// through the hardware, whose weights are quantized (8 bits on D3D11 GPUs: the CPU's
// filterFractionBits fix option; lavapipe's differ from exact by ulps), so the twins read
// the texels themselves. The includer defines TRILINEAR_TEXTURE (a StructuredBuffer<float4>,
// [(z n + y) n + x]) and TRILINEAR_SIZE (n).
float4 trilinearTexel(int x, int y, int z) { return TRILINEAR_TEXTURE[(z * TRILINEAR_SIZE + y) * TRILINEAR_SIZE + x]; }
float4 lerp4(float4 a, float4 b, float t) { return float4(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t, a.w + (b.w - a.w) * t); }

float4 sampleLinearClamp(float3 uvw)
{
    int i0[3], i1[3];
    float f[3];
    for (int a = 0; a < 3; ++a)
    {
        float t = uvw[a] * float(TRILINEAR_SIZE) - 0.5;
        t = isnan(t) ? t : clamp(t, 0.0, float(TRILINEAR_SIZE - 1));
        float fl = floor(t);
        f[a] = t - fl;
        int i = abs(fl) <= 3.402823466e38 ? int(clamp(fl, -1.0, float(TRILINEAR_SIZE))) : 0;
        i0[a] = clamp(i, 0, TRILINEAR_SIZE - 1);
        i1[a] = clamp(i + 1, 0, TRILINEAR_SIZE - 1);
    }
    float4 c00 = lerp4(trilinearTexel(i0[0], i0[1], i0[2]), trilinearTexel(i1[0], i0[1], i0[2]), f[0]);
    float4 c10 = lerp4(trilinearTexel(i0[0], i1[1], i0[2]), trilinearTexel(i1[0], i1[1], i0[2]), f[0]);
    float4 c01 = lerp4(trilinearTexel(i0[0], i0[1], i1[2]), trilinearTexel(i1[0], i0[1], i1[2]), f[0]);
    float4 c11 = lerp4(trilinearTexel(i0[0], i1[1], i1[2]), trilinearTexel(i1[0], i1[1], i1[2]), f[0]);
    return lerp4(lerp4(c00, c10, f[1]), lerp4(c01, c11, f[1]), f[2]);
}
