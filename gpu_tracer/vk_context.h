// Headless Vulkan instance + device for the ray-tracing engine, and the few resources it needs:
// buffers with their own memory, one queue, one-shot submissions with a fence, timestamp queries.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vk_loader.h"

namespace rtb::vk {

// What --list-devices shows, and what device selection looks at.
struct DeviceInfo {
  std::uint32_t index = 0;
  std::string name, driver, type;
  // Which physical GPU this is, to tell devices of one model apart (e.g. the GPUs of one node):
  // deviceUUID as hex, and the PCI address where VK_EXT_pci_bus_info is there (else empty).
  std::string uuid, pciBus;
  std::uint32_t apiVersion = 0;
  bool accelerationStructure = false, rayQuery = false, rayTracingPipeline = false;  // the extensions
  std::uint32_t maxRayRecursionDepth = 0;
  // Why the engine will not run --mode query / --mode pipeline on this device (a missing extension,
  // feature or subgroup operation); empty: it will.
  std::string queryWhyNot, pipelineWhyNot;
  bool canQuery() const { return queryWhyNot.empty(); }
  bool canPipeline() const { return pipelineWhyNot.empty(); }
  bool usable() const { return canQuery() || canPipeline(); }
  std::string describe() const;  // one line: the device, then the modes the engine will run and why not the others
};

// The feature structs the engine uses, chained in one order for both vkGetPhysicalDeviceFeatures2
// (what a device offers) and vkCreateDevice (what the engine enables): Vulkan 1.2, then acceleration
// structures, ray query and the ray-tracing pipeline where their extension is there. Not movable:
// the chain points into itself.
struct FeatureChain {
  FeatureChain(bool accelerationStructure, bool rayQuery, bool rayTracingPipeline);
  FeatureChain(const FeatureChain&) = delete;
  FeatureChain& operator=(const FeatureChain&) = delete;
  VkPhysicalDeviceFeatures2 head{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  VkPhysicalDeviceVulkan12Features v12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  VkPhysicalDeviceAccelerationStructureFeaturesKHR as{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR};
  VkPhysicalDeviceRayQueryFeaturesKHR rq{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR};
  VkPhysicalDeviceRayTracingPipelineFeaturesKHR rt{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_TRACING_PIPELINE_FEATURES_KHR};
};

// Describes a physical device as the engine sees it (vk_device_info.cpp). index: its position in
// the instance's list.
DeviceInfo describeDevice(VkPhysicalDevice pd, std::uint32_t index);
// Drivers that cannot start are skipped (vk_instance.h).

// A VkBuffer with its own memory; host-visible ones stay mapped. Move-only.
class Buffer {
 public:
  Buffer() = default;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  Buffer(Buffer&& o) noexcept { *this = std::move(o); }
  Buffer& operator=(Buffer&& o) noexcept;
  ~Buffer() { reset(); }
  void reset();
  VkBuffer handle = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkDeviceSize size = 0;
  VkDeviceAddress address = 0;  // when created with SHADER_DEVICE_ADDRESS usage
  void* mapped = nullptr;       // when host-visible
  VkDevice device = VK_NULL_HANDLE;
};

enum class MemoryKind { DeviceLocal, HostVisible };

// v rounded up to a multiple of a (offsets and addresses Vulkan wants aligned).
constexpr VkDeviceSize alignUp(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }

// Number of validation-layer warnings and errors reported since the process started (only counted
// when validation is on: RTB_VALIDATION=1).
std::uint64_t validationMessageCount();
bool validationRequested();  // RTB_VALIDATION set to something other than 0

class Context {
 public:
  // device: index into listDevices(), or -1 for the first usable device. Throws rtb::Error when
  // there is no loader, no device, or the chosen device cannot trace rays.
  explicit Context(int device);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  // Creates a throw-away instance and describes every physical device; drivers that fail to start
  // are skipped and named in `skipped` ("manifest: reason"). Throws rtb::Error when none is left.
  static std::vector<DeviceInfo> listDevices(std::vector<std::string>* skipped = nullptr);

