// The engine's descriptor set 0 (common/shading/host_device.h): one table of bindings drives the set
// layout, the pool sizes and the writes, so the three cannot disagree.
#pragma once

#include <array>
#include <cstdint>
#include <iterator>

#include "../common/shading/host_device.h"
#include "vk_context.h"

namespace rtb::vk {

struct BindingSlot {
  std::uint32_t binding;
  VkDescriptorType type;
};

// Every binding of host_device.h with what it holds, in binding order.
inline constexpr BindingSlot kBindings[] = {
    {gpu::kBindingTlas, VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR},
    {gpu::kBindingFrame, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
    {gpu::kBindingPositions, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
    {gpu::kBindingNormals, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
    {gpu::kBindingUvs, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
    {gpu::kBindingMeshes, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
    {gpu::kBindingMaterials, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
    {gpu::kBindingLights, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
    {gpu::kBindingAccum, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
    {gpu::kBindingCounters, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
    {gpu::kBindingTrace, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
    {gpu::kBindingCost, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
};
static_assert(std::size(kBindings) == gpu::kBindingCount, "a binding of host_device.h is missing from kBindings");
static_assert(
    [] {
      for (std::uint32_t i = 0; i < gpu::kBindingCount; ++i)
        if (kBindings[i].binding != i) return false;
      return true;
    }(),
    "kBindings must list the bindings in order");

// The buffer behind each buffer binding, indexed by binding number; the TLAS slot stays null.
using BindingBuffers = std::array<const Buffer*, gpu::kBindingCount>;

// One descriptor set with its layout and its own pool; throws rtb::Error when Vulkan fails.
class DescriptorSet {
 public:
  DescriptorSet() = default;
  DescriptorSet(VkDevice dev, VkShaderStageFlags stages);
  VkDescriptorSetLayout layout() const { return m_layout; }
  VkDescriptorSet get() const { return m_set; }
  // Points every binding at its resource; every buffer binding needs a buffer (a CHECK).
  void write(VkAccelerationStructureKHR tlas, const BindingBuffers& buffers) const;

 private:
  VkDevice m_device = VK_NULL_HANDLE;
  DescriptorSetLayout m_layout;
  DescriptorPool m_pool;
  VkDescriptorSet m_set = VK_NULL_HANDLE;  // freed with the pool
};

}  // namespace rtb::vk
