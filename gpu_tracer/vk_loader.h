// The Vulkan loader, opened at run time (dlopen) so that a machine without libvulkan gets one
// clear rtb::Error instead of a dynamic-linker failure. Every command is reached through a function
// pointer of its own name in rtb::vk, fetched with vkGetInstanceProcAddr (device commands go
// through the loader's trampolines, so any number of devices can share them).
#pragma once

#define VK_NO_PROTOTYPES
#include <vulkan/vulkan.h>

#include <string>

#define RTB_VK_GLOBAL_FUNCS(X)              \
  X(vkCreateInstance)                       \
  X(vkEnumerateInstanceExtensionProperties) \
  X(vkEnumerateInstanceLayerProperties)     \
  X(vkEnumerateInstanceVersion)

#define RTB_VK_INSTANCE_FUNCS(X)              \
  X(vkDestroyInstance)                        \
  X(vkEnumeratePhysicalDevices)               \
  X(vkGetPhysicalDeviceProperties)            \
  X(vkGetPhysicalDeviceProperties2)           \
  X(vkGetPhysicalDeviceFeatures2)             \
  X(vkGetPhysicalDeviceQueueFamilyProperties) \
  X(vkGetPhysicalDeviceMemoryProperties)      \
  X(vkEnumerateDeviceExtensionProperties)     \
  X(vkCreateDevice)                           \
  X(vkDestroyDevice)                          \
  X(vkGetDeviceQueue)                         \
  X(vkDeviceWaitIdle)                         \
  X(vkQueueSubmit)                            \
  X(vkCreateBuffer)                           \
  X(vkDestroyBuffer)                          \
  X(vkGetBufferMemoryRequirements)            \
  X(vkAllocateMemory)                         \
  X(vkFreeMemory)                             \
  X(vkBindBufferMemory)                       \
  X(vkMapMemory)                              \
  X(vkUnmapMemory)                            \
  X(vkGetBufferDeviceAddress)                 \
  X(vkCreateCommandPool)                      \
  X(vkDestroyCommandPool)                     \
  X(vkAllocateCommandBuffers)                 \
  X(vkFreeCommandBuffers)                     \
  X(vkBeginCommandBuffer)                     \
  X(vkEndCommandBuffer)                       \
  X(vkResetCommandBuffer)                     \
  X(vkCreateFence)                            \
  X(vkDestroyFence)                           \
  X(vkWaitForFences)                          \
  X(vkResetFences)                            \
  X(vkCreateQueryPool)                        \
  X(vkDestroyQueryPool)                       \
  X(vkGetQueryPoolResults)                    \
  X(vkCmdResetQueryPool)                      \
  X(vkCmdWriteTimestamp)                      \
  X(vkCmdCopyBuffer)                          \
  X(vkCmdFillBuffer)                          \
  X(vkCmdPipelineBarrier)                     \
  X(vkCmdBindPipeline)                        \
  X(vkCmdBindDescriptorSets)                  \
  X(vkCmdPushConstants)                       \
  X(vkCmdDispatch)                            \
  X(vkCreateShaderModule)                     \
  X(vkDestroyShaderModule)                    \
  X(vkCreateDescriptorSetLayout)              \
  X(vkDestroyDescriptorSetLayout)             \
  X(vkCreatePipelineLayout)                   \
  X(vkDestroyPipelineLayout)                  \
  X(vkCreateComputePipelines)                 \
  X(vkCreatePipelineCache)                    \
  X(vkDestroyPipelineCache)                   \
  X(vkGetPipelineCacheData)                   \
  X(vkDestroyPipeline)                        \
  X(vkCreateDescriptorPool)                   \
  X(vkDestroyDescriptorPool)                  \
  X(vkAllocateDescriptorSets)                 \
  X(vkUpdateDescriptorSets)

// Extension commands: null when the device (or instance) lacks the extension.
#define RTB_VK_EXTENSION_FUNCS(X)                  \
  X(vkCreateDebugUtilsMessengerEXT)                \
  X(vkDestroyDebugUtilsMessengerEXT)               \
  X(vkCreateAccelerationStructureKHR)              \
  X(vkDestroyAccelerationStructureKHR)             \
  X(vkGetAccelerationStructureBuildSizesKHR)       \
  X(vkCmdBuildAccelerationStructuresKHR)           \
  X(vkGetAccelerationStructureDeviceAddressKHR)    \
  X(vkCmdCopyAccelerationStructureKHR)             \
  X(vkCmdWriteAccelerationStructuresPropertiesKHR) \
  X(vkCreateRayTracingPipelinesKHR)                \
  X(vkGetRayTracingShaderGroupHandlesKHR)          \
  X(vkCmdTraceRaysKHR)

namespace rtb::vk {

#define RTB_VK_DECLARE(name) extern PFN_##name name;
RTB_VK_GLOBAL_FUNCS(RTB_VK_DECLARE)
RTB_VK_INSTANCE_FUNCS(RTB_VK_DECLARE)
RTB_VK_EXTENSION_FUNCS(RTB_VK_DECLARE)
#undef RTB_VK_DECLARE

// Opens libvulkan.so.1 (once) and fetches the global commands. Throws rtb::Error when there is no
// loader.
void loadLoader();
// Fetches instance and device commands for `instance` (after vkCreateInstance).
void loadInstanceFunctions(VkInstance instance);

// "VK_ERROR_DEVICE_LOST" etc.
const char* resultName(VkResult r);
// Throws rtb::Error "Vulkan: <what> failed: <result> (<explanation>)"; out-of-memory and
// device-lost results get their own wording.
[[noreturn]] void throwVkError(VkResult r, const char* what);

}  // namespace rtb::vk

// Every Vulkan call that returns a VkResult goes through this.
#define RTB_VK(call)                                                        \
  do {                                                                      \
    const VkResult rtb_vk_result_ = (call);                                 \
    if (rtb_vk_result_ < 0) ::rtb::vk::throwVkError(rtb_vk_result_, #call); \
  } while (0)
