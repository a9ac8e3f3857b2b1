#include "accel.h"

#include <cstring>

#include "rtb/error.h"
#include "../common/shading/host_device.h"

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

constexpr VkDeviceSize kAsAlign = 256;  // required alignment of acceleration-structure offsets

QueryPool createQueryPool(VkDevice dev, VkQueryType type, std::uint32_t count) {
  VkQueryPoolCreateInfo ci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  ci.queryType = type;
  ci.queryCount = count;
  VkQueryPool pool;
  RTB_VK(vkCreateQueryPool(dev, &ci, nullptr, &pool));
  return QueryPool(dev, pool);
}

VkAccelerationStructureBuildGeometryInfoKHR blasBuildInfo(const VkAccelerationStructureGeometryKHR& geometry) {
  VkAccelerationStructureBuildGeometryInfoKHR gi{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
  gi.type = VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR;
  gi.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR |
             VK_BUILD_ACCELERATION_STRUCTURE_ALLOW_COMPACTION_BIT_KHR;
  gi.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
  gi.geometryCount = 1;
  gi.pGeometries = &geometry;
  return gi;
}

// One BLAS per non-empty mesh, with its place in the shared BLAS and scratch buffers.
struct Blas {
  std::uint32_t mesh;
  VkAccelerationStructureGeometryKHR geometry;
  VkAccelerationStructureBuildRangeInfoKHR range;
  VkDeviceSize offset, size, scratchOffset;
};
struct BlasPlan {
  std::vector<Blas> blas;
  VkDeviceSize blasTotal = 0, scratchTotal = 0;
};

BlasPlan planBlas(VkDevice dev, const Buffer& positions, const FlatScene& scene, VkDeviceSize scratchAlign) {
  BlasPlan plan;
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
    const VkAccelerationStructureBuildGeometryInfoKHR gi = blasBuildInfo(b.geometry);
    VkAccelerationStructureBuildSizesInfoKHR sizes{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR};
    vkGetAccelerationStructureBuildSizesKHR(dev, VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, &gi,
                                            &b.range.primitiveCount, &sizes);
    b.offset = plan.blasTotal;
    b.size = sizes.accelerationStructureSize;
    plan.blasTotal = alignUp(plan.blasTotal + b.size, kAsAlign);
    b.scratchOffset = plan.scratchTotal;
    plan.scratchTotal = alignUp(plan.scratchTotal + sizes.buildScratchSize, scratchAlign);
    plan.blas.push_back(b);
  }
  RTB_CHECK(!plan.blas.empty());
  return plan;
}

// The BLASes as first built (uncompacted), with the sizes they compact to.
struct BuiltBlas {
  Buffer buffer, scratch;
  std::vector<AccelerationStructure> as;
  std::vector<VkAccelerationStructureKHR> handles;
  std::vector<VkDeviceSize> compactedSize;
};

// Builds every BLAS in one command (timestamps 0 and 1), then reads the compacted sizes.
BuiltBlas buildBlas(Context& ctx, const BlasPlan& plan, VkDeviceSize scratchAlign, VkQueryPool timestamps) {
  const VkDevice dev = ctx.device;
  const std::uint32_t n = std::uint32_t(plan.blas.size());
  BuiltBlas built;
  built.buffer =
      ctx.createBuffer(plan.blasTotal, kAsUsage, MemoryKind::DeviceLocal, "bottom-level acceleration structures");
  built.scratch =
      ctx.createBuffer(plan.scratchTotal + scratchAlign, kScratchUsage, MemoryKind::DeviceLocal, "BLAS build scratch");
  for (const Blas& b : plan.blas) {
    built.as.push_back(createAs(dev, built.buffer, b.offset, b.size, VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR));
    built.handles.push_back(built.as.back());
  }
  std::vector<VkAccelerationStructureBuildGeometryInfoKHR> infos(n);
  std::vector<const VkAccelerationStructureBuildRangeInfoKHR*> ranges(n);
  const VkDeviceAddress scratchBase = alignUp(built.scratch.address, scratchAlign);
  for (std::uint32_t i = 0; i < n; ++i) {
    infos[i] = blasBuildInfo(plan.blas[i].geometry);
    infos[i].dstAccelerationStructure = built.handles[i];
    infos[i].scratchData.deviceAddress = scratchBase + plan.blas[i].scratchOffset;
    ranges[i] = &plan.blas[i].range;
  }
  QueryPool compactedSizes = createQueryPool(dev, VK_QUERY_TYPE_ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR, n);
  ctx.submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdResetQueryPool(cmd, timestamps, 0, 6);
    vkCmdResetQueryPool(cmd, compactedSizes, 0, n);
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps, 0);
    vkCmdBuildAccelerationStructuresKHR(cmd, n, infos.data(), ranges.data());
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps, 1);
    asBarrier(cmd);
    vkCmdWriteAccelerationStructuresPropertiesKHR(
        cmd, n, built.handles.data(), VK_QUERY_TYPE_ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR, compactedSizes, 0);
  });
  built.compactedSize.resize(n);
  RTB_VK(vkGetQueryPoolResults(dev, compactedSizes, 0, n, n * sizeof(VkDeviceSize), built.compactedSize.data(),
                               sizeof(VkDeviceSize), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  for (std::uint32_t i = 0; i < n; ++i)  // a size of 0 or above the original: no compaction
    if (built.compactedSize[i] == 0 || built.compactedSize[i] > plan.blas[i].size)
      built.compactedSize[i] = plan.blas[i].size;
  return built;
}

VkAccelerationStructureInstanceKHR instanceOf(const Blas& b, const FlatScene& scene, VkDeviceAddress blas) {
  VkAccelerationStructureInstanceKHR inst;
  std::memset(&inst, 0, sizeof inst);
  inst.transform.matrix[0][0] = inst.transform.matrix[1][1] = inst.transform.matrix[2][2] = 1.0f;
  inst.instanceCustomIndex = b.mesh;
  const bool caster = scene.materials[scene.meshMaterial[b.mesh]].castsShadow;
  inst.mask = caster ? gpu::kMaskShadowCaster : gpu::kMaskOther;
  inst.instanceShaderBindingTableRecordOffset = 0;
  inst.flags = VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR | VK_GEOMETRY_INSTANCE_FORCE_OPAQUE_BIT_KHR;
  inst.accelerationStructureReference = blas;
  return inst;
}

}  // namespace

