#pragma once
// A small Vulkan runner for the HLSL twins of the CPU passes (compiled to SPIR-V by
// glslangValidator): on one shared device it reflects a module's resources by name (OpName
// of each bound variable, or of its block type), binds host buffers to them, dispatches a
// compute shader or draws with a vertex + pixel shader pair into an R32F target (graphics
// mode), times it with timestamp queries, and reads buffers and the target back. Resources supported: storage buffers
// (RWStructuredBuffer), uniform buffers (cbuffer, filled member by member at the SPIR-V
// offsets), uniform texel buffers (Buffer<T>), 3D sampled images (Texture3D, RGBA32F)
// and samplers (linear, clamp).
//
// With noContraction, every float add, subtract, multiply, divide and matrix/vector
// product of the module is decorated NoContraction before it is loaded, so a driver that
// would fuse a*b+c (lavapipe does) keeps the HLSL's unfused arithmetic (rule N2).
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
};
// Reads a .spv file, reflects its resources, and (optionally) adds NoContraction.
SpirvModule loadSpirv(const std::string& path, bool noContraction);

struct DeviceInfo {
  int index = 0;          // in vkEnumeratePhysicalDevices' order
  std::string name, api;  // "NVIDIA H100 80GB HBM3", "1.3.277"
  std::string driver;     // driver name and version (VkPhysicalDeviceDriverProperties)
  uint32_t vendorId = 0, deviceId = 0;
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

// Runs one compute shader, or one vertex + pixel shader pair into an R32F target with a
// depth buffer (the shadow map's passes), binding host buffers to its resources by name.
class ShaderRunner {
 public:
  // A compute shader, on the first device or on a shared one.
  explicit ShaderRunner(const SpirvModule& module, const std::string& entry);
  ShaderRunner(std::shared_ptr<Device> device, const SpirvModule& module, const std::string& entry);
  // A vertex and pixel shader drawing triangle lists (vertices pulled from buffers by
  // SV_VertexID, no vertex input) into width x height: R32_SFLOAT colour, D32 depth with
  // LESS, one sample, D3D's viewport (y down; a negative-height Vulkan viewport), no
  // culling. The pixel shader may have no resources of its own.
  ShaderRunner(std::shared_ptr<Device> device, const SpirvModule& vs, const std::string& vsEntry, const SpirvModule& ps,
               const std::string& psEntry, int width, int height);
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
  // Graphics: clear (colour clearValue, depth 1), draw vertexCount vertices, wait; then
  // readTarget copies the colour (width x height floats, row 0 the top).
  double draw(uint32_t vertexCount, float clearValue);
  void readTarget(float* out) const;
  // The last dispatch's (or draw's) time on the device (timestamp queries around it), or -1 when the
  // queue has no timestamps.
  double lastGpuSeconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hairref::gpu
