#include "gpu/vk_compute.h"

#include <vulkan/vulkan.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <algorithm>
#include <cctype>
#include <set>

#include "core/error.h"

namespace hairref::gpu {

namespace {

void check(VkResult r, const char* what) {
  if (r != VK_SUCCESS) throw Error(cat("Vulkan: ", what, " failed (VkResult ", int(r), ")"));
}

// SPIR-V opcodes and enums used here (SPIR-V 1.x specification).
enum : uint32_t {
  kOpName = 5, kOpDecorate = 71, kOpMemberDecorate = 72, kOpTypeImage = 25, kOpTypeSampler = 26, kOpTypeStruct = 30,
  kOpTypePointer = 32, kOpVariable = 59,
  kDecBlock = 2, kDecBufferBlock = 3, kDecBuiltIn = 11, kDecInvariant = 18, kDecBinding = 33, kDecSet = 34, kDecOffset = 35,
  kDecNoContraction = 42, kBuiltInPosition = 0,
  kStorageBuffer = 12,
};
bool isFloatArithmetic(uint32_t op) {
  switch (op) {
    case 127: case 129: case 131: case 133: case 136: case 140: case 141:  // FNegate FAdd FSub FMul FDiv FRem FMod
    case 142: case 143: case 144: case 145: case 146: case 148:            // products and Dot
      return true;
    default: return false;
  }
}

std::string literalString(const std::vector<uint32_t>& w, size_t at, size_t end) {
  std::string s;
  for (size_t i = at; i < end; ++i)
    for (int b = 0; b < 4; ++b) {
      const char c = char((w[i] >> (8 * b)) & 0xFF);
      if (c == 0) return s;
      s.push_back(c);
    }
  return s;
}

}  // namespace

SpirvModule loadSpirv(const std::string& path, bool noContraction) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, "", "cannot open the SPIR-V file");
  std::vector<char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.size() < 20 || bytes.size() % 4) fail(path, "", "not a SPIR-V module (size)");
  SpirvModule m;
  m.words.resize(bytes.size() / 4);
  std::memcpy(m.words.data(), bytes.data(), bytes.size());
  if (m.words[0] != 0x07230203u) fail(path, "word 0", "not a SPIR-V module (magic)");
  const auto& w = m.words;
  std::map<uint32_t, std::string> names;
  std::map<uint32_t, std::map<uint32_t, uint32_t>> decor;        // id -> decoration -> value
  std::map<uint32_t, std::map<uint32_t, uint32_t>> memberOffset;  // struct -> member -> offset
  std::map<uint32_t, std::vector<uint32_t>> types;                // id -> instruction words
  std::vector<std::pair<uint32_t, uint32_t>> variables;           // (pointer type, id)
  std::vector<uint32_t> arithmetic;
  std::vector<std::pair<uint32_t, uint32_t>> positionMembers;  // (struct, member) decorated BuiltIn Position
  size_t firstType = 0;
  for (size_t i = 5; i < w.size();) {
    const uint32_t n = w[i] >> 16, op = w[i] & 0xFFFF;
    if (n == 0 || i + n > w.size()) fail(path, cat("word ", i), "malformed instruction");
    if (op == kOpName) names[w[i + 1]] = literalString(w, i + 2, i + n);
    if (op == kOpDecorate && n >= 3) decor[w[i + 1]][w[i + 2]] = n >= 4 ? w[i + 3] : 1;
    if (op == kOpMemberDecorate && n >= 5 && w[i + 3] == kDecOffset) memberOffset[w[i + 1]][w[i + 2]] = w[i + 4];
    if (op == kOpMemberDecorate && n >= 5 && w[i + 3] == kDecBuiltIn && w[i + 4] == kBuiltInPosition)
      positionMembers.push_back({w[i + 1], w[i + 2]});
    if ((op >= 19 && op <= 39) && firstType == 0) firstType = i;
    if (op == kOpTypeImage || op == kOpTypeSampler || op == kOpTypeStruct || op == kOpTypePointer)
      types[w[i + 1]] = std::vector<uint32_t>(w.begin() + long(i), w.begin() + long(i + n));
    if (op == kOpVariable) variables.push_back({w[i + 1], w[i + 2]});
    if (isFloatArithmetic(op)) arithmetic.push_back(w[i + 2]);
    i += n;
  }
  for (auto [ptrType, id] : variables) {
    if (!decor[id].count(kDecBinding)) continue;
    const auto& ptr = types[ptrType];
    if (ptr.size() < 4) continue;
    const uint32_t storage = ptr[2], pointee = ptr[3];
    const auto& t = types[pointee];
    if (t.empty()) continue;
    ShaderResource r;
    r.name = !names[id].empty() ? names[id] : names[pointee];
    r.binding = decor[id][kDecBinding];
    r.set = decor[id].count(kDecSet) ? decor[id][kDecSet] : 0;
    const uint32_t op = t[0] & 0xFFFF;
    if (op == kOpTypeStruct) {
      const bool bufferBlock = decor[pointee].count(kDecBufferBlock) > 0;
      r.kind = (storage == kStorageBuffer || bufferBlock) ? ResourceKind::kStorageBuffer : ResourceKind::kUniformBuffer;
      if (r.kind == ResourceKind::kUniformBuffer)
        for (auto& [member, off] : memberOffset[pointee]) {
          if (r.memberOffsets.size() <= member) r.memberOffsets.resize(member + 1);
          r.memberOffsets[member] = off;
        }
    } else if (op == kOpTypeImage) {
      const uint32_t dim = t[3];
      if (dim == 5) r.kind = ResourceKind::kUniformTexelBuffer;
      else if (dim == 2) r.kind = ResourceKind::kSampledImage3D;
      else fail(path, r.name, cat("image dimension ", dim, " is not supported by the runner"));
    } else if (op == kOpTypeSampler) {
      r.kind = ResourceKind::kSampler;
    } else {
      continue;
    }
    m.resources.push_back(r);
  }
  // The vertex position is Invariant: the pipelines that draw the same mesh (a depth
  // pre-pass, then passes at depth Equal) compute the same bits for it (Vulkan guarantees
  // that only for Invariant outputs; HLSL has no way to say it).
  if (firstType > 0) {
    std::vector<uint32_t> add;
    for (auto& [id, d] : decor)
      if (d.count(kDecBuiltIn) && d.at(kDecBuiltIn) == kBuiltInPosition && !d.count(kDecInvariant)) {
        add.insert(add.end(), {(3u << 16) | kOpDecorate, id, kDecInvariant});
        ++m.invariantAdded;
      }
    for (auto& [st, member] : positionMembers) {
      add.insert(add.end(), {(4u << 16) | kOpMemberDecorate, st, member, kDecInvariant});
      ++m.invariantAdded;
    }
    m.words.insert(m.words.begin() + long(firstType), add.begin(), add.end());
    firstType += add.size();
  }
  if (noContraction && firstType > 0) {
    std::set<uint32_t> already;
    for (auto& [id, d] : decor)
      if (d.count(kDecNoContraction)) already.insert(id);
    std::vector<uint32_t> add;
    for (uint32_t id : arithmetic)
      if (!already.count(id)) {
        add.insert(add.end(), {(3u << 16) | kOpDecorate, id, kDecNoContraction});
        ++m.noContractionAdded;
      }
    m.words.insert(m.words.begin() + long(firstType), add.begin(), add.end());
  }
  return m;
}

