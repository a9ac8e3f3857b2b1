// The Vulkan engine (DESIGN §4): headless, BLAS per mesh, TLAS with shadow-caster masks, the Whitted
// integrator as a loop with an explicit stack, in two paths sharing the shaders' integrator:
// "query" (compute shader + VK_KHR_ray_query) and "pipeline" (VK_KHR_ray_tracing_pipeline; raygen
// runs the loop, closest-hit and miss shaders return hit records).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "rtb/render.h"

namespace rtb {

// options.mode: "auto" (query where the device has it, else pipeline), "query" or "pipeline";
// options.device: index from listVulkanDevices(), -1 = first device with ray tracing;
// options.specialize, options.countRays, options.minWeight as documented in rtb/render.h; countRays
// is the initial value of Engine::setCountRays.
// Throws rtb::Error with one line when there is no Vulkan loader, no device, no ray-tracing
// support, or the requested mode is not available on the device. RTB_VALIDATION=1 in the
// environment enables VK_LAYER_KHRONOS_validation (messages go to stderr and are counted).
std::unique_ptr<Engine> makeVulkanEngine(const EngineOptions& options);

// One line per physical device: index, name, driver, API version, maxRayRecursionDepth, and the
// modes the engine will run on it (why not the others). Drivers that fail to start are skipped and
// named in `skipped` ("manifest: reason"). Throws rtb::Error when there is no loader, or no driver
// starts.
std::vector<std::string> listVulkanDevices(std::vector<std::string>* skipped = nullptr);

// Acceleration-structure figures of the last build() (GPU time from timestamp queries).
struct VulkanBuildStats {
  double blasMs = 0, compactMs = 0, tlasMs = 0;  // GPU time
  double uploadMs = 0;                           // wall time of the scene-buffer uploads
  std::uint64_t blasBytes = 0, compactedBytes = 0, tlasBytes = 0;
  std::uint32_t blasCount = 0;
  std::uint64_t triangles = 0;
};
// Null when `engine` is not a Vulkan engine or has not built a scene.
const VulkanBuildStats* vulkanBuildStats(const Engine& engine);

// Validation-layer warnings and errors seen so far in this process (0 unless RTB_VALIDATION=1).
std::uint64_t vulkanValidationMessages();

}  // namespace rtb
