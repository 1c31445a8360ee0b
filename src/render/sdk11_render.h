#pragma once
// The SDK 11 Hair sample's frame (Hair/Hair.fx, Hair/Hair.cpp, Hair/HairShadows.h), pass
// for pass on the D3D11 rasterizer of render/sdk11_raster.h, in OnD3D11FrameRender's
// order:
//   shadow map     HairShadows::UpdateMatrices' light box; hair ribbons
//                  (InterpolateGSDepthShadows: facing the light box's centre, z-mirrored by
//                  HairToWorldTransform, RenderDepthPSSmall) and the face (MeshDepthVS) into
//                  a 1024^2 R32F map of light-view z, cleared to FLT_MAX
//   ShadowPCF      per hair vertex (SHADOWS_VS): 36 point taps at offsets +-1, +-3, +-5,
//                  1 - exp(-8 (z - z0)) where z >= z0, averaged
//   main pass      clear 0.3176 grey; the face and scalp into depth (RenderMeshDepthPass);
//                  the floor (PSDrawPlane, 16 x 16 comparison PCF); the face (MeshPSShadows,
//                  22 x 22 comparison PCF with bias 0.3) and the scalp (MeshPS with the hair
//                  texture) at depth Equal; the M then S
//                  hair ribbons (InterpolateGS, RenderPS); 8x MSAA, box resolve
// The hair is drawn in its own (hair) space, which the SDK's screen transform treats as
// world; the eye it faces and shades with is z-mirrored by g_InvInitialTotalTransform, as
// the sample does (docs/sdk11.md, "quirks").
// Arithmetic: float32, HLSL left to right; pow(x, y) = exp2(y log2(x)) as HLSL defines
// it; normalize as core/sdk11_math.h. Determinism: bitwise (the rasterizer's bands).
#include <array>
#include <functional>
#include <cstdint>
#include <string>
#include <vector>

#include "core/sdk11_math.h"
#include "core/vec.h"
#include "geom/sdk11_interpolate.h"
#include "model/asset.h"
#include "render/sdk11_raster.h"

