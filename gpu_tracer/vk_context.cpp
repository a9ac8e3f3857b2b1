#include "vk_context.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "rtb/error.h"
#include "rtb/slurm_gpu.h"
#include "vk_instance.h"

namespace rtb::vk {

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    reset();
    handle = o.handle, memory = o.memory, size = o.size, address = o.address, mapped = o.mapped, device = o.device;
    o.handle = VK_NULL_HANDLE, o.memory = VK_NULL_HANDLE, o.mapped = nullptr;
  }
  return *this;
}

void Buffer::reset() {
  if (handle != VK_NULL_HANDLE) vkDestroyBuffer(device, handle, nullptr);
  if (memory != VK_NULL_HANDLE) vkFreeMemory(device, memory, nullptr);
  handle = VK_NULL_HANDLE, memory = VK_NULL_HANDLE, mapped = nullptr, size = 0, address = 0;
}

std::vector<DeviceInfo> Context::listDevices(std::vector<std::string>* skipped) {
  std::vector<std::string> left;
  std::vector<VkPhysicalDevice> pds;
  Instance inst = openInstance(validationRequested(), pds, left);
  std::vector<DeviceInfo> infos;
  try {
    for (std::uint32_t i = 0; i < pds.size(); ++i) infos.push_back(describeDevice(pds[i], i));
  } catch (...) {
    destroyInstance(inst);
    throw;
  }
  destroyInstance(inst);
  // The loader may pass over a failing driver in silence when others work: name it all the same.
  const std::vector<std::string> manifests = driverManifests();
  if (left.empty() && manifests.size() > 1)
    for (const std::string& m : manifests)
      if (const std::string why = probeDriver(m); !why.empty()) left.push_back(m + ": " + why);
  if (skipped) *skipped = left;
  if (infos.empty()) throw Error("no Vulkan device: the loader found no physical device");
  return infos;
}

namespace {

// The device to open: `deviceIndex`, else the one Slurm assigned this task (rtb/slurm_gpu.h),
// else the first that can ray trace.
DeviceInfo chooseDevice(const std::vector<VkPhysicalDevice>& pds, int deviceIndex) {
  if (pds.empty()) throw Error("no Vulkan device: the loader found no physical device");
  if (const int assigned = deviceIndex < 0 ? assignedVulkanDevice(pds.size()) : -1; assigned >= 0) {
    if (assigned >= int(pds.size()))
      throw Error("the GPU Slurm assigned maps to Vulkan device " + std::to_string(assigned) + " but there are only " +
                  std::to_string(pds.size()) + " (set RTB_VULKAN_DEVICE to the right index)");
    deviceIndex = assigned;
  }
  if (deviceIndex >= int(pds.size()))
    throw Error("--device " + std::to_string(deviceIndex) + ": there are only " + std::to_string(pds.size()) +
                " Vulkan devices (see --list-devices)");
  if (deviceIndex >= 0) {
    DeviceInfo info = describeDevice(pds[deviceIndex], std::uint32_t(deviceIndex));
    if (!info.usable()) throw Error("Vulkan device " + info.describe());
    return info;
  }
  std::string seen;
  for (std::uint32_t i = 0; i < pds.size(); ++i) {
    DeviceInfo info = describeDevice(pds[i], i);
    if (info.usable()) return info;
    seen += (i ? ", " : "") + info.name;
  }
  throw Error(
      "no Vulkan device with ray tracing (VK_KHR_acceleration_structure with ray query or "
      "ray-tracing pipeline) among: " +
      seen);
}

}  // namespace

Context::Context(int deviceIndex) {
  m_faultAtSubmit = deviceLostFault();
  std::vector<VkPhysicalDevice> pds;
  std::vector<std::string> skipped;
  Instance inst = openInstance(validationRequested(), pds, skipped);
  for (const std::string& s : skipped)
    std::fprintf(stderr, "vulkan: skipped a driver that cannot start: %s\n", s.c_str());
  instance = inst.instance;
  m_messenger = inst.messenger;
  try {
    info = chooseDevice(pds, deviceIndex);
    physical = pds[info.index];
    openDevice();
    readProperties();
    createCommandBuffer();
  } catch (...) {
    destroy();
    throw;
  }
}

