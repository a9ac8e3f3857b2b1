// The shader binding table of a ray-tracing pipeline: the group handles laid out in the regions
// vkCmdTraceRaysKHR reads, each region base-aligned, one handle per record.
#pragma once

#include <cstdint>

#include "vk_context.h"

namespace rtb::vk {

struct ShaderBindingTable {
  Buffer buffer;
  VkStridedDeviceAddressRegionKHR raygen{}, miss{}, hit{}, callable{};  // callable stays empty
};

// For a pipeline whose shader groups are, in order, one raygen, `missGroups` miss groups and
// `hitGroups` hit groups. Throws rtb::Error when Vulkan fails.
ShaderBindingTable makeShaderBindingTable(Context& ctx, VkPipeline pipeline, std::uint32_t missGroups,
                                          std::uint32_t hitGroups);

}  // namespace rtb::vk
