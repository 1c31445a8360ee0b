// Shared by the tessellation twins (TessellateGSBSplineSB.hlsl, TessellateVSBSplineSBCFs.hlsl,
// TessellateVSBSplineLengths.hlsl): the draw points, the control window and the basis, as
// geom/sdk11_tessellate.cpp has them (the SDK's Hair.fx as a compute pass, one thread per
// tessellated vertex). The runner marks every float operation NoContraction.
struct HairAdjacencyVertex
{
    uint controlVertexIndex;
    float u;
};

StructuredBuffer<HairAdjacencyVertex> g_TessellatedMasterStrandVBInitial : register(t0);

cbuffer Tessellation : register(b0)
{
    uint g_NumTessellatedMasterStrandVertices;
}

#ifdef HAIRREF_BUG_CATMULL_ROM  // injected bug (gpu/sdk11_vulkan.h): the Catmull-Rom basis instead of the B-spline's
static const float4x4 basisMatrix = float4x4(-0.5, 1.5, -1.5, 0.5,
                                              1.0, -2.5, 2.0, -0.5,
                                             -0.5, 0, 0.5, 0,
                                              0, 1, 0, 0);
#else
static const float4x4 basisMatrix = float4x4(-1 / 6.0, 3 / 6.0, -3 / 6.0, 1 / 6.0,
                                              3 / 6.0, -6 / 6.0, 3 / 6.0, 0,
                                             -3 / 6.0, 0, 3 / 6.0, 0,
                                              1 / 6.0, 4 / 6.0, 1 / 6.0, 0);
#endif

float4 bsplineBasis(float u)
{
    return mul(float4((u * u) * u, u * u, u, 1), basisMatrix);
}

// The first of the four control vertices, u decoded into [0, 1], and which end repeats
// (-1: C0 = C1 at a strand's first segment, +1: C3 = C2 at its last).
void controlWindow(HairAdjacencyVertex v, out uint first, out float u, out int repeat)
{
    first = v.controlVertexIndex;
    u = v.u;
    repeat = 0;
    if (v.u < 0) { u = v.u + 2; repeat = -1; }
    else if (v.u > 1) { u = v.u - 2; repeat = 1; }
}

// The window's four indices (the repeated end read twice).
void windowIndices(uint first, int repeat, out uint i0, out uint i1, out uint i2, out uint i3)
{
    if (repeat < 0) { i0 = first; i1 = first; i2 = first + 1; i3 = first + 2; }
    else if (repeat > 0) { i0 = first + 1; i1 = first + 2; i2 = first + 3; i3 = first + 3; }
    else { i0 = first; i1 = first + 1; i2 = first + 2; i3 = first + 3; }
}

// Tessellated vertex k's window: its four control-vertex indices, basis weights and u.
void tessellationWindow(uint k, out uint4 idx, out float4 b, out float u)
{
    uint first;
    int repeat;
    controlWindow(g_TessellatedMasterStrandVBInitial[k], first, u, repeat);
    windowIndices(first, repeat, idx.x, idx.y, idx.z, idx.w);
    b = bsplineBasis(u);
}
