// What a physical device offers the engine (vk_context.h, DeviceInfo): the same checks the engine
// makes before it enables a mode, so that --list-devices says what a render will do.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "rtb/error.h"
#include "vk_context.h"

namespace rtb::vk {
namespace {

bool hasExtension(const std::vector<VkExtensionProperties>& exts, const char* name) {
  for (const auto& e : exts)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

std::vector<VkExtensionProperties> deviceExtensions(VkPhysicalDevice pd) {
  std::uint32_t n = 0;
  RTB_VK(vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr));
  std::vector<VkExtensionProperties> exts(n);
  RTB_VK(vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, exts.data()));
  return exts;
}

const char* typeName(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return "CPU";
    default:
      return "other";
  }
}

// Fault injection for the tests: RTB_VK_FAULT=no-subgroup-arithmetic makes every device report
// compute shaders without subgroup arithmetic (as some drivers do), which the query path needs.
bool faultNoSubgroupArithmetic() {
  const char* fault = std::getenv("RTB_VK_FAULT");
  return fault && std::strcmp(fault, "no-subgroup-arithmetic") == 0;
}

}  // namespace

FeatureChain::FeatureChain(bool accelerationStructure, bool rayQuery, bool rayTracingPipeline) {
  head.pNext = &v12;
  void** tail = &v12.pNext;
  if (accelerationStructure) *tail = &as, tail = &as.pNext;
  if (rayQuery) *tail = &rq, tail = &rq.pNext;
  if (rayTracingPipeline) *tail = &rt, tail = &rt.pNext;
}

DeviceInfo describeDevice(VkPhysicalDevice pd, std::uint32_t index) {
  DeviceInfo info;
  info.index = index;
  VkPhysicalDeviceRayTracingPipelinePropertiesKHR rt{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_TRACING_PIPELINE_PROPERTIES_KHR};
  VkPhysicalDeviceVulkan12Properties p12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_PROPERTIES};
  VkPhysicalDeviceSubgroupProperties sg{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceProperties base;
  vkGetPhysicalDeviceProperties(pd, &base);
  info.apiVersion = base.apiVersion;
  info.name = base.deviceName;
  info.type = typeName(base.deviceType);
  const auto exts = deviceExtensions(pd);
  info.accelerationStructure = hasExtension(exts, VK_KHR_ACCELERATION_STRUCTURE_EXTENSION_NAME);
  info.rayQuery = hasExtension(exts, VK_KHR_RAY_QUERY_EXTENSION_NAME);
  info.rayTracingPipeline = hasExtension(exts, VK_KHR_RAY_TRACING_PIPELINE_EXTENSION_NAME);
  if (base.apiVersion < VK_API_VERSION_1_2) {
    info.queryWhyNot = info.pipelineWhyNot = "needs Vulkan 1.2";
    return info;
  }
  VkPhysicalDeviceIDProperties id{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ID_PROPERTIES};
  VkPhysicalDevicePCIBusInfoPropertiesEXT pci{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PCI_BUS_INFO_PROPERTIES_EXT};
  const bool hasPci = hasExtension(exts, VK_EXT_PCI_BUS_INFO_EXTENSION_NAME);
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  props.pNext = &p12;
  p12.pNext = &sg;
  sg.pNext = &id;
  if (hasPci) id.pNext = &pci;
  if (info.rayTracingPipeline) (hasPci ? pci.pNext : id.pNext) = &rt;
  vkGetPhysicalDeviceProperties2(pd, &props);
  for (std::uint8_t b : id.deviceUUID) info.uuid += "0123456789abcdef"[b >> 4], info.uuid += "0123456789abcdef"[b & 15];
  if (hasPci) {
    char bus[32];
    std::snprintf(bus, sizeof bus, "%04x:%02x:%02x.%x", pci.pciDomain, pci.pciBus, pci.pciDevice, pci.pciFunction);
    info.pciBus = bus;
  }
  info.driver = std::string(p12.driverName) + " " + p12.driverInfo;
  info.maxRayRecursionDepth = info.rayTracingPipeline ? rt.maxRayRecursionDepth : 0;

  // The one check of what the engine enables (Context takes only devices that pass it), so the
  // listing says what a render will do.
  FeatureChain f(info.accelerationStructure, info.rayQuery, info.rayTracingPipeline);
  vkGetPhysicalDeviceFeatures2(pd, &f.head);
  std::string common;
  if (!info.accelerationStructure)
    common = "no VK_KHR_acceleration_structure";
  else if (!f.as.accelerationStructure)
    common = "no accelerationStructure feature";
  else if (!f.v12.bufferDeviceAddress)
    common = "no bufferDeviceAddress feature";
  else if (!f.v12.scalarBlockLayout)
    common = "no scalarBlockLayout feature";
  const VkSubgroupFeatureFlags need = VK_SUBGROUP_FEATURE_BASIC_BIT | VK_SUBGROUP_FEATURE_ARITHMETIC_BIT;
  const bool computeArithmetic = (sg.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) &&
                                 (sg.supportedOperations & need) == need && !faultNoSubgroupArithmetic();
  info.queryWhyNot = !common.empty()      ? common
                     : !info.rayQuery     ? "no VK_KHR_ray_query"
                     : !f.rq.rayQuery     ? "no rayQuery feature"
                     : !computeArithmetic ? "no subgroup arithmetic in compute shaders (the query path sums its ray "
                                            "counters per subgroup)"
                                          : "";
  info.pipelineWhyNot = !common.empty()            ? common
                        : !info.rayTracingPipeline ? "no VK_KHR_ray_tracing_pipeline"
                        : !f.rt.rayTracingPipeline ? "no rayTracingPipeline feature"
                                                   : "";
  return info;
}

std::string DeviceInfo::describe() const {
  std::ostringstream s;
  s << index << ": " << name << " (" << type << "; " << driver << "; Vulkan " << VK_API_VERSION_MAJOR(apiVersion) << "."
    << VK_API_VERSION_MINOR(apiVersion) << "." << VK_API_VERSION_PATCH(apiVersion);
  if (rayTracingPipeline) s << "; maxRayRecursionDepth " << maxRayRecursionDepth;
  if (!uuid.empty()) s << "; UUID " << uuid;
  if (!pciBus.empty()) s << "; PCI " << pciBus;
  s << ")";
  // What the engine will do here, not merely which extensions exist.
  if (canQuery() && canPipeline())
    s << ": runs --mode query and --mode pipeline (auto: query)";
  else if (canQuery())
    s << ": runs --mode query only (auto: query); not pipeline: " << pipelineWhyNot;
  else if (canPipeline())
    s << ": runs --mode pipeline only (auto: pipeline); not query: " << queryWhyNot;
  else
    s << ": cannot trace rays: " << (queryWhyNot == pipelineWhyNot ? queryWhyNot : queryWhyNot + "; " + pipelineWhyNot);
  return s.str();
}

}  // namespace rtb::vk