// The logical device and its queue: the first family with compute (ray tracing runs on
// compute-capable queues) and timestamps.
void Context::openDevice() {
  std::uint32_t nq = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &nq, nullptr);
  std::vector<VkQueueFamilyProperties> qf(nq);
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &nq, qf.data());
  bool haveQueue = false;
  for (std::uint32_t i = 0; i < nq && !haveQueue; ++i)
    if ((qf[i].queueFlags & VK_QUEUE_COMPUTE_BIT) && qf[i].timestampValidBits > 0) {
      queueFamily = i, haveQueue = true;
      timestampValidBits = qf[i].timestampValidBits;
    }
  if (!haveQueue) throw Error("Vulkan device " + info.name + " has no compute queue with timestamps");

  // Enable only what describeDevice found the engine can use (it checked the features).
  info.rayQuery = info.canQuery();
  info.rayTracingPipeline = info.canPipeline();
  FeatureChain enable(true, info.rayQuery, info.rayTracingPipeline);
  enable.v12.bufferDeviceAddress = VK_TRUE;
  enable.v12.scalarBlockLayout = VK_TRUE;
  enable.as.accelerationStructure = VK_TRUE;
  enable.rq.rayQuery = VK_TRUE;
  enable.rt.rayTracingPipeline = VK_TRUE;
  std::vector<const char*> exts = {VK_KHR_ACCELERATION_STRUCTURE_EXTENSION_NAME,
                                   VK_KHR_DEFERRED_HOST_OPERATIONS_EXTENSION_NAME};
  if (info.rayQuery) exts.push_back(VK_KHR_RAY_QUERY_EXTENSION_NAME);
  if (info.rayTracingPipeline) exts.push_back(VK_KHR_RAY_TRACING_PIPELINE_EXTENSION_NAME);

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qci.queueFamilyIndex = queueFamily;
  qci.queueCount = 1;
  qci.pQueuePriorities = &priority;
  VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  dci.pNext = &enable.head;
  dci.queueCreateInfoCount = 1;
  dci.pQueueCreateInfos = &qci;
  dci.enabledExtensionCount = std::uint32_t(exts.size());
  dci.ppEnabledExtensionNames = exts.data();
  RTB_VK(vkCreateDevice(physical, &dci, nullptr, &device));
  vkGetDeviceQueue(device, queueFamily, 0, &queue);
  if (!vkCreateAccelerationStructureKHR || !vkCmdBuildAccelerationStructuresKHR)
    throw Error("Vulkan loader did not provide the VK_KHR_acceleration_structure commands");
}

