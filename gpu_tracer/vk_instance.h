// The Vulkan instance of the engine and of --list-devices. Drivers that cannot start are skipped:
// when enumerating the devices of all drivers fails (one driver's VK_ERROR_INITIALIZATION_FAILED can
// fail the loader's whole list), each driver manifest (VK_DRIVER_FILES, VK_ICD_FILENAMES or the
// loader's standard folders) is tried alone and the ones that work are used together.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vk_loader.h"

namespace rtb::vk {

struct Instance {
  VkInstance instance = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
};

// An instance (validation layer and messenger with `validation`) and its physical devices, drivers
// that cannot start left out and named in `skipped` ("manifest: reason"). Throws rtb::Error when
// there is no loader or driver, or when no driver starts (naming each).
Instance openInstance(bool validation, std::vector<VkPhysicalDevice>& devices, std::vector<std::string>& skipped);
void destroyInstance(Instance& inst);

// The driver manifests the loader reads: VK_DRIVER_FILES (or the older VK_ICD_FILENAMES), else the
// JSON files of its standard folders.
std::vector<std::string> driverManifests();

// Why the driver of one manifest cannot start and list its devices; empty when it can.
std::string probeDriver(const std::string& manifest);

// Fault injection for the tests (RTB_VK_FAULT): the submit that device-lost:N loses (0: none). Any
// other value than device-lost:N (N >= 1) and no-subgroup-arithmetic throws rtb::Error naming it.
std::uint64_t deviceLostFault();

}  // namespace rtb::vk
