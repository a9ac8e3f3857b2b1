#include "accel.h"

#include <cstring>

#include "rtb/error.h"
#include "shaders/host_device.h"

namespace rtb::vk {
namespace {

VkDeviceAddress asAddress(VkDevice device, VkAccelerationStructureKHR as) {
  VkAccelerationStructureDeviceAddressInfoKHR ai{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_DEVICE_ADDRESS_INFO_KHR};
  ai.accelerationStructure = as;
  return vkGetAccelerationStructureDeviceAddressKHR(device, &ai);
}

AccelerationStructure createAs(VkDevice device, const Buffer& buffer, VkDeviceSize offset, VkDeviceSize size,
                               VkAccelerationStructureTypeKHR type) {
  VkAccelerationStructureCreateInfoKHR ci{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_CREATE_INFO_KHR};
  ci.buffer = buffer.handle;
  ci.offset = offset;
  ci.size = size;
  ci.type = type;
  VkAccelerationStructureKHR as;
  RTB_VK(vkCreateAccelerationStructureKHR(device, &ci, nullptr, &as));
  return AccelerationStructure(device, as);
}

void asBarrier(VkCommandBuffer cmd) {
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
  mb.dstAccessMask = VK_ACCESS_ACCELERATION_STRUCTURE_READ_BIT_KHR | VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR,
                       VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR, 0, 1, &mb, 0, nullptr, 0, nullptr);
}

constexpr VkBufferUsageFlags kAsUsage =
    VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_STORAGE_BIT_KHR | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;
constexpr VkBufferUsageFlags kScratchUsage =
    VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;

}  // namespace