namespace hairref::sdk11 {

// hairShadingParameters: the three presets of OnD3D11CreateDevice (0 blond is the default).
struct HairShadingParameters {
  float ksP, ksS, kd, ka, specPowerPrimary, specPowerSecondary, ksP_sparkles, specPowerPrimarySparkles;
  std::array<float, 4> specColor;  // g_specColor (/255)
};
const HairShadingParameters& hairShadingPreset(int index);  // 0 blond, 1 brown, 2 red

struct Sdk11RenderParams {
  int width = 1024, height = 768;        // the sample's window
  int samples = 8;                       // SampleDesc.Count
  Vec3f eye{-9.81684f, -0.238484f, -15.0457f}, at{0, 0, 0};  // camera preset 1
  float fovY = 3.141592654f / 3.0f, zNear = 0.1f, zFar = 5000.0f;
  Vec3f lightEye{2.19152f, 15.6187f, -14.4954f};              // the light camera, preset 1
  int preset = 0;
  bool shadows = true;                   // g_renderShadows
  bool floor = true, face = true;        // g_RenderFloor, g_RenderScene
  int shadowMapSize = 1024;              // LIGHT_RES
  // The sample draws the hair into the shadow map (and looks its vertices up there) through
  // HairToWorldTransform, a z mirror for the long hair, while the face goes in unmirrored:
  // the hair's shadow lands mirrored, over the face. Off: the sample's behaviour; on: the
  // hair enters the map as it is drawn on screen (hairref's fix, a separate option).
  bool fixShadowMirror = false;
};

// The textures RenderPS and the meshes read.
struct Sdk11Textures {
  const Image8* hairTexture = nullptr;              // the preset's hairbase*.dds (samLinear, level 0)
  const std::array<std::vector<Image8>, 4>* hairSpecMaps = nullptr;  // HairSpecMap01..04, every level (samAniso); null: white
  const Image8* specularNoise = nullptr;            // specNoise.dds (level 0)
};

struct Sdk11ShadowPass;
struct Sdk11MainPass;

struct Sdk11Scene {
  const InterpolatedHair* hair = nullptr;
  const StrandVariables* vars = nullptr;
  const TriMesh* face = nullptr;          // Face.sdkmesh (positions, normals, uv)
  const TriMesh* scalp = nullptr;         // scalp_mesh.sdkmesh (drawn with the hair texture)
  Float4x4 totalTransform;                // g_TotalTransform: the face's world matrix
  Float4x4 lightBoxTransform;             // g_TotalTransform as OnFrameMove saw it (the previous frame's): g_Center for the light box
  Float4x4 hairToWorld;                   // HairToWorldTransform (the asset's InitialTotalTransform)
  float maxHairLength = 0;                // g_maxHairLength
  float scalpMaxRadius = 0;               // g_scalpMaxRadius: the head implicit's largest scale
  Sdk11Textures textures;
  // The shadow map's depth pass (hair strips facing the light, then the face) and ShadowPCF
  // per hair vertex on a backend (gpu/sdk11_vulkan.h: Vulkan's graphics pipeline, then a
  // compute pass); null: here. Fills the R32F map (size^2, row 0 the top) and one shadow
  // per interpolated vertex.
  std::function<void(const Sdk11ShadowPass&, std::vector<float>* map, std::vector<float>* vertexShadow)> shadowMapPass;
  // The main pass (depth pre-pass, floor, face, scalp, hair; MSAA, resolve) on a backend
  // (gpu/sdk11_vulkan.h: Vulkan's graphics pipeline); null: here. Fills the resolved
  // pixels (rows from the top) and the hair coverage per pixel.
  std::function<void(const Sdk11MainPass&, std::vector<std::array<uint8_t, 4>>* pixels, std::vector<float>* hairCoverage)> mainPass;
};

// HairShadows::UpdateMatrices: the light's view, its ortho box around g_Center +- e.
struct LightMatrices {
  Float4x4 mLightView, mLightViewProj, mLightViewProjClip2Tex;
  Vec3f vLightDir;          // propagation direction (world)
  Vec3f lightCenter;        // GetLightCenterWorld()
};
LightMatrices updateLightMatrices(const Vec3f& lightEye, const Vec3f& bbCenter, float extent);

// What the shadow map's depth pass draws.
struct Sdk11ShadowPass {
  const InterpolatedHair* hair = nullptr;
  const StrandVariables* vars = nullptr;
  const std::vector<uint32_t>* segments = nullptr;  // each segment's first vertex, in draw order
  const TriMesh* face = nullptr;                    // null: no face
  Float4x4 hairToLightWorld, totalTransform;
  LightMatrices light;
  int size = 0;
};

// What the main pass draws, with the frame's constants as renderSdk11Frame derives them.
struct Sdk11MainPass {
  const Sdk11RenderParams* params = nullptr;
  const HairShadingParameters* shading = nullptr;
  const Sdk11Textures* textures = nullptr;
  const InterpolatedHair* hair = nullptr;
  const StrandVariables* vars = nullptr;
  const std::vector<uint32_t>* segments = nullptr;  // each segment's first vertex, in draw order
  const std::vector<float>* hairShadow = nullptr;   // ShadowPCF per vertex (zeros without shadows)
  const std::vector<float>* shadowMap = nullptr;    // the light-view z map
  const TriMesh* face = nullptr;                    // null: not drawn
  const TriMesh* scalp = nullptr;
  bool floor = false;
  std::array<Vec3f, 6> floorVertices;               // the plane's two triangles
  Float4x4 viewProj, faceViewProj, totalTransform;
  LightMatrices light;
  Vec3f eyeHair, viewVector, lightDirHair, lightPos;  // TransformedEyePosition, RenderPS's V and L, the floor's light point
};

// D3DXMatrixLookAtLH, PerspectiveFovLH, OrthoLH (float).
Float4x4 lookAtLH(const Vec3f& eye, const Vec3f& at, const Vec3f& up);
Float4x4 perspectiveFovLH(float fovY, float aspect, float zn, float zf);
Float4x4 orthoLH(float w, float h, float zn, float zf);

// ShadowPCF with USE_ABSORPTION: the hair's shadow at light texture coordinates tc and
// light-view depth z over the R32F map (size^2, cleared to FLT_MAX).
float shadowPCF(const std::vector<float>& map, int size, float u, float v, float z);

// RenderPS for one pixel: tangent T (interpolated), tex (ribbon side, length), the
// shadow, the strand's scalp uv and ID; V and L as the frame sets them.
Vec4f renderPS(const HairShadingParameters& p, const Sdk11Textures& tx, const StrandVariables& sv, const Vec3f& T, float texX,
               float texY, const std::array<float, 4>& texDerivatives, float shadow, Vec2f scalpTexcoords, int32_t ID,
               const Vec3f& V, const Vec3f& L);

struct Sdk11Frame {
  int width = 0, height = 0;
  std::vector<std::array<uint8_t, 4>> pixels;  // the resolved back buffer (R8G8B8A8_UNORM, rows from the top)
  std::vector<float> hairCoverage;             // per pixel, the fraction of samples the hair wrote last
  std::vector<float> shadowMap;                // the light-view z map (FLT_MAX: empty)
  std::vector<float> hairShadow;               // per hair vertex, ShadowPCF
  DrawStats hairDraw, faceDraw, floorDraw, shadowDraw;
};
Sdk11Frame renderSdk11Frame(const Sdk11RenderParams& p, const Sdk11Scene& scene);


}  // namespace hairref::sdk11
