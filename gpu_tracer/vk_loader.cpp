#include "vk_loader.h"

#include <cstdlib>

#include <dlfcn.h>

#include <mutex>
#include <string>

#include "rtb/error.h"

namespace rtb::vk {

#define RTB_VK_DEFINE(name) PFN_##name name = nullptr;
RTB_VK_GLOBAL_FUNCS(RTB_VK_DEFINE)
RTB_VK_INSTANCE_FUNCS(RTB_VK_DEFINE)
RTB_VK_EXTENSION_FUNCS(RTB_VK_DEFINE)
#undef RTB_VK_DEFINE

namespace {
PFN_vkGetInstanceProcAddr g_getInstanceProcAddr = nullptr;
std::once_flag g_loadOnce;
std::string g_loadError;
}  // namespace

void loadLoader() {
  std::call_once(g_loadOnce, [] {
    // RTB_VULKAN_LOADER names a loader to use instead of the system's (a test, or a custom build).
    const char* chosen = std::getenv("RTB_VULKAN_LOADER");
    void* lib = nullptr;
    if (chosen && *chosen) {
      lib = dlopen(chosen, RTLD_NOW | RTLD_LOCAL);
      if (!lib) {
        g_loadError = std::string("no Vulkan loader: RTB_VULKAN_LOADER=") + chosen + " cannot be opened";
        return;
      }
    } else {
      lib = dlopen("libvulkan.so.1", RTLD_NOW | RTLD_LOCAL);
      if (!lib) lib = dlopen("libvulkan.so", RTLD_NOW | RTLD_LOCAL);
    }
    if (!lib) {
      g_loadError =
          "no Vulkan loader: libvulkan.so.1 not found (install libvulkan1, or use the GPU "
          "bundle's run.sh)";
      return;
    }
    g_getInstanceProcAddr = reinterpret_cast<PFN_vkGetInstanceProcAddr>(dlsym(lib, "vkGetInstanceProcAddr"));
    if (!g_getInstanceProcAddr) {
      g_loadError = "no Vulkan loader: libvulkan.so.1 has no vkGetInstanceProcAddr";
      return;
    }
#define RTB_VK_LOAD_GLOBAL(name) name = reinterpret_cast<PFN_##name>(g_getInstanceProcAddr(nullptr, #name));
    RTB_VK_GLOBAL_FUNCS(RTB_VK_LOAD_GLOBAL)
#undef RTB_VK_LOAD_GLOBAL
    if (!vkCreateInstance || !vkEnumerateInstanceExtensionProperties)
      g_loadError = "no usable Vulkan loader: libvulkan.so.1 lacks vkCreateInstance";
  });
  if (!g_loadError.empty()) throw Error(g_loadError);
}

void loadInstanceFunctions(VkInstance instance) {
#define RTB_VK_LOAD(name) name = reinterpret_cast<PFN_##name>(g_getInstanceProcAddr(instance, #name));
  RTB_VK_INSTANCE_FUNCS(RTB_VK_LOAD)
  RTB_VK_EXTENSION_FUNCS(RTB_VK_LOAD)
#undef RTB_VK_LOAD
#define RTB_VK_REQUIRE(name) \
  if (!name) throw Error("Vulkan loader lacks " #name " (Vulkan 1.2 or newer is needed)");
  RTB_VK_INSTANCE_FUNCS(RTB_VK_REQUIRE)
#undef RTB_VK_REQUIRE
}

const char* resultName(VkResult r) {
  switch (r) {
#define RTB_CASE(x) \
  case x:           \
    return #x;
    RTB_CASE(VK_SUCCESS)
    RTB_CASE(VK_NOT_READY)
    RTB_CASE(VK_TIMEOUT)
    RTB_CASE(VK_INCOMPLETE)
    RTB_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    RTB_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    RTB_CASE(VK_ERROR_INITIALIZATION_FAILED)
    RTB_CASE(VK_ERROR_DEVICE_LOST)
    RTB_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    RTB_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    RTB_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    RTB_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    RTB_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    RTB_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    RTB_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    RTB_CASE(VK_ERROR_FRAGMENTED_POOL)
    RTB_CASE(VK_ERROR_UNKNOWN)
    RTB_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    RTB_CASE(VK_ERROR_FRAGMENTATION)
    RTB_CASE(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS)
#undef RTB_CASE
    default:
      return "VkResult(unknown)";
  }
}

void throwVkError(VkResult r, const char* what) {
  std::string call = what;
  if (const auto paren = call.find('('); paren != std::string::npos) call.resize(paren);
  switch (r) {
    case VK_ERROR_OUT_OF_DEVICE_MEMORY:
      throw Error("Vulkan: out of GPU memory in " + call +
                  " (VK_ERROR_OUT_OF_DEVICE_MEMORY): the "
                  "scene or image is too large for this device");
    case VK_ERROR_OUT_OF_HOST_MEMORY:
      throw Error("Vulkan: out of host memory in " + call + " (VK_ERROR_OUT_OF_HOST_MEMORY)");
    case VK_ERROR_DEVICE_LOST:
      throw Error("Vulkan: device lost in " + call +
                  " (VK_ERROR_DEVICE_LOST): the driver reset "
                  "the GPU, e.g. after a timeout or a fault; the render was abandoned");
    default:
      throw Error("Vulkan: " + call + " failed: " + resultName(r));
  }
}

}  // namespace rtb::vk
