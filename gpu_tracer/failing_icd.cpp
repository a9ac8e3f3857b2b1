// A Vulkan driver that cannot start, for rt_vulkan_test: its instance is created, but listing its
// devices fails with VK_ERROR_INITIALIZATION_FAILED, as a GPU driver does on a machine without its
// GPU. Only the loader-driver interface (vk_icd*) is exported.
#include <vulkan/vulkan.h>

#include <cstdint>
#include <cstring>
#include <new>

namespace {

// Dispatchable handles start with a word the loader writes its dispatch table into.
struct FakeInstance {
  std::uintptr_t loaderMagic = 0x01CDC0DE;
};

VKAPI_ATTR VkResult VKAPI_CALL createInstance(const VkInstanceCreateInfo*, const VkAllocationCallbacks*,
                                              VkInstance* out) {
  *out = reinterpret_cast<VkInstance>(new (std::nothrow) FakeInstance);
  return *out ? VK_SUCCESS : VK_ERROR_OUT_OF_HOST_MEMORY;
}

VKAPI_ATTR void VKAPI_CALL destroyInstance(VkInstance instance, const VkAllocationCallbacks*) {
  delete reinterpret_cast<FakeInstance*>(instance);
}

VKAPI_ATTR VkResult VKAPI_CALL enumerateInstanceExtensionProperties(const char*, std::uint32_t* count,
                                                                    VkExtensionProperties*) {
  *count = 0;
  return VK_SUCCESS;
}

VKAPI_ATTR VkResult VKAPI_CALL enumerateInstanceVersion(std::uint32_t* version) {
  *version = VK_API_VERSION_1_3;
  return VK_SUCCESS;
}

VKAPI_ATTR VkResult VKAPI_CALL enumeratePhysicalDevices(VkInstance, std::uint32_t*, VkPhysicalDevice*) {
  return VK_ERROR_INITIALIZATION_FAILED;
}

// Every other entry point the loader asks for (it skips a driver that lacks the core ones): never
// called, since no physical device is ever listed.
VKAPI_ATTR void VKAPI_CALL unreachable() {}

}  // namespace

extern "C" {

VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL vk_icdGetInstanceProcAddr(VkInstance, const char* name) {
  if (std::strcmp(name, "vkCreateInstance") == 0) return reinterpret_cast<PFN_vkVoidFunction>(createInstance);
  if (std::strcmp(name, "vkDestroyInstance") == 0) return reinterpret_cast<PFN_vkVoidFunction>(destroyInstance);
  if (std::strcmp(name, "vkEnumerateInstanceExtensionProperties") == 0)
    return reinterpret_cast<PFN_vkVoidFunction>(enumerateInstanceExtensionProperties);
  if (std::strcmp(name, "vkEnumerateInstanceVersion") == 0)
    return reinterpret_cast<PFN_vkVoidFunction>(enumerateInstanceVersion);
  if (std::strcmp(name, "vkEnumeratePhysicalDevices") == 0)
    return reinterpret_cast<PFN_vkVoidFunction>(enumeratePhysicalDevices);
  return std::strncmp(name, "vk", 2) == 0 ? reinterpret_cast<PFN_vkVoidFunction>(unreachable) : nullptr;
}

VKAPI_ATTR VkResult VKAPI_CALL vk_icdNegotiateLoaderICDInterfaceVersion(std::uint32_t* version) {
  if (*version > 5) *version = 5;
  return VK_SUCCESS;
}

}  // extern "C"
