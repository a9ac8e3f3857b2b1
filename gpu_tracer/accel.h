// Acceleration structures for a FlatScene: one BLAS per mesh (opaque, non-indexed triangles read
// straight from the position buffer, compacted), one TLAS whose instances carry the mesh index as
// custom index and a mask telling shadow casters (kMaskShadowCaster) from the rest (kMaskOther).
#pragma once

#include <cstdint>
#include <vector>

#include "rtb/scene.h"
#include "vk_context.h"

namespace rtb::vk {

struct AccelStats {
  double blasSeconds = 0, compactSeconds = 0, tlasSeconds = 0;  // GPU time, timestamp queries
  std::uint64_t blasBytes = 0, compactedBytes = 0, tlasBytes = 0;
  std::uint32_t blasCount = 0;
  double totalSeconds() const { return blasSeconds + compactSeconds + tlasSeconds; }
};

class SceneAccel {
 public:
  // positions: the scene's vertex buffer (3 vec3 per triangle, created with device-address and
  // build-input usage). Throws rtb::Error on device failure or when out of memory.
  SceneAccel(Context& ctx, const Buffer& positions, const FlatScene& scene);
  VkAccelerationStructureKHR tlas() const { return m_tlas; }
  const AccelStats& stats() const { return m_stats; }

 private:
  void compactAndBuildTlas(Context& ctx, const std::vector<VkAccelerationStructureKHR>& uncompacted,
                           VkDeviceSize scratchAlign, VkQueryPool timestamps);

  Buffer m_blasBuffer, m_tlasBuffer, m_instances;
  std::vector<AccelerationStructure> m_blas;
  AccelerationStructure m_tlas;
  AccelStats m_stats;
};

}  // namespace rtb::vk