// The properties the engine needs.
void Context::readProperties() {
  VkPhysicalDeviceSubgroupProperties sg{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  rtProps = {VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_TRACING_PIPELINE_PROPERTIES_KHR};
  asProps = {VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_PROPERTIES_KHR};
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  props.pNext = &sg;
  sg.pNext = &asProps;
  if (info.rayTracingPipeline) asProps.pNext = &rtProps;
  vkGetPhysicalDeviceProperties2(physical, &props);
  timestampPeriod = props.properties.limits.timestampPeriod;
  const VkSubgroupFeatureFlags need = VK_SUBGROUP_FEATURE_BASIC_BIT | VK_SUBGROUP_FEATURE_ARITHMETIC_BIT;
  subgroupArithmeticRaygen =
      (sg.supportedStages & VK_SHADER_STAGE_RAYGEN_BIT_KHR) && (sg.supportedOperations & need) == need;
}

void Context::createCommandBuffer() {
  VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pci.queueFamilyIndex = queueFamily;
  RTB_VK(vkCreateCommandPool(device, &pci, nullptr, &m_pool));
  VkCommandBufferAllocateInfo cai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cai.commandPool = m_pool;
  cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cai.commandBufferCount = 1;
  RTB_VK(vkAllocateCommandBuffers(device, &cai, &m_cmd));
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  RTB_VK(vkCreateFence(device, &fci, nullptr, &m_fence));
}

Context::~Context() { destroy(); }

void Context::destroy() {
  if (device) {
    vkDeviceWaitIdle(device);
    if (m_fence) vkDestroyFence(device, m_fence, nullptr);
    if (m_pool) vkDestroyCommandPool(device, m_pool, nullptr);
    vkDestroyDevice(device, nullptr);
  }
  if (m_messenger) vkDestroyDebugUtilsMessengerEXT(instance, m_messenger, nullptr);
  if (instance) vkDestroyInstance(instance, nullptr);
  device = VK_NULL_HANDLE, m_fence = VK_NULL_HANDLE, m_pool = VK_NULL_HANDLE;
  m_messenger = VK_NULL_HANDLE, instance = VK_NULL_HANDLE;
}

Buffer Context::createBuffer(VkDeviceSize size, VkBufferUsageFlags usage, MemoryKind kind, const char* what) {
  Buffer b;
  b.device = device;
  b.size = size;
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = size;
  bci.usage = usage;
  bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  RTB_VK(vkCreateBuffer(device, &bci, nullptr, &b.handle));
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device, b.handle, &req);
  VkPhysicalDeviceMemoryProperties mp;
  vkGetPhysicalDeviceMemoryProperties(physical, &mp);
  const VkMemoryPropertyFlags want = kind == MemoryKind::DeviceLocal
                                         ? VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT
                                         : VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  std::uint32_t type = UINT32_MAX;
  for (std::uint32_t i = 0; i < mp.memoryTypeCount && type == UINT32_MAX; ++i)
    if ((req.memoryTypeBits & (1u << i)) && (mp.memoryTypes[i].propertyFlags & want) == want) type = i;
  if (type == UINT32_MAX && kind == MemoryKind::DeviceLocal)
    for (std::uint32_t i = 0; i < mp.memoryTypeCount && type == UINT32_MAX; ++i)
      if (req.memoryTypeBits & (1u << i)) type = i;
  if (type == UINT32_MAX) throw Error(std::string("Vulkan: no memory type for ") + what);
  VkMemoryAllocateFlagsInfo flags{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO};
  flags.flags = VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT;
  VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  mai.allocationSize = req.size;
  mai.memoryTypeIndex = type;
  if (usage & VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT) mai.pNext = &flags;
  const VkResult r = vkAllocateMemory(device, &mai, nullptr, &b.memory);
  if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
    throw Error("Vulkan: out of " + std::string(r == VK_ERROR_OUT_OF_DEVICE_MEMORY ? "GPU" : "host") +
                " memory allocating " + std::to_string((req.size + (1 << 20) - 1) >> 20) + " MiB for " + what);
  if (r < 0) throwVkError(r, "vkAllocateMemory");
  RTB_VK(vkBindBufferMemory(device, b.handle, b.memory, 0));
  if (mp.memoryTypes[type].propertyFlags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT)
    RTB_VK(vkMapMemory(device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped));
  if (usage & VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT) {
    VkBufferDeviceAddressInfo ai{VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO};
    ai.buffer = b.handle;
    b.address = vkGetBufferDeviceAddress(device, &ai);
  }
  return b;
}

