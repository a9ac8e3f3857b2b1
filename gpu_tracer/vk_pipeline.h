// The engine's trace pipelines, from the SPIR-V compiled into the binary: the query path's compute
// shader, or the pipeline path's raygen, miss, shadow miss and closest hit with their shader
// binding table.
#pragma once

#include <cstdint>
#include <span>

#include "vk_context.h"
#include "vk_shader_binding_table.h"

namespace rtb::vk {

struct TracePipeline {
  Pipeline pipeline;
  ShaderBindingTable sbt;  // empty for the compute pipeline
};

// `specValues`: one 32-bit value per specialization constant, by id (common/shading/host_device.h kSpec*),
// read by the compute shader or the raygen shader; `cache`: a VkPipelineCache or VK_NULL_HANDLE.
// Throw rtb::Error when Vulkan fails.
TracePipeline createQueryPipeline(Context& ctx, VkPipelineLayout layout, std::span<const std::uint32_t> specValues,
                                  VkPipelineCache cache = VK_NULL_HANDLE);
TracePipeline createRayTracingPipeline(Context& ctx, VkPipelineLayout layout, std::span<const std::uint32_t> specValues,
                                       VkPipelineCache cache = VK_NULL_HANDLE);

// A hash of every SPIR-V module the two functions above use (the pipeline cache's key).
std::uint64_t engineShaderHash();

}  // namespace rtb::vk
