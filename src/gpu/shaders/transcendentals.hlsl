// The driver's asin, sin, cos and exp (the frame rotation and the wind's impulse use them),
// measured against the C library by gpu/vk_compute_test.cpp: one thread per argument.
RWStructuredBuffer<float4> values : register(u0);  // in: x in [0, 1]; out: (asin x, sin x, cos x, exp(-4 x))

cbuffer Count : register(b0)
{
    uint count;
}

[numthreads(64, 1, 1)]
void transcendentals(uint3 id : SV_DispatchThreadID)
{
    if (id.x >= count) return;
    float x = values[id.x].x;
    values[id.x] = float4(asin(x), sin(x), cos(x), exp(-4 * x));
}