SceneAccel::SceneAccel(Context& ctx, const Buffer& positions, const FlatScene& scene) {
  const VkDevice dev = ctx.device;
  const VkDeviceSize scratchAlign =
      std::max<VkDeviceSize>(ctx.asProps.minAccelerationStructureScratchOffsetAlignment, 1);
  constexpr VkDeviceSize kAsAlign = 256;  // required alignment of acceleration-structure offsets

  // One BLAS per non-empty mesh.
  struct Blas {
    std::uint32_t mesh;
    VkAccelerationStructureGeometryKHR geometry;
    VkAccelerationStructureBuildRangeInfoKHR range;
    VkDeviceSize offset, size, scratchOffset;
  };
  std::vector<Blas> blas;
  VkDeviceSize blasTotal = 0, scratchTotal = 0;
  const std::uint32_t meshCount = std::uint32_t(scene.meshFirstTri.size()) - 1;
  for (std::uint32_t m = 0; m < meshCount; ++m) {
    const std::uint32_t first = scene.meshFirstTri[m], count = scene.meshFirstTri[m + 1] - first;
    if (count == 0) continue;
    Blas b{};
    b.mesh = m;
    b.geometry.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR;
    b.geometry.geometryType = VK_GEOMETRY_TYPE_TRIANGLES_KHR;
    b.geometry.flags = VK_GEOMETRY_OPAQUE_BIT_KHR;
    auto& tri = b.geometry.geometry.triangles;
    tri.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_TRIANGLES_DATA_KHR;
    tri.vertexFormat = VK_FORMAT_R32G32B32_SFLOAT;
    tri.vertexData.deviceAddress = positions.address + VkDeviceAddress(first) * 3 * sizeof(glm::vec3);
    tri.vertexStride = sizeof(glm::vec3);
    tri.maxVertex = 3 * count - 1;
    tri.indexType = VK_INDEX_TYPE_NONE_KHR;
    b.range.primitiveCount = count;
    VkAccelerationStructureBuildGeometryInfoKHR gi{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
    gi.type = VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR;
    gi.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR |
               VK_BUILD_ACCELERATION_STRUCTURE_ALLOW_COMPACTION_BIT_KHR;
    gi.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
    gi.geometryCount = 1;
    gi.pGeometries = &b.geometry;
    VkAccelerationStructureBuildSizesInfoKHR sizes{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR};
    vkGetAccelerationStructureBuildSizesKHR(dev, VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, &gi,
                                            &b.range.primitiveCount, &sizes);
    b.offset = blasTotal;
    b.size = sizes.accelerationStructureSize;
    blasTotal = alignUp(blasTotal + b.size, kAsAlign);
    b.scratchOffset = scratchTotal;
    scratchTotal = alignUp(scratchTotal + sizes.buildScratchSize, scratchAlign);
    blas.push_back(b);
  }
  RTB_CHECK(!blas.empty());
  const std::uint32_t n = std::uint32_t(blas.size());
  m_stats.blasCount = n;
  m_stats.blasBytes = blasTotal;

  // Build every BLAS in one command, then read the compacted sizes.
  Buffer uncompacted =
      ctx.createBuffer(blasTotal, kAsUsage, MemoryKind::DeviceLocal, "bottom-level acceleration structures");
  Buffer scratch =
      ctx.createBuffer(scratchTotal + scratchAlign, kScratchUsage, MemoryKind::DeviceLocal, "BLAS build scratch");
  std::vector<AccelerationStructure> built;
  std::vector<VkAccelerationStructureKHR> builtHandles;
  for (const Blas& b : blas) {
    built.push_back(createAs(dev, uncompacted, b.offset, b.size, VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR));
    builtHandles.push_back(built.back());
  }
  std::vector<VkAccelerationStructureBuildGeometryInfoKHR> infos(n);
  std::vector<const VkAccelerationStructureBuildRangeInfoKHR*> ranges(n);
  const VkDeviceAddress scratchBase = alignUp(scratch.address, scratchAlign);
  for (std::uint32_t i = 0; i < n; ++i) {
    auto& gi = infos[i];
    gi = {VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
    gi.type = VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR;
    gi.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR |
               VK_BUILD_ACCELERATION_STRUCTURE_ALLOW_COMPACTION_BIT_KHR;
    gi.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
    gi.dstAccelerationStructure = builtHandles[i];
    gi.geometryCount = 1;
    gi.pGeometries = &blas[i].geometry;
    gi.scratchData.deviceAddress = scratchBase + blas[i].scratchOffset;
    ranges[i] = &blas[i].range;
  }
  VkQueryPoolCreateInfo tq{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  tq.queryType = VK_QUERY_TYPE_TIMESTAMP;
  tq.queryCount = 6;
  VkQueryPool tpool;
  RTB_VK(vkCreateQueryPool(dev, &tq, nullptr, &tpool));
  QueryPool timestamps(dev, tpool);
  VkQueryPoolCreateInfo cq{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  cq.queryType = VK_QUERY_TYPE_ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR;
  cq.queryCount = n;
  VkQueryPool cpool;
  RTB_VK(vkCreateQueryPool(dev, &cq, nullptr, &cpool));
  QueryPool compactedSizes(dev, cpool);

  ctx.submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdResetQueryPool(cmd, timestamps, 0, 6);
    vkCmdResetQueryPool(cmd, compactedSizes, 0, n);
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps, 0);
    vkCmdBuildAccelerationStructuresKHR(cmd, n, infos.data(), ranges.data());
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps, 1);
    asBarrier(cmd);
    vkCmdWriteAccelerationStructuresPropertiesKHR(
        cmd, n, builtHandles.data(), VK_QUERY_TYPE_ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR, compactedSizes, 0);
  });
  std::vector<VkDeviceSize> compact(n);
  RTB_VK(vkGetQueryPoolResults(dev, compactedSizes, 0, n, n * sizeof(VkDeviceSize), compact.data(),
                               sizeof(VkDeviceSize), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));

  // Compact into one buffer, then build the TLAS over the compacted BLASes.
  VkDeviceSize compactTotal = 0;
  std::vector<VkDeviceSize> compactOffset(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    if (compact[i] == 0 || compact[i] > blas[i].size) compact[i] = blas[i].size;  // no compaction
    compactOffset[i] = compactTotal;
    compactTotal = alignUp(compactTotal + compact[i], kAsAlign);
  }
  m_stats.compactedBytes = compactTotal;
  m_blasBuffer = ctx.createBuffer(compactTotal, kAsUsage, MemoryKind::DeviceLocal, "compacted BLASes");
  std::vector<VkAccelerationStructureInstanceKHR> instances(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    m_blas.push_back(
        createAs(dev, m_blasBuffer, compactOffset[i], compact[i], VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR));
    VkAccelerationStructureInstanceKHR& inst = instances[i];
    std::memset(&inst, 0, sizeof inst);
    inst.transform.matrix[0][0] = inst.transform.matrix[1][1] = inst.transform.matrix[2][2] = 1.0f;
    inst.instanceCustomIndex = blas[i].mesh;
    const bool caster = scene.materials[scene.meshMaterial[blas[i].mesh]].castsShadow;
    inst.mask = caster ? gpu::kMaskShadowCaster : gpu::kMaskOther;
    inst.instanceShaderBindingTableRecordOffset = 0;
    inst.flags = VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR | VK_GEOMETRY_INSTANCE_FORCE_OPAQUE_BIT_KHR;
    inst.accelerationStructureReference = asAddress(dev, m_blas.back());
  }
  m_instances = ctx.upload(
      instances.data(), instances.size() * sizeof(instances[0]),
      VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT,
      "TLAS instances");

  VkAccelerationStructureGeometryKHR tg{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
  tg.geometryType = VK_GEOMETRY_TYPE_INSTANCES_KHR;
  tg.geometry.instances.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_INSTANCES_DATA_KHR;
  tg.geometry.instances.arrayOfPointers = VK_FALSE;
  tg.geometry.instances.data.deviceAddress = m_instances.address;
  VkAccelerationStructureBuildGeometryInfoKHR tgi{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
  tgi.type = VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR;
  tgi.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR;
  tgi.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
  tgi.geometryCount = 1;
  tgi.pGeometries = &tg;
  VkAccelerationStructureBuildSizesInfoKHR tsizes{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR};
  vkGetAccelerationStructureBuildSizesKHR(dev, VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, &tgi, &n, &tsizes);
  m_tlasBuffer = ctx.createBuffer(tsizes.accelerationStructureSize, kAsUsage, MemoryKind::DeviceLocal, "TLAS");
  m_stats.tlasBytes = tsizes.accelerationStructureSize;
  m_tlas =
      createAs(dev, m_tlasBuffer, 0, tsizes.accelerationStructureSize, VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR);
  Buffer tscratch = ctx.createBuffer(tsizes.buildScratchSize + scratchAlign, kScratchUsage, MemoryKind::DeviceLocal,
                                     "TLAS build scratch");
  tgi.dstAccelerationStructure = m_tlas;
  tgi.scratchData.deviceAddress = alignUp(tscratch.address, scratchAlign);
  VkAccelerationStructureBuildRangeInfoKHR trange{};
  trange.primitiveCount = n;
  const VkAccelerationStructureBuildRangeInfoKHR* trangePtr = &trange;

  ctx.submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps, 2);
    for (std::uint32_t i = 0; i < n; ++i) {
      VkCopyAccelerationStructureInfoKHR copy{VK_STRUCTURE_TYPE_COPY_ACCELERATION_STRUCTURE_INFO_KHR};
      copy.src = builtHandles[i];
      copy.dst = m_blas[i];
      copy.mode = VK_COPY_ACCELERATION_STRUCTURE_MODE_COMPACT_KHR;
      vkCmdCopyAccelerationStructureKHR(cmd, &copy);
    }
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps, 3);
    asBarrier(cmd);
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps, 4);
    vkCmdBuildAccelerationStructuresKHR(cmd, 1, &tgi, &trangePtr);
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps, 5);
  });
  std::uint64_t ts[6];
  RTB_VK(vkGetQueryPoolResults(dev, timestamps, 0, 6, sizeof ts, ts, sizeof(std::uint64_t),
                               VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  m_stats.blasSeconds = ctx.ticksToSeconds(ts[0], ts[1]);
  m_stats.compactSeconds = ctx.ticksToSeconds(ts[2], ts[3]);
  m_stats.tlasSeconds = ctx.ticksToSeconds(ts[4], ts[5]);
}

}  // namespace rtb::vk
