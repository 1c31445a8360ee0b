#pragma once
// A small Vulkan compute runner for checking HLSL compute shaders (compiled to SPIR-V by
// glslangValidator) against the CPU passes: it reflects the SPIR-V's resources by name
// (OpName of each bound variable, or of its block type), binds host buffers to them,
// dispatches, and reads storage buffers back. Resources supported: storage buffers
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
  friend class ComputeRunner;
};

class ComputeRunner {
 public:
  // On the first device, or on a shared one.
  explicit ComputeRunner(const SpirvModule& module, const std::string& entry);
  ComputeRunner(std::shared_ptr<Device> device, const SpirvModule& module, const std::string& entry);
  ~ComputeRunner();
  ComputeRunner(const ComputeRunner&) = delete;
  ComputeRunner& operator=(const ComputeRunner&) = delete;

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
  // The last dispatch's time on the device (timestamp queries around it), or -1 when the
  // queue has no timestamps.
  double lastGpuSeconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hairref::gpu