struct Device::Impl {
  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  uint32_t family = 0;
  VkCommandPool cmdPool = VK_NULL_HANDLE;
  float timestampPeriod = 0;  // ns per tick; 0 when the queue has no timestamps
  bool graphics = false;      // the queue also draws
  DeviceInfo info;

  ~Impl() {
    if (device) {
      vkDeviceWaitIdle(device);
      if (cmdPool) vkDestroyCommandPool(device, cmdPool, nullptr);
      vkDestroyDevice(device, nullptr);
    }
    if (instance) vkDestroyInstance(instance, nullptr);
  }
};

namespace {
DeviceInfo describe(VkPhysicalDevice d, int index) {
  VkPhysicalDeviceProperties p;
  vkGetPhysicalDeviceProperties(d, &p);
  DeviceInfo i;
  i.index = index;
  i.name = p.deviceName;
  i.vendorId = p.vendorID;
  i.deviceId = p.deviceID;
  i.sampleCounts = p.limits.framebufferColorSampleCounts & p.limits.framebufferDepthSampleCounts;
  i.api = cat(VK_API_VERSION_MAJOR(p.apiVersion), ".", VK_API_VERSION_MINOR(p.apiVersion), ".", VK_API_VERSION_PATCH(p.apiVersion));
  i.driver = cat("driver version 0x", std::hex, p.driverVersion);
  if (p.apiVersion >= VK_API_VERSION_1_2) {
    VkPhysicalDeviceDriverProperties dp{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
    VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    p2.pNext = &dp;
    vkGetPhysicalDeviceProperties2(d, &p2);
    i.driver = cat(dp.driverName, " ", dp.driverInfo);
  }
  return i;
}

VkInstance createInstance() {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "hairref";
  app.apiVersion = VK_API_VERSION_1_2;
  VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ici.pApplicationInfo = &app;
  VkInstance instance = VK_NULL_HANDLE;
  check(vkCreateInstance(&ici, nullptr, &instance),
        "vkCreateInstance (no Vulkan driver: install mesa-vulkan-drivers for lavapipe, or point VK_DRIVER_FILES at one)");
  return instance;
}

std::vector<VkPhysicalDevice> physicalDevices(VkInstance instance) {
  uint32_t n = 0;
  vkEnumeratePhysicalDevices(instance, &n, nullptr);
  std::vector<VkPhysicalDevice> devs(n);
  vkEnumeratePhysicalDevices(instance, &n, devs.data());
  return devs;
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

std::vector<DeviceInfo> listDevices() {
  VkInstance instance = createInstance();
  std::vector<DeviceInfo> out;
  const auto devs = physicalDevices(instance);
  for (size_t i = 0; i < devs.size(); ++i) out.push_back(describe(devs[i], int(i)));
  vkDestroyInstance(instance, nullptr);
  return out;
}

std::shared_ptr<Device> Device::open(const std::string& selector) {
  auto d = std::shared_ptr<Device>(new Device);
  d->impl_ = std::make_unique<Impl>();
  Impl& I = *d->impl_;
  I.instance = createInstance();
  const auto devs = physicalDevices(I.instance);
  if (devs.empty()) throw Error("Vulkan: no physical device (install mesa-vulkan-drivers for lavapipe, or set VK_DRIVER_FILES)");
  std::vector<DeviceInfo> infos;
  for (size_t i = 0; i < devs.size(); ++i) infos.push_back(describe(devs[i], int(i)));
  const std::string sel = lower(selector);
  int pick = -1;
  if (sel.empty()) pick = 0;
  else if (std::all_of(sel.begin(), sel.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
    pick = std::stoi(sel) < int(devs.size()) ? std::stoi(sel) : -1;
  else
    for (const DeviceInfo& i : infos) {
      const std::string name = lower(i.name);
      const bool cpu = name.find("llvmpipe") != std::string::npos || name.find("lavapipe") != std::string::npos;
      if ((sel == "lavapipe" || sel == "llvmpipe") ? cpu : sel == "nvidia" ? i.vendorId == 0x10DE : name.find(sel) != std::string::npos) {
        pick = i.index;
        break;
      }
    }
  if (pick < 0) {
    std::string have;
    for (const DeviceInfo& i : infos) have += cat(have.empty() ? "" : ", ", i.index, ": ", i.name);
    throw Error(cat("Vulkan: no device matches '", selector, "' (devices here: ", have, "; use lavapipe, nvidia or an index)"));
  }
  I.physical = devs[size_t(pick)];
  I.info = infos[size_t(pick)];
  uint32_t qn = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(I.physical, &qn, nullptr);
  std::vector<VkQueueFamilyProperties> qs(qn);
  vkGetPhysicalDeviceQueueFamilyProperties(I.physical, &qn, qs.data());
  // A family with graphics and compute (the shadow pass draws), else compute alone.
  I.family = UINT32_MAX;
  for (uint32_t i = 0; i < qn && I.family == UINT32_MAX; ++i)
    if ((qs[i].queueFlags & VK_QUEUE_COMPUTE_BIT) && (qs[i].queueFlags & VK_QUEUE_GRAPHICS_BIT)) I.family = i;
  for (uint32_t i = 0; i < qn && I.family == UINT32_MAX; ++i)
    if (qs[i].queueFlags & VK_QUEUE_COMPUTE_BIT) I.family = i;
  if (I.family == UINT32_MAX) throw Error(cat("Vulkan: ", I.info.name, " has no compute queue"));
  I.graphics = (qs[I.family].queueFlags & VK_QUEUE_GRAPHICS_BIT) != 0;
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(I.physical, &props);
  if (qs[I.family].timestampValidBits > 0) I.timestampPeriod = props.limits.timestampPeriod;
  const float prio = 1.0f;
  VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qci.queueFamilyIndex = I.family;
  qci.queueCount = 1;
  qci.pQueuePriorities = &prio;
  VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  dci.queueCreateInfoCount = 1;
  dci.pQueueCreateInfos = &qci;
  check(vkCreateDevice(I.physical, &dci, nullptr, &I.device), "vkCreateDevice");
  vkGetDeviceQueue(I.device, I.family, 0, &I.queue);
  VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  cpci.queueFamilyIndex = I.family;
  check(vkCreateCommandPool(I.device, &cpci, nullptr, &I.cmdPool), "vkCreateCommandPool");
  return d;
}

Device::~Device() = default;
const DeviceInfo& Device::info() const { return impl_->info; }

struct ShaderRunner::Impl {
  std::shared_ptr<Device> owner;
  Device::Impl* dev = nullptr;
  VkDevice device = VK_NULL_HANDLE;
  VkShaderModule shader = VK_NULL_HANDLE;
  VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
  VkPipelineLayout pipelineLayout = VK_NULL_HANDLE;
  VkPipeline pipeline = VK_NULL_HANDLE;
  VkDescriptorPool pool = VK_NULL_HANDLE;
  VkDescriptorSet set = VK_NULL_HANDLE;
  VkSampler sampler = VK_NULL_HANDLE;
  VkQueryPool queries = VK_NULL_HANDLE;
  double lastGpuSeconds = -1;
  // Graphics mode: the pipelines' modules, the render pass, its images (colours, depth,
  // then the resolves when multisampled) and one read-back buffer per colour.
  struct Image {
    VkImage image = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
  };
  std::vector<VkShaderModule> modules;
  std::vector<VkPipeline> drawPipelines;
  VkRenderPass renderPass = VK_NULL_HANDLE;
  VkFramebuffer framebuffer = VK_NULL_HANDLE;
  std::vector<Image> images;
  std::vector<TargetFormat> colorFormats;
  int width = 0, height = 0, samples = 1;
  struct Bound;
  std::vector<std::unique_ptr<Bound>> readbacks;
  // The image colour attachment k is read back from.
  VkImage readable(size_t k) const { return images[samples > 1 ? colorFormats.size() + 1 + k : k].image; }
  void createLayout(VkShaderStageFlags stages);
  // Submits, waits, reads the two timestamps into lastGpuSeconds; returns the wall seconds.
  double submitTimed(VkCommandBuffer cb) {
    const double wall = submit(cb);
    lastGpuSeconds = -1;
    if (queries) {
      uint64_t ticks[2];
      if (vkGetQueryPoolResults(device, queries, 0, 2, sizeof ticks, ticks, sizeof(uint64_t),
                                VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT) == VK_SUCCESS)
        lastGpuSeconds = double(ticks[1] - ticks[0]) * double(dev->timestampPeriod) * 1e-9;
    }
    return wall;
  }
  std::vector<ShaderResource> resources;
  struct Bound {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    size_t bytes = 0;
    VkBufferView view = VK_NULL_HANDLE;
    VkImage image = VK_NULL_HANDLE;
    VkImageView imageView = VK_NULL_HANDLE;
    VkDeviceMemory imageMemory = VK_NULL_HANDLE;
    int extent[3] = {0, 0, 0};
  };
  std::map<std::string, Bound> bound;

  // Also runs when the runner's constructor throws part way (impl_ is already built).
  ~Impl() {
    if (!device) return;
    vkDeviceWaitIdle(device);
    for (auto& [n, b] : bound) {
      if (b.view) vkDestroyBufferView(device, b.view, nullptr);
      if (b.buffer) vkDestroyBuffer(device, b.buffer, nullptr);
      if (b.memory) vkFreeMemory(device, b.memory, nullptr);
      if (b.imageView) vkDestroyImageView(device, b.imageView, nullptr);
      if (b.image) vkDestroyImage(device, b.image, nullptr);
      if (b.imageMemory) vkFreeMemory(device, b.imageMemory, nullptr);
    }
    for (auto& r : readbacks) {
      vkDestroyBuffer(device, r->buffer, nullptr);
      vkFreeMemory(device, r->memory, nullptr);
    }
    if (framebuffer) vkDestroyFramebuffer(device, framebuffer, nullptr);
    for (Image& i : images) {
      if (i.view) vkDestroyImageView(device, i.view, nullptr);
      if (i.image) vkDestroyImage(device, i.image, nullptr);
      if (i.memory) vkFreeMemory(device, i.memory, nullptr);
    }
    if (renderPass) vkDestroyRenderPass(device, renderPass, nullptr);
    for (VkPipeline p : drawPipelines) vkDestroyPipeline(device, p, nullptr);
    for (VkShaderModule m : modules) vkDestroyShaderModule(device, m, nullptr);
    if (queries) vkDestroyQueryPool(device, queries, nullptr);
    if (sampler) vkDestroySampler(device, sampler, nullptr);
    if (pool) vkDestroyDescriptorPool(device, pool, nullptr);
    if (pipeline) vkDestroyPipeline(device, pipeline, nullptr);
    if (pipelineLayout) vkDestroyPipelineLayout(device, pipelineLayout, nullptr);
    if (setLayout) vkDestroyDescriptorSetLayout(device, setLayout, nullptr);
    if (shader) vkDestroyShaderModule(device, shader, nullptr);
  }

  // One descriptor of the set: exactly one of the three infos is given.
  void writeDescriptor(uint32_t binding, VkDescriptorType type, const VkDescriptorBufferInfo* buffer,
                       const VkDescriptorImageInfo* image, const VkBufferView* texel) {
    VkWriteDescriptorSet wd{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    wd.dstSet = set;
    wd.dstBinding = binding;
    wd.descriptorCount = 1;
    wd.descriptorType = type;
    wd.pBufferInfo = buffer;
    wd.pImageInfo = image;
    wd.pTexelBufferView = texel;
    vkUpdateDescriptorSets(device, 1, &wd, 0, nullptr);
  }

  const ShaderResource& find(const std::string& name) const {
    for (auto& r : resources)
      if (r.name == name) return r;
    throw Error(cat("Vulkan runner: the shader has no resource named '", name, "'"));
  }
  uint32_t memoryType(uint32_t bits, VkMemoryPropertyFlags want) const {
    VkPhysicalDeviceMemoryProperties mp;
    vkGetPhysicalDeviceMemoryProperties(dev->physical, &mp);
    for (uint32_t i = 0; i < mp.memoryTypeCount; ++i)
      if ((bits & (1u << i)) && (mp.memoryTypes[i].propertyFlags & want) == want) return i;
    throw Error("Vulkan runner: no suitable memory type");
  }
  void makeBuffer(Bound& b, size_t bytes, VkBufferUsageFlags usage) {
    if (b.buffer && b.bytes == bytes) return;
    if (b.buffer) { vkDestroyBuffer(device, b.buffer, nullptr); vkFreeMemory(device, b.memory, nullptr); }
    VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bi.size = bytes;
    bi.usage = usage;
    check(vkCreateBuffer(device, &bi, nullptr, &b.buffer), "vkCreateBuffer");
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(device, b.buffer, &req);
    VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    ai.allocationSize = req.size;
    ai.memoryTypeIndex = memoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
    check(vkAllocateMemory(device, &ai, nullptr, &b.memory), "vkAllocateMemory");
    check(vkBindBufferMemory(device, b.buffer, b.memory, 0), "vkBindBufferMemory");
    b.bytes = bytes;
  }
  // A device-local image with its memory and a view of the whole of it; each handle is
  // stored as soon as it exists, so the owner frees what a failed step left.
  void makeImage(const VkImageCreateInfo& ii, VkImageViewType viewType, VkImageAspectFlags aspect, VkImage* image,
                 VkDeviceMemory* memory, VkImageView* view) {
    check(vkCreateImage(device, &ii, nullptr, image), "vkCreateImage");
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(device, *image, &req);
    VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    ai.allocationSize = req.size;
    ai.memoryTypeIndex = memoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    check(vkAllocateMemory(device, &ai, nullptr, memory), "vkAllocateMemory (image)");
    check(vkBindImageMemory(device, *image, *memory, 0), "vkBindImageMemory");
    VkImageViewCreateInfo vi{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    vi.image = *image;
    vi.viewType = viewType;
    vi.format = ii.format;
    vi.subresourceRange = {aspect, 0, 1, 0, 1};
    check(vkCreateImageView(device, &vi, nullptr, view), "vkCreateImageView");
  }
  void upload(Bound& b, const void* data, size_t bytes) {
    void* p = nullptr;
    check(vkMapMemory(device, b.memory, 0, bytes, 0, &p), "vkMapMemory");
    std::memcpy(p, data, bytes);
    vkUnmapMemory(device, b.memory);
  }
  VkCommandBuffer begin() {
    VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    ai.commandPool = dev->cmdPool;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    VkCommandBuffer cb;
    check(vkAllocateCommandBuffers(device, &ai, &cb), "vkAllocateCommandBuffers");
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(cb, &bi), "vkBeginCommandBuffer");
    return cb;
  }
  double submit(VkCommandBuffer cb) {
    check(vkEndCommandBuffer(cb), "vkEndCommandBuffer");
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VkFence fence;
    check(vkCreateFence(device, &fi, nullptr, &fence), "vkCreateFence");
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cb;
    const auto t0 = std::chrono::steady_clock::now();
    check(vkQueueSubmit(dev->queue, 1, &si, fence), "vkQueueSubmit");
    check(vkWaitForFences(device, 1, &fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    vkDestroyFence(device, fence, nullptr);
    vkFreeCommandBuffers(device, dev->cmdPool, 1, &cb);
    return s;
  }
};

ShaderRunner::ShaderRunner(const SpirvModule& module, const std::string& entry)
    : ShaderRunner(Device::open(), module, entry) {}

namespace {
VkShaderModule shaderModule(VkDevice device, const SpirvModule& m) {
  VkShaderModuleCreateInfo smi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  smi.codeSize = m.words.size() * 4;
  smi.pCode = m.words.data();
  VkShaderModule s = VK_NULL_HANDLE;
  check(vkCreateShaderModule(device, &smi, nullptr, &s), "vkCreateShaderModule");
  return s;
}
}  // namespace

// The descriptor set of the resources (set 0), its layout and pool, the timestamp queries
// and the sampler, shared by both modes.
void ShaderRunner::Impl::createLayout(VkShaderStageFlags stages) {
  std::vector<VkDescriptorSetLayoutBinding> bindings;
  std::map<VkDescriptorType, uint32_t> counts;
  for (auto& r : resources) {
    if (r.set != 0) throw Error(cat("Vulkan runner: resource '", r.name, "' is in descriptor set ", r.set, "; only set 0 is supported"));
    VkDescriptorSetLayoutBinding b{};
    b.binding = r.binding;
    b.descriptorCount = 1;
    b.stageFlags = stages;
    switch (r.kind) {
      case ResourceKind::kStorageBuffer: b.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER; break;
      case ResourceKind::kUniformBuffer: b.descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER; break;
      case ResourceKind::kUniformTexelBuffer: b.descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER; break;
      case ResourceKind::kSampledImage3D: b.descriptorType = VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE; break;
      case ResourceKind::kSampler: b.descriptorType = VK_DESCRIPTOR_TYPE_SAMPLER; break;
    }
    ++counts[b.descriptorType];
    bindings.push_back(b);
  }
  VkDescriptorSetLayoutCreateInfo lci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  lci.bindingCount = uint32_t(bindings.size());
  lci.pBindings = bindings.data();
  check(vkCreateDescriptorSetLayout(device, &lci, nullptr, &setLayout), "vkCreateDescriptorSetLayout");
  VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pli.setLayoutCount = 1;
  pli.pSetLayouts = &setLayout;
  check(vkCreatePipelineLayout(device, &pli, nullptr, &pipelineLayout), "vkCreatePipelineLayout");
  std::vector<VkDescriptorPoolSize> sizes;
  for (auto& [t, c] : counts) sizes.push_back({t, c});
  VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpi.maxSets = 1;
  dpi.poolSizeCount = uint32_t(sizes.size());
  dpi.pPoolSizes = sizes.data();
  check(vkCreateDescriptorPool(device, &dpi, nullptr, &pool), "vkCreateDescriptorPool");
  VkDescriptorSetAllocateInfo dsa{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  dsa.descriptorPool = pool;
  dsa.descriptorSetCount = 1;
  dsa.pSetLayouts = &setLayout;
  check(vkAllocateDescriptorSets(device, &dsa, &set), "vkAllocateDescriptorSets");
  if (dev->timestampPeriod > 0) {
    VkQueryPoolCreateInfo qpi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qpi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qpi.queryCount = 2;
    check(vkCreateQueryPool(device, &qpi, nullptr, &queries), "vkCreateQueryPool");
  }
  VkSamplerCreateInfo sci{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  sci.magFilter = sci.minFilter = VK_FILTER_LINEAR;
  sci.mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST;
  sci.addressModeU = sci.addressModeV = sci.addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
  sci.maxLod = 0.0f;
  check(vkCreateSampler(device, &sci, nullptr, &sampler), "vkCreateSampler");
  for (auto& r : resources)
    if (r.kind == ResourceKind::kSampler) {
      VkDescriptorImageInfo ii{sampler, VK_NULL_HANDLE, VK_IMAGE_LAYOUT_UNDEFINED};
      writeDescriptor(r.binding, VK_DESCRIPTOR_TYPE_SAMPLER, nullptr, &ii, nullptr);
      bound[r.name];
    }
}

ShaderRunner::ShaderRunner(std::shared_ptr<Device> device, const SpirvModule& module, const std::string& entry)
    : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.owner = std::move(device);
  I.dev = I.owner->impl_.get();
  I.device = I.dev->device;
  I.resources = module.resources;
  I.shader = shaderModule(I.device, module);
  I.createLayout(VK_SHADER_STAGE_COMPUTE_BIT);
  VkComputePipelineCreateInfo cpi{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  cpi.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  cpi.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  cpi.stage.module = I.shader;
  cpi.stage.pName = entry.c_str();
  cpi.layout = I.pipelineLayout;
  check(vkCreateComputePipelines(I.device, VK_NULL_HANDLE, 1, &cpi, nullptr, &I.pipeline), "vkCreateComputePipelines");
}

ShaderRunner::ShaderRunner(std::shared_ptr<Device> device, const std::vector<DrawPipeline>& pipelines, const TargetDesc& target)
    : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.owner = std::move(device);
  I.dev = I.owner->impl_.get();
  I.device = I.dev->device;
  if (pipelines.empty()) throw Error("Vulkan runner: a graphics runner needs a pipeline");
  if (target.colors.empty()) throw Error("Vulkan runner: a render target needs a colour attachment");
  if (!I.dev->graphics)
    throw Error(cat("Vulkan: ", I.dev->info.name, " has no queue that draws (", pipelines[0].vsEntry, " needs one)"));
  const int S = target.samples;
  if (S != 1 && S != 2 && S != 4 && S != 8 && S != 16) throw Error(cat("Vulkan runner: ", S, " samples (1, 2, 4, 8 or 16)"));
  if (!(I.dev->info.sampleCounts & uint32_t(S))) throw Error(cat("Vulkan: ", I.dev->info.name, " cannot draw with ", S, " samples"));
  // The resources of every module, one binding per name.
  for (const DrawPipeline& p : pipelines)
    for (const SpirvModule* m : {p.vs, p.ps})
      for (const ShaderResource& r : m->resources) {
        bool known = false;
        for (const ShaderResource& k : I.resources) {
          if (k.name == r.name && (k.binding != r.binding || k.kind != r.kind))
            throw Error(cat("Vulkan runner: '", r.name, "' has binding ", k.binding, " in one module and ", r.binding, " in another"));
          if (k.name != r.name && k.binding == r.binding)
            throw Error(cat("Vulkan runner: '", r.name, "' and '", k.name, "' share binding ", r.binding, " (give them distinct registers)"));
          known = known || k.name == r.name;
        }
        if (!known) I.resources.push_back(r);
      }
  I.width = target.width;
  I.height = target.height;
  I.samples = S;
  I.colorFormats = target.colors;
  I.createLayout(VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT);
  const VkSampleCountFlagBits samples = VkSampleCountFlagBits(S);
  auto format = [](TargetFormat f) { return f == TargetFormat::kR32F ? VK_FORMAT_R32_SFLOAT : VK_FORMAT_R8G8B8A8_UNORM; };
  auto image = [&](VkFormat f, VkSampleCountFlagBits n, VkImageUsageFlags usage, VkImageAspectFlags aspect) {
    VkImageCreateInfo ii{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    ii.imageType = VK_IMAGE_TYPE_2D;
    ii.format = f;
    ii.extent = {uint32_t(I.width), uint32_t(I.height), 1};
    ii.mipLevels = ii.arrayLayers = 1;
    ii.samples = n;
    ii.tiling = VK_IMAGE_TILING_OPTIMAL;
    ii.usage = usage;
    I.images.emplace_back();  // destroyed with the runner from here on
    Impl::Image& im = I.images.back();
    I.makeImage(ii, VK_IMAGE_VIEW_TYPE_2D, aspect, &im.image, &im.memory, &im.view);
  };
  const size_t C = target.colors.size();
  const VkImageUsageFlags readUsage = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  for (TargetFormat f : target.colors) image(format(f), samples, readUsage, VK_IMAGE_ASPECT_COLOR_BIT);
  image(VK_FORMAT_D32_SFLOAT, samples, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, VK_IMAGE_ASPECT_DEPTH_BIT);
  if (S > 1)
    for (TargetFormat f : target.colors)
      image(format(f), VK_SAMPLE_COUNT_1_BIT, readUsage | VK_IMAGE_USAGE_TRANSFER_DST_BIT, VK_IMAGE_ASPECT_COLOR_BIT);
  // Attachments in the images' order; the read ones end in TRANSFER_SRC for the copy.
  std::vector<VkAttachmentDescription> at;
  std::vector<VkAttachmentReference> colorRefs, resolveRefs;
  auto attachment = [&](VkFormat f, VkSampleCountFlagBits n, VkAttachmentLoadOp load, VkAttachmentStoreOp store, VkImageLayout final) {
    VkAttachmentDescription d{};
    d.format = f;
    d.samples = n;
    d.loadOp = load;
    d.storeOp = store;
    d.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    d.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    d.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    d.finalLayout = final;
    at.push_back(d);
  };
  for (size_t k = 0; k < C; ++k) {
    // Stored even when resolved: lavapipe (Mesa 22.3) resolves from the stored samples.
    attachment(format(target.colors[k]), samples, VK_ATTACHMENT_LOAD_OP_CLEAR, VK_ATTACHMENT_STORE_OP_STORE,
               S > 1 ? VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL : VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
    colorRefs.push_back({uint32_t(k), VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL});
  }
  attachment(VK_FORMAT_D32_SFLOAT, samples, VK_ATTACHMENT_LOAD_OP_CLEAR, VK_ATTACHMENT_STORE_OP_DONT_CARE,
             VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL);
  const VkAttachmentReference depthRef{uint32_t(C), VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
  if (S > 1)
    for (size_t k = 0; k < C; ++k) {
      attachment(format(target.colors[k]), VK_SAMPLE_COUNT_1_BIT, VK_ATTACHMENT_LOAD_OP_DONT_CARE, VK_ATTACHMENT_STORE_OP_STORE,
                 VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
      resolveRefs.push_back({uint32_t(C + 1 + k), VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL});
    }
  VkSubpassDescription sp{};
  sp.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  sp.colorAttachmentCount = uint32_t(C);
  sp.pColorAttachments = colorRefs.data();
  sp.pResolveAttachments = S > 1 ? resolveRefs.data() : nullptr;
  sp.pDepthStencilAttachment = &depthRef;
  // The colour writes and resolves (and the layout change to TRANSFER_SRC) before the read-back copy.
  VkSubpassDependency dep{};
  dep.srcSubpass = 0;
  dep.dstSubpass = VK_SUBPASS_EXTERNAL;
  dep.srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  dep.dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
  dep.srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
  dep.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
  VkRenderPassCreateInfo rpi{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
  rpi.attachmentCount = uint32_t(at.size());
  rpi.pAttachments = at.data();
  rpi.subpassCount = 1;
  rpi.pSubpasses = &sp;
  rpi.dependencyCount = 1;
  rpi.pDependencies = &dep;
  check(vkCreateRenderPass(I.device, &rpi, nullptr, &I.renderPass), "vkCreateRenderPass");
  std::vector<VkImageView> views;
  for (const Impl::Image& im : I.images) views.push_back(im.view);
  VkFramebufferCreateInfo fbi{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
  fbi.renderPass = I.renderPass;
  fbi.attachmentCount = uint32_t(views.size());
  fbi.pAttachments = views.data();
  fbi.width = uint32_t(I.width);
  fbi.height = uint32_t(I.height);
  fbi.layers = 1;
  check(vkCreateFramebuffer(I.device, &fbi, nullptr, &I.framebuffer), "vkCreateFramebuffer");
  // The fixed state every pipeline shares.
  VkPipelineVertexInputStateCreateInfo vin{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  VkPipelineInputAssemblyStateCreateInfo ia{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  ia.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  // D3D's viewport: clip y up maps to the top row (a negative height, Vulkan 1.1).
  VkViewport viewport{0.0f, float(I.height), float(I.width), -float(I.height), 0.0f, 1.0f};
  VkRect2D scissor{{0, 0}, {uint32_t(I.width), uint32_t(I.height)}};
  VkPipelineViewportStateCreateInfo vp{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  vp.viewportCount = vp.scissorCount = 1;
  vp.pViewports = &viewport;
  vp.pScissors = &scissor;
  VkPipelineRasterizationStateCreateInfo rs{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  rs.polygonMode = VK_POLYGON_MODE_FILL;
  rs.cullMode = VK_CULL_MODE_NONE;
  rs.lineWidth = 1.0f;
  VkPipelineMultisampleStateCreateInfo ms{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  ms.rasterizationSamples = samples;  // shading once per pixel (no sample shading), as D3D11 without SV_SampleIndex
  for (const DrawPipeline& p : pipelines) {
    const VkShaderModule vsModule = shaderModule(I.device, *p.vs);
    I.modules.push_back(vsModule);
    const VkShaderModule psModule = shaderModule(I.device, *p.ps);
    I.modules.push_back(psModule);
    VkPipelineShaderStageCreateInfo stages[2]{};
    stages[0].sType = stages[1].sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
    stages[0].module = vsModule;
    stages[0].pName = p.vsEntry.c_str();
    stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
    stages[1].module = psModule;
    stages[1].pName = p.psEntry.c_str();
    VkPipelineDepthStencilStateCreateInfo ds{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
    ds.depthTestEnable = VK_TRUE;
    ds.depthWriteEnable = p.depthWrite ? VK_TRUE : VK_FALSE;
    ds.depthCompareOp = p.depthEqual ? VK_COMPARE_OP_EQUAL : VK_COMPARE_OP_LESS;
    std::vector<VkPipelineColorBlendAttachmentState> cba(C);
    for (size_t k = 0; k < C; ++k) {
      const VkColorComponentFlags all = target.colors[k] == TargetFormat::kR32F
                                            ? VK_COLOR_COMPONENT_R_BIT
                                            : VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
      cba[k].colorWriteMask = p.colorWrite ? all : 0;  // opaque writes, no blending
    }
    VkPipelineColorBlendStateCreateInfo cb{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
    cb.attachmentCount = uint32_t(C);
    cb.pAttachments = cba.data();
    VkGraphicsPipelineCreateInfo gpi{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
    gpi.stageCount = 2;
    gpi.pStages = stages;
    gpi.pVertexInputState = &vin;
    gpi.pInputAssemblyState = &ia;
    gpi.pViewportState = &vp;
    gpi.pRasterizationState = &rs;
    gpi.pMultisampleState = &ms;
    gpi.pDepthStencilState = &ds;
    gpi.pColorBlendState = &cb;
    gpi.layout = I.pipelineLayout;
    gpi.renderPass = I.renderPass;
    VkPipeline pipe = VK_NULL_HANDLE;
    check(vkCreateGraphicsPipelines(I.device, VK_NULL_HANDLE, 1, &gpi, nullptr, &pipe), "vkCreateGraphicsPipelines");
    I.drawPipelines.push_back(pipe);
  }
  for (size_t k = 0; k < C; ++k) {
    I.readbacks.push_back(std::make_unique<Impl::Bound>());
    I.makeBuffer(*I.readbacks.back(), size_t(I.width) * size_t(I.height) * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  }
}

double ShaderRunner::draw(const std::vector<DrawCall>& draws, const std::vector<std::array<float, 4>>& clearColors) {
  Impl& I = *impl_;
  if (!I.renderPass) throw Error("Vulkan runner: draw on a compute runner");
  if (clearColors.size() != I.colorFormats.size())
    throw Error(cat("Vulkan runner: ", clearColors.size(), " clear colours for ", I.colorFormats.size(), " attachments"));
  for (auto& r : I.resources)
    if (!I.bound.count(r.name)) throw Error(cat("Vulkan runner: resource '", r.name, "' has no data; set it before drawing"));
  for (const DrawCall& d : draws)
    if (d.pipeline < 0 || size_t(d.pipeline) >= I.drawPipelines.size()) throw Error(cat("Vulkan runner: no pipeline ", d.pipeline));
  VkCommandBuffer cb = I.begin();
  if (I.queries) vkCmdResetQueryPool(cb, I.queries, 0, 2);
  std::vector<VkClearValue> clear(I.images.size());
  for (size_t k = 0; k < clearColors.size(); ++k)
    for (int c = 0; c < 4; ++c) clear[k].color.float32[c] = clearColors[k][size_t(c)];
  clear[clearColors.size()].depthStencil = {1.0f, 0};
  VkRenderPassBeginInfo rbi{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
  rbi.renderPass = I.renderPass;
  rbi.framebuffer = I.framebuffer;
  rbi.renderArea = {{0, 0}, {uint32_t(I.width), uint32_t(I.height)}};
  rbi.clearValueCount = uint32_t(clear.size());
  rbi.pClearValues = clear.data();
  if (I.queries) vkCmdWriteTimestamp(cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, I.queries, 0);
  vkCmdBeginRenderPass(cb, &rbi, VK_SUBPASS_CONTENTS_INLINE);
  vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_GRAPHICS, I.pipelineLayout, 0, 1, &I.set, 0, nullptr);
  for (const DrawCall& d : draws) {
    if (d.vertexCount == 0) continue;
    vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_GRAPHICS, I.drawPipelines[size_t(d.pipeline)]);
    vkCmdDraw(cb, d.vertexCount, 1, d.firstVertex, 0);
  }
  vkCmdEndRenderPass(cb);
  if (I.queries) vkCmdWriteTimestamp(cb, VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT, I.queries, 1);
  for (size_t k = 0; k < I.colorFormats.size(); ++k) {
    VkBufferImageCopy copy{};
    copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    copy.imageExtent = {uint32_t(I.width), uint32_t(I.height), 1};
    vkCmdCopyImageToBuffer(cb, I.readable(k), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, I.readbacks[k]->buffer, 1, &copy);
  }
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
  return I.submitTimed(cb);
}

void ShaderRunner::readTarget(int index, void* out) const {
  const Impl& I = *impl_;
  if (I.readbacks.empty()) throw Error("Vulkan runner: readTarget on a compute runner");
  if (index < 0 || size_t(index) >= I.readbacks.size()) throw Error(cat("Vulkan runner: no colour attachment ", index));
  const Impl::Bound& b = *I.readbacks[size_t(index)];
  void* p = nullptr;
  check(vkMapMemory(I.device, b.memory, 0, b.bytes, 0, &p), "vkMapMemory");
  std::memcpy(out, p, b.bytes);
  vkUnmapMemory(I.device, b.memory);
}

ShaderRunner::~ShaderRunner() = default;

std::string ShaderRunner::deviceName() const { return impl_->dev->info.name; }

bool ShaderRunner::has(const std::string& name) const {
  for (auto& r : impl_->resources)
    if (r.name == name) return true;
  return false;
}

double ShaderRunner::lastGpuSeconds() const { return impl_->lastGpuSeconds; }

void ShaderRunner::setBuffer(const std::string& name, const void* data, size_t bytes) {
  Impl& I = *impl_;
  const ShaderResource& r = I.find(name);
  if (r.kind != ResourceKind::kStorageBuffer && r.kind != ResourceKind::kUniformBuffer)
    throw Error(cat("Vulkan runner: '", name, "' is not a buffer"));
  if (bytes == 0) throw Error(cat("Vulkan runner: '", name, "' set with no data (a buffer needs at least one element)"));
  Impl::Bound& b = I.bound[name];
  const bool storage = r.kind == ResourceKind::kStorageBuffer;
  I.makeBuffer(b, bytes, storage ? VK_BUFFER_USAGE_STORAGE_BUFFER_BIT : VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT);
  I.upload(b, data, bytes);
  VkDescriptorBufferInfo bi{b.buffer, 0, VK_WHOLE_SIZE};
  I.writeDescriptor(r.binding, storage ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER : VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, &bi, nullptr, nullptr);
}

void ShaderRunner::setUniformMembers(const std::string& name, const std::vector<std::vector<uint8_t>>& members) {
  const ShaderResource& r = impl_->find(name);
  if (members.size() != r.memberOffsets.size())
    throw Error(cat("Vulkan runner: cbuffer '", name, "' has ", r.memberOffsets.size(), " members, ", members.size(), " given"));
  size_t size = 0;
  for (size_t i = 0; i < members.size(); ++i) {
    size = std::max(size, size_t(r.memberOffsets[i]) + members[i].size());
    if (i + 1 < members.size() && r.memberOffsets[i] + members[i].size() > r.memberOffsets[i + 1])
      throw Error(cat("Vulkan runner: cbuffer '", name, "' member ", i, " (", members[i].size(), " bytes at ", r.memberOffsets[i],
                      ") runs into member ", i + 1, " at ", r.memberOffsets[i + 1]));
  }
  std::vector<uint8_t> bytes((size + 15) / 16 * 16, 0);
  for (size_t i = 0; i < members.size(); ++i) std::memcpy(bytes.data() + r.memberOffsets[i], members[i].data(), members[i].size());
  setBuffer(name, bytes.data(), bytes.size());
}

void ShaderRunner::setTexelBuffer(const std::string& name, const void* data, size_t bytes, int texelFloats) {
  Impl& I = *impl_;
  const ShaderResource& r = I.find(name);
  if (r.kind != ResourceKind::kUniformTexelBuffer) throw Error(cat("Vulkan runner: '", name, "' is not a texel buffer"));
  static const VkFormat kFloats[5] = {VK_FORMAT_R32_SINT, VK_FORMAT_R32_SFLOAT, VK_FORMAT_R32G32_SFLOAT, VK_FORMAT_R32G32B32_SFLOAT,
                                      VK_FORMAT_R32G32B32A32_SFLOAT};
  const VkFormat fmt = kFloats[texelFloats];
  Impl::Bound& b = I.bound[name];
  const bool fresh = !b.buffer || b.bytes != bytes;
  I.makeBuffer(b, bytes, VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT);
  I.upload(b, data, bytes);
  if (fresh) {
    if (b.view) vkDestroyBufferView(I.device, b.view, nullptr);
    VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
    vi.buffer = b.buffer;
    vi.format = fmt;
    vi.range = VK_WHOLE_SIZE;
    check(vkCreateBufferView(I.device, &vi, nullptr, &b.view), "vkCreateBufferView");
    I.writeDescriptor(r.binding, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, nullptr, nullptr, &b.view);
  }
}

void ShaderRunner::setImage3D(const std::string& name, int w, int h, int d, const float* rgba) {
  Impl& I = *impl_;
  const ShaderResource& r = I.find(name);
  if (r.kind != ResourceKind::kSampledImage3D) throw Error(cat("Vulkan runner: '", name, "' is not a 3D texture"));
  Impl::Bound& b = I.bound[name];
  const size_t bytes = size_t(w) * size_t(h) * size_t(d) * 16;
  if (b.image && (b.extent[0] != w || b.extent[1] != h || b.extent[2] != d)) {
    vkDeviceWaitIdle(I.device);
    vkDestroyImageView(I.device, b.imageView, nullptr);
    vkDestroyImage(I.device, b.image, nullptr);
    vkFreeMemory(I.device, b.imageMemory, nullptr);
    b.imageView = VK_NULL_HANDLE;
    b.image = VK_NULL_HANDLE;
    b.imageMemory = VK_NULL_HANDLE;
  }
  if (!b.image) {
    b.extent[0] = w;
    b.extent[1] = h;
    b.extent[2] = d;
    VkImageCreateInfo ii{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    ii.imageType = VK_IMAGE_TYPE_3D;
    ii.format = VK_FORMAT_R32G32B32A32_SFLOAT;
    ii.extent = {uint32_t(w), uint32_t(h), uint32_t(d)};
    ii.mipLevels = ii.arrayLayers = 1;
    ii.samples = VK_SAMPLE_COUNT_1_BIT;
    ii.tiling = VK_IMAGE_TILING_OPTIMAL;
    ii.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
    I.makeImage(ii, VK_IMAGE_VIEW_TYPE_3D, VK_IMAGE_ASPECT_COLOR_BIT, &b.image, &b.imageMemory, &b.imageView);
    VkDescriptorImageInfo di{VK_NULL_HANDLE, b.imageView, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    I.writeDescriptor(r.binding, VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE, nullptr, &di, nullptr);
  }
  I.makeBuffer(b, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
  I.upload(b, rgba, bytes);
  VkCommandBuffer cb = I.begin();
  VkImageMemoryBarrier toDst{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
  toDst.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  toDst.newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
  toDst.srcQueueFamilyIndex = toDst.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  toDst.image = b.image;
  toDst.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
  toDst.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0, nullptr, 1, &toDst);
  VkBufferImageCopy copy{};
  copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  copy.imageExtent = {uint32_t(w), uint32_t(h), uint32_t(d)};
  vkCmdCopyBufferToImage(cb, b.buffer, b.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &copy);
  VkImageMemoryBarrier toRead = toDst;
  toRead.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
  toRead.newLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
  toRead.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  toRead.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
  vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0, nullptr, 1, &toRead);
  I.submit(cb);
}

void ShaderRunner::read(const std::string& name, void* data, size_t bytes) const {
  const Impl& I = *impl_;
  auto it = I.bound.find(name);
  if (it == I.bound.end() || !it->second.buffer) throw Error(cat("Vulkan runner: '", name, "' was never set"));
  if (bytes > it->second.bytes) throw Error(cat("Vulkan runner: reading ", bytes, " bytes of '", name, "', which has ", it->second.bytes));
  void* p = nullptr;
  check(vkMapMemory(I.device, it->second.memory, 0, bytes, 0, &p), "vkMapMemory");
  std::memcpy(data, p, bytes);
  vkUnmapMemory(I.device, it->second.memory);
}

double ShaderRunner::dispatch(uint32_t gx, uint32_t gy, uint32_t gz) {
  Impl& I = *impl_;
  for (auto& r : I.resources)
    if (!I.bound.count(r.name)) throw Error(cat("Vulkan runner: resource '", r.name, "' has no data; set it before dispatching"));
  VkCommandBuffer cb = I.begin();
  vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, I.pipeline);
  vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, I.pipelineLayout, 0, 1, &I.set, 0, nullptr);
  if (I.queries) {
    vkCmdResetQueryPool(cb, I.queries, 0, 2);
    vkCmdWriteTimestamp(cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, I.queries, 0);
  }
  vkCmdDispatch(cb, gx, gy, gz);
  if (I.queries) vkCmdWriteTimestamp(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, I.queries, 1);
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
  return I.submitTimed(cb);
}

}  // namespace hairref::gpu