Buffer Context::upload(const void* data, VkDeviceSize size, VkBufferUsageFlags usage, const char* what) {
  const VkDeviceSize padded = size == 0 ? 4 : (size + 3) & ~VkDeviceSize(3);
  Buffer dst = createBuffer(padded, usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryKind::DeviceLocal, what);
  Buffer staging = createBuffer(padded, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryKind::HostVisible, what);
  std::memset(staging.mapped, 0, padded);
  if (size) std::memcpy(staging.mapped, data, size);
  submitAndWait([&](VkCommandBuffer cmd) {
    VkBufferCopy region{0, 0, padded};
    vkCmdCopyBuffer(cmd, staging.handle, dst.handle, 1, &region);
  });
  return dst;
}

void Context::submitAndWait(const std::function<void(VkCommandBuffer)>& record) {
  RTB_VK(vkResetCommandBuffer(m_cmd, 0));
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  RTB_VK(vkBeginCommandBuffer(m_cmd, &bi));
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_MEMORY_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT;
  vkCmdPipelineBarrier(m_cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, 1, &mb, 0,
                       nullptr, 0, nullptr);
  record(m_cmd);
  RTB_VK(vkEndCommandBuffer(m_cmd));
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &m_cmd;
  RTB_VK(vkResetFences(device, 1, &m_fence));
  RTB_VK(vkQueueSubmit(queue, 1, &si, m_fence));
  // Submits are sized to a fraction of a second; minutes without completion means a hung device.
  VkResult r = vkWaitForFences(device, 1, &m_fence, VK_TRUE, 300ull * 1000 * 1000 * 1000);
  if (r == VK_TIMEOUT) throw Error("Vulkan: a GPU submit did not finish within 300 s (hung device?)");
  if (r == VK_SUCCESS && ++m_submits == m_faultAtSubmit) r = VK_ERROR_DEVICE_LOST;  // injected (tests)
  if (r < 0) throwVkError(r, "vkWaitForFences");
}

double Context::ticksToSeconds(std::uint64_t begin, std::uint64_t end) const {
  const std::uint64_t mask = timestampValidBits >= 64 ? ~0ull : ((1ull << timestampValidBits) - 1);
  return double((end - begin) & mask) * double(timestampPeriod) * 1e-9;
}

ShaderModule shaderModule(VkDevice dev, const std::uint32_t* code, std::size_t words) {
  VkShaderModuleCreateInfo ci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  ci.codeSize = words * sizeof(std::uint32_t);
  ci.pCode = code;
  VkShaderModule m;
  RTB_VK(vkCreateShaderModule(dev, &ci, nullptr, &m));
  return ShaderModule(dev, m);
}

PipelineLayout pipelineLayout(VkDevice dev, VkDescriptorSetLayout set, const VkPushConstantRange& push) {
  VkPipelineLayoutCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  ci.setLayoutCount = 1;
  ci.pSetLayouts = &set;
  ci.pushConstantRangeCount = 1;
  ci.pPushConstantRanges = &push;
  VkPipelineLayout layout;
  RTB_VK(vkCreatePipelineLayout(dev, &ci, nullptr, &layout));
  return PipelineLayout(dev, layout);
}

void destroyPipeline(VkDevice d, VkPipeline p) { vkDestroyPipeline(d, p, nullptr); }
void destroyPipelineLayout(VkDevice d, VkPipelineLayout p) { vkDestroyPipelineLayout(d, p, nullptr); }
void destroyDescriptorSetLayout(VkDevice d, VkDescriptorSetLayout p) { vkDestroyDescriptorSetLayout(d, p, nullptr); }
void destroyDescriptorPool(VkDevice d, VkDescriptorPool p) { vkDestroyDescriptorPool(d, p, nullptr); }
void destroyShaderModule(VkDevice d, VkShaderModule p) { vkDestroyShaderModule(d, p, nullptr); }
void destroyQueryPool(VkDevice d, VkQueryPool p) { vkDestroyQueryPool(d, p, nullptr); }
void destroyAccelerationStructure(VkDevice d, VkAccelerationStructureKHR p) {
  vkDestroyAccelerationStructureKHR(d, p, nullptr);
}

}  // namespace rtb::vk
