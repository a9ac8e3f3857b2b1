#include "vk_shader_binding_table.h"

#include <cstring>
#include <vector>

#include "rtb/error.h"

namespace rtb::vk {

ShaderBindingTable makeShaderBindingTable(Context& ctx, VkPipeline pipeline, std::uint32_t missGroups,
                                          std::uint32_t hitGroups) {
  const auto& rp = ctx.rtProps;
  const VkDeviceSize handle = rp.shaderGroupHandleSize;
  const VkDeviceSize stride = alignUp(handle, rp.shaderGroupHandleAlignment);
  const VkDeviceSize base = rp.shaderGroupBaseAlignment;
  const std::uint32_t groups[3] = {1, missGroups, hitGroups};  // raygen | miss | hit
  const VkDeviceSize sizes[3] = {alignUp(stride, base), alignUp(missGroups * stride, base),
                                 alignUp(hitGroups * stride, base)};
  const std::uint32_t groupCount = groups[0] + groups[1] + groups[2];
  std::vector<std::uint8_t> handles(groupCount * handle);
  RTB_VK(vkGetRayTracingShaderGroupHandlesKHR(ctx.device, pipeline, 0, groupCount, handles.size(), handles.data()));

  ShaderBindingTable t;
  // One base alignment of slack: the buffer's address need not be base-aligned itself.
  std::vector<std::uint8_t> table(sizes[0] + sizes[1] + sizes[2] + base, 0);
  t.buffer = ctx.createBuffer(table.size(),
                              VK_BUFFER_USAGE_SHADER_BINDING_TABLE_BIT_KHR | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT |
                                  VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                              MemoryKind::DeviceLocal, "shader binding table");
  const VkDeviceAddress start = alignUp(t.buffer.address, base);
  VkStridedDeviceAddressRegionKHR* regions[3] = {&t.raygen, &t.miss, &t.hit};
  VkDeviceSize offset = 0;
  for (std::uint32_t r = 0, g = 0; r < 3; offset += sizes[r++]) {
    for (std::uint32_t i = 0; i < groups[r]; ++i, ++g)
      std::memcpy(&table[start - t.buffer.address + offset + i * stride], &handles[g * handle], handle);
    // The raygen region's stride must equal its size.
    *regions[r] = {start + offset, r == 0 ? sizes[0] : stride, sizes[r]};
  }
  Buffer staging =
      ctx.createBuffer(table.size(), VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryKind::HostVisible, "SBT staging");
  std::memcpy(staging.mapped, table.data(), table.size());
  ctx.submitAndWait([&](VkCommandBuffer cmd) {
    VkBufferCopy c{0, 0, table.size()};
    vkCmdCopyBuffer(cmd, staging.handle, t.buffer.handle, 1, &c);
  });
  return t;
}

}  // namespace rtb::vk