SceneAccel::SceneAccel(Context& ctx, const Buffer& positions, const FlatScene& scene) {
  const VkDevice dev = ctx.device;
  const VkDeviceSize scratchAlign =
      std::max<VkDeviceSize>(ctx.asProps.minAccelerationStructureScratchOffsetAlignment, 1);
  const BlasPlan plan = planBlas(dev, positions, scene, scratchAlign);
  const std::uint32_t n = std::uint32_t(plan.blas.size());
  m_stats.blasCount = n;
  m_stats.blasBytes = plan.blasTotal;
  QueryPool timestamps = createQueryPool(dev, VK_QUERY_TYPE_TIMESTAMP, 6);
  const BuiltBlas built = buildBlas(ctx, plan, scratchAlign, timestamps);

  // Compact into one buffer, then build the TLAS over the compacted BLASes.
  VkDeviceSize compactTotal = 0;
  std::vector<VkDeviceSize> compactOffset(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    compactOffset[i] = compactTotal;
    compactTotal = alignUp(compactTotal + built.compactedSize[i], kAsAlign);
  }
  m_stats.compactedBytes = compactTotal;
  m_blasBuffer = ctx.createBuffer(compactTotal, kAsUsage, MemoryKind::DeviceLocal, "compacted BLASes");
  std::vector<VkAccelerationStructureInstanceKHR> instances(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    m_blas.push_back(createAs(dev, m_blasBuffer, compactOffset[i], built.compactedSize[i],
                              VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR));
    instances[i] = instanceOf(plan.blas[i], scene, asAddress(dev, m_blas.back()));
  }
  m_instances = ctx.upload(
      instances.data(), instances.size() * sizeof(instances[0]),
      VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT,
      "TLAS instances");
  compactAndBuildTlas(ctx, built.handles, scratchAlign, timestamps);
  std::uint64_t ts[6];
  RTB_VK(vkGetQueryPoolResults(dev, timestamps, 0, 6, sizeof ts, ts, sizeof(std::uint64_t),
                               VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  m_stats.blasSeconds = ctx.ticksToSeconds(ts[0], ts[1]);
  m_stats.compactSeconds = ctx.ticksToSeconds(ts[2], ts[3]);
  m_stats.tlasSeconds = ctx.ticksToSeconds(ts[4], ts[5]);
}

// Copies the uncompacted BLASes into m_blas (timestamps 2 and 3), then builds the TLAS over
// m_instances (4 and 5), in one command.
void SceneAccel::compactAndBuildTlas(Context& ctx, const std::vector<VkAccelerationStructureKHR>& uncompacted,
                                     VkDeviceSize scratchAlign, VkQueryPool timestamps) {
  const VkDevice dev = ctx.device;
  const std::uint32_t n = std::uint32_t(uncompacted.size());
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
      copy.src = uncompacted[i];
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
}

}  // namespace rtb::vk
