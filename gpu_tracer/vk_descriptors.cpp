#include "vk_descriptors.h"

#include <vector>

#include "rtb/error.h"

namespace rtb::vk {

namespace {

// Room for exactly one set: a descriptor per binding, counted by type.
std::vector<VkDescriptorPoolSize> poolSizes() {
  std::vector<VkDescriptorPoolSize> sizes;
  for (const BindingSlot& slot : kBindings) {
    auto it = sizes.begin();
    while (it != sizes.end() && it->type != slot.type) ++it;
    if (it == sizes.end())
      sizes.push_back({slot.type, 1});
    else
      ++it->descriptorCount;
  }
  return sizes;
}

}  // namespace

DescriptorSet::DescriptorSet(VkDevice dev, VkShaderStageFlags stages) : m_device(dev) {
  std::array<VkDescriptorSetLayoutBinding, gpu::kBindingCount> b{};
  for (const BindingSlot& slot : kBindings) b[slot.binding] = {slot.binding, slot.type, 1, stages, nullptr};
  VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  li.bindingCount = std::uint32_t(b.size());
  li.pBindings = b.data();
  VkDescriptorSetLayout setLayout;
  RTB_VK(vkCreateDescriptorSetLayout(dev, &li, nullptr, &setLayout));
  m_layout = DescriptorSetLayout(dev, setLayout);
  const std::vector<VkDescriptorPoolSize> sizes = poolSizes();
  const VkDescriptorPoolCreateInfo dpi{.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO,
                                       .maxSets = 1,
                                       .poolSizeCount = std::uint32_t(sizes.size()),
                                       .pPoolSizes = sizes.data()};
  VkDescriptorPool pool;
  RTB_VK(vkCreateDescriptorPool(dev, &dpi, nullptr, &pool));
  m_pool = DescriptorPool(dev, pool);
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = pool;
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &setLayout;
  RTB_VK(vkAllocateDescriptorSets(dev, &ai, &m_set));
}

void DescriptorSet::write(VkAccelerationStructureKHR tlas, const BindingBuffers& buffers) const {
  VkWriteDescriptorSetAccelerationStructureKHR asw{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET_ACCELERATION_STRUCTURE_KHR};
  asw.accelerationStructureCount = 1;
  asw.pAccelerationStructures = &tlas;
  std::array<VkDescriptorBufferInfo, gpu::kBindingCount> infos{};
  std::array<VkWriteDescriptorSet, gpu::kBindingCount> writes{};
  for (const BindingSlot& slot : kBindings) {
    const std::uint32_t i = slot.binding;
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = m_set;
    writes[i].dstBinding = i;
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = slot.type;
    if (slot.type == VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR) {
      writes[i].pNext = &asw;
    } else {
      RTB_CHECK(buffers[i] != nullptr);
      infos[i] = {buffers[i]->handle, 0, VK_WHOLE_SIZE};
      writes[i].pBufferInfo = &infos[i];
    }
  }
  vkUpdateDescriptorSets(m_device, gpu::kBindingCount, writes.data(), 0, nullptr);
}

}  // namespace rtb::vk
