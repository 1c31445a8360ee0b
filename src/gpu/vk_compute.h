#pragma once
// A small Vulkan runner for the HLSL twins of the CPU passes (compiled to SPIR-V by
// glslangValidator): on one shared device it reflects a module's resources by name (OpName
// of each bound variable, or of its block type), binds host buffers to them, dispatches a
// compute shader or draws with vertex + pixel shader pairs into a render target (graphics
// mode: R32F and RGBA8 colours, depth, MSAA with resolve), times it with timestamp queries, and reads buffers and the target back. Resources supported: storage buffers
// (RWStructuredBuffer), uniform buffers (cbuffer, filled member by member at the SPIR-V
// offsets), uniform texel buffers (Buffer<T>), 3D sampled images (Texture3D, RGBA32F)
// and samplers (linear, clamp).
//
// With noContraction, every float add, subtract, multiply, divide and matrix/vector
// product of the module is decorated NoContraction before it is loaded, so a driver that
// would fuse a*b+c (lavapipe does) keeps the HLSL's unfused arithmetic (rule N2).
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace hairref::gpu {

enum class ResourceKind { kStorageBuffer, kUniformBuffer, kUniformTexelBuffer, kSampledImage3D, kSampler };

struct ShaderResource {
  std::string name;
  ResourceKind kind = ResourceKind::kStorageBuffer;
  uint32_t set = 0, binding = 0;
  std::vector<uint32_t> memberOffsets;  // uniform buffers: byte offset of each member
};

struct SpirvModule {
  std::vector<uint32_t> words;
  std::vector<ShaderResource> resources;
  uint32_t noContractionAdded = 0;
  uint32_t invariantAdded = 0;  // vertex position outputs decorated Invariant
};
// Reads a .spv file, reflects its resources, decorates a vertex shader's position Invariant
// (pipelines drawing the same mesh at depth Equal need the same bits) and (optionally)
// adds NoContraction.
SpirvModule loadSpirv(const std::string& path, bool noContraction);

struct DeviceInfo {
  int index = 0;          // in vkEnumeratePhysicalDevices' order
  std::string name, api;  // "NVIDIA H100 80GB HBM3", "1.3.277"
  std::string driver;     // driver name and version (VkPhysicalDeviceDriverProperties)
  uint32_t vendorId = 0, deviceId = 0;
  uint32_t sampleCounts = 0;  // the MSAA sample counts it draws colour and depth with (bit n: 2^n samples)
};
// Every Vulkan device this machine has. Throws when no Vulkan driver is installed.
std::vector<DeviceInfo> listDevices();

// One logical device with a compute queue, shared by the runners of a pipeline.
class Device {
 public:
  // selector: "" the first device; "lavapipe" the CPU driver (llvmpipe); "nvidia" the first
  // NVIDIA device; a number: that index; other text: the first device whose name holds it.
  // Throws naming the devices there are when none matches.
  static std::shared_ptr<Device> open(const std::string& selector = "");
  ~Device();
  const DeviceInfo& info() const;
  struct Impl;

 private:
  Device() = default;
  std::unique_ptr<Impl> impl_;
  friend class ShaderRunner;
};

// What a graphics-mode runner draws with: a vertex and pixel shader pair (vertices pulled
// from buffers by SV_VertexID, no vertex input; triangle lists, no culling) and its fixed
// state. D3D's depth functions Less and Equal; no colour write: a depth-only pass.
struct DrawPipeline {
  const SpirvModule* vs = nullptr;
  std::string vsEntry;
  const SpirvModule* ps = nullptr;
  std::string psEntry;
  bool depthEqual = false, depthWrite = true, colorWrite = true;
};
enum class TargetFormat { kR32F, kRGBA8 };
// The render target: colour attachments (SV_Target0, 1, ...) and a D32 depth buffer, all
// with `samples` samples at Vulkan's standard locations (D3D's); with more than one sample
// each colour is resolved (the driver's box average) before it is read back. D3D's
// viewport: y down (a negative-height Vulkan viewport), depth 0..1.
struct TargetDesc {
  int width = 0, height = 0, samples = 1;
  std::vector<TargetFormat> colors;
};
struct DrawCall {
  int pipeline = 0;
  uint32_t firstVertex = 0, vertexCount = 0;
};

// Runs one compute shader, or draws into a render target with one or more pipelines,
// binding host buffers to the resources of all its modules by name.
class ShaderRunner {
 public:
  // A compute shader, on the first device or on a shared one.
  explicit ShaderRunner(const SpirvModule& module, const std::string& entry);
  ShaderRunner(std::shared_ptr<Device> device, const SpirvModule& module, const std::string& entry);
  // Graphics mode: the pipelines, in the order DrawCall::pipeline counts them, and the
  // target. A resource named in several modules must have the same binding in each.
  ShaderRunner(std::shared_ptr<Device> device, const std::vector<DrawPipeline>& pipelines, const TargetDesc& target);
  ~ShaderRunner();
  ShaderRunner(const ShaderRunner&) = delete;
  ShaderRunner& operator=(const ShaderRunner&) = delete;

  std::string deviceName() const;
  bool has(const std::string& resource) const;
  // Contents of a named resource. Texel buffers take a format: 1..4 floats or 1 int32
  // per element (texelFloats = 0 for int). Uniform buffers take the bytes of each member.
  void setBuffer(const std::string& name, const void* data, size_t bytes);
  void setTexelBuffer(const std::string& name, const void* data, size_t bytes, int texelFloats);
  void setUniformMembers(const std::string& name, const std::vector<std::vector<uint8_t>>& members);
  void setImage3D(const std::string& name, int w, int h, int d, const float* rgba);
  void read(const std::string& name, void* data, size_t bytes) const;
  // Dispatch and wait; returns the seconds between submit and fence.
  double dispatch(uint32_t groupsX, uint32_t groupsY = 1, uint32_t groupsZ = 1);
  // Graphics: one render pass: clear (each colour to its value, depth to 1), the draws in
  // order, resolve, wait; then readTarget copies colour attachment `index` (width x height
  // texels of its format, row 0 the top).
  double draw(const std::vector<DrawCall>& draws, const std::vector<std::array<float, 4>>& clearColors);
  void readTarget(int index, void* out) const;
  // The last dispatch's (or draw's) time on the device (timestamp queries around it), or -1 when the
  // queue has no timestamps.
  double lastGpuSeconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hairref::gpu
