// The Vulkan engine's debug outputs: the trace buffer of --trace-pixel and the per-pixel ray counts
// of --cost-image (common/shading/host_device.h). Host-visible, read in place after the submit's fence; a
// render that asks for neither binds 4-byte stubs, which the specialized shaders never touch.
#pragma once

#include <cstdint>
#include <vector>

#include "rtb/ray_record.h"
#include "vk_context.h"

namespace rtb {

class DebugBuffers {
 public:
  // Sizes the buffers: `costPixels` counters (0: a stub) and `traceCapacity` records (0: a stub).
  void prepare(vk::Context& ctx, std::uint64_t costPixels, std::uint32_t traceCapacity);
  const vk::Buffer& trace() const { return m_trace; }
  const vk::Buffer& cost() const { return m_cost; }
  // Zeroes the counters and the trace count (in place: the buffers are host-visible, and nothing
  // runs on the device between submits).
  void clear();
  std::vector<std::uint64_t> costRays(std::uint64_t pixels) const;
  // The rays the traced pixel traced (the shader counts beyond the capacity it writes).
  std::uint32_t traceCount() const;
  // The records in canonical order, parents linked (rtb/ray_record.h); needs traceCount() <= capacity.
  std::vector<RayRecord> traceRecords() const;

 private:
  vk::Buffer m_trace, m_cost;
  std::uint32_t m_capacity = 0;
};

}  // namespace rtb