  Buffer createBuffer(VkDeviceSize size, VkBufferUsageFlags usage, MemoryKind memory, const char* what);
  // A device-local buffer filled from host data through a staging buffer (size may be 0: one
  // zeroed word is allocated so that descriptors stay valid).
  Buffer upload(const void* data, VkDeviceSize size, VkBufferUsageFlags usage, const char* what);
  // Records with `record`, submits, waits. A global memory barrier opens every command buffer, so
  // each submit sees all earlier device writes.
  void submitAndWait(const std::function<void(VkCommandBuffer)>& record);

  // Timestamp ticks to seconds, masked to the valid bits.
  double ticksToSeconds(std::uint64_t begin, std::uint64_t end) const;

  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  std::uint32_t queueFamily = 0;
  DeviceInfo info;
  VkPhysicalDeviceRayTracingPipelinePropertiesKHR rtProps{};
  VkPhysicalDeviceAccelerationStructurePropertiesKHR asProps{};
  bool subgroupArithmeticRaygen = false;  // subgroup arithmetic in raygen (counter aggregation)
  float timestampPeriod = 1.0f;           // ns per tick
  std::uint32_t timestampValidBits = 64;

 private:
  void openDevice();  // the constructor's steps, after the physical device is chosen
  void readProperties();
  void createCommandBuffer();
  void destroy();
  VkDebugUtilsMessengerEXT m_messenger = VK_NULL_HANDLE;
  VkCommandPool m_pool = VK_NULL_HANDLE;
  VkCommandBuffer m_cmd = VK_NULL_HANDLE;
  VkFence m_fence = VK_NULL_HANDLE;
  // Fault injection for the tests of error handling: RTB_VK_FAULT=device-lost:N makes the N-th
  // submit (counted from 1) report VK_ERROR_DEVICE_LOST once it has completed.
  std::uint64_t m_submits = 0, m_faultAtSubmit = 0;
};

// RAII for the handful of other Vulkan objects the engine owns.
template <class T, void (*Destroy)(VkDevice, T)>
class Handle {
 public:
  Handle() = default;
  Handle(VkDevice d, T h) : m_device(d), m_handle(h) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept { *this = std::move(o); }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      m_device = o.m_device, m_handle = o.m_handle;
      o.m_handle = VK_NULL_HANDLE;
    }
    return *this;
  }
  ~Handle() { reset(); }
  void reset() {
    if (m_handle != VK_NULL_HANDLE) Destroy(m_device, m_handle);
    m_handle = VK_NULL_HANDLE;
  }
  T get() const { return m_handle; }
  operator T() const { return m_handle; }

 private:
  VkDevice m_device = VK_NULL_HANDLE;
  T m_handle = VK_NULL_HANDLE;
};

void destroyPipeline(VkDevice d, VkPipeline p);
void destroyPipelineLayout(VkDevice d, VkPipelineLayout p);
void destroyDescriptorSetLayout(VkDevice d, VkDescriptorSetLayout p);
void destroyDescriptorPool(VkDevice d, VkDescriptorPool p);
void destroyShaderModule(VkDevice d, VkShaderModule p);
void destroyQueryPool(VkDevice d, VkQueryPool p);
void destroyAccelerationStructure(VkDevice d, VkAccelerationStructureKHR p);
using Pipeline = Handle<VkPipeline, destroyPipeline>;
using PipelineLayout = Handle<VkPipelineLayout, destroyPipelineLayout>;
using DescriptorSetLayout = Handle<VkDescriptorSetLayout, destroyDescriptorSetLayout>;
using DescriptorPool = Handle<VkDescriptorPool, destroyDescriptorPool>;
using ShaderModule = Handle<VkShaderModule, destroyShaderModule>;
using QueryPool = Handle<VkQueryPool, destroyQueryPool>;
using AccelerationStructure = Handle<VkAccelerationStructureKHR, destroyAccelerationStructure>;

// A shader module from SPIR-V compiled into the binary (the arrays of gpu_tracer/spirv/*.h).
ShaderModule shaderModule(VkDevice dev, const std::uint32_t* code, std::size_t words);
template <std::size_t N>
ShaderModule shaderModule(VkDevice dev, const std::uint32_t (&code)[N]) {
  return shaderModule(dev, code, N);
}

// A pipeline layout of one descriptor set layout and one push-constant range.
PipelineLayout pipelineLayout(VkDevice dev, VkDescriptorSetLayout set, const VkPushConstantRange& push);

}  // namespace rtb::vk
