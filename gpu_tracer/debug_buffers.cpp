#include "debug_buffers.h"

#include <cstring>

#include "rtb/error.h"
#include "../common/shading/host_device.h"

namespace rtb {

void DebugBuffers::prepare(vk::Context& ctx, std::uint64_t costPixels, std::uint32_t traceCapacity) {
  constexpr VkBufferUsageFlags usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  const VkDeviceSize costBytes = std::max<VkDeviceSize>(4, costPixels * sizeof(std::uint32_t));
  if (m_cost.size != costBytes) m_cost = ctx.createBuffer(costBytes, usage, vk::MemoryKind::HostVisible, "cost image");
  const VkDeviceSize traceBytes =
      gpu::kTraceHeaderBytes + std::max<VkDeviceSize>(1, traceCapacity) * sizeof(gpu::GpuRayRecord);
  if (m_trace.size != traceBytes)
    m_trace = ctx.createBuffer(traceBytes, usage, vk::MemoryKind::HostVisible, "trace buffer");
  m_capacity = traceCapacity;
  clear();
}

void DebugBuffers::clear() {
  std::memset(m_cost.mapped, 0, m_cost.size);
  std::memset(m_trace.mapped, 0, gpu::kTraceHeaderBytes);
}

std::vector<std::uint64_t> DebugBuffers::costRays(std::uint64_t pixels) const {
  RTB_CHECK(pixels * sizeof(std::uint32_t) <= m_cost.size);
  std::vector<std::uint32_t> c(pixels);
  std::memcpy(c.data(), m_cost.mapped, pixels * sizeof(std::uint32_t));
  return {c.begin(), c.end()};
}

std::uint32_t DebugBuffers::traceCount() const {
  std::uint32_t n;
  std::memcpy(&n, m_trace.mapped, sizeof n);
  return n;
}

std::vector<RayRecord> DebugBuffers::traceRecords() const {
  const std::uint32_t n = traceCount();
  RTB_CHECK(n <= m_capacity);
  std::vector<gpu::GpuRayRecord> g(n);
  std::memcpy(g.data(), static_cast<const char*>(m_trace.mapped) + gpu::kTraceHeaderBytes, n * sizeof(g[0]));
  std::vector<RayRecord> rays;
  for (const gpu::GpuRayRecord& x : g) {
    RayRecord r;
    r.sample = x.sampleIndex, r.kind = RayKind(x.kind), r.depth = x.depth;
    r.origin = glm::dvec3(x.origin), r.direction = glm::dvec3(x.direction);
    if (x.t >= 0) r.t = x.t;
    if (x.triangle != gpu::kNoTriangle) r.triangle = x.triangle, r.b1 = x.b1, r.b2 = x.b2;
    r.occluded = x.occluded != 0;
    r.weight = glm::dvec3(x.weight), r.contribution = glm::dvec3(x.contribution);
    rays.push_back(r);
  }
  linkRayTree(rays);
  return rays;
}

}  // namespace rtb
