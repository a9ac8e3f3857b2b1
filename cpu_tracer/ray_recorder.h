// What the CPU integrator writes when it traces one pixel for --trace-pixel: RayRecords
// (rtb/ray_record.h) in the order it traces them, each ray's weight from its parent's, each
// contribution added as the ray's shading finds it. Only WhittedIntegrator<..., Record = true>
// calls it, so a normal render has no trace of it (RecordScope<false> is empty).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <glm/glm.hpp>

#include "rtb/error.h"
#include "rtb/ray_record.h"

namespace rtb {

class RayTreeRecorder {
 public:
  std::vector<RayRecord> records;

  RayTreeRecorder() : m_limit(rayRecordLimit()) {}

  void startSample(std::uint32_t k) {
    RTB_CHECK(m_open.empty());
    m_sample = k;
    m_factor = glm::dvec3(1);
  }
  // A child ray's weight is its parent's times this factor (a tint, kr or 1 - kr), set just before
  // the child's trace() call.
  void setChildFactor(const glm::dvec3& f) { m_factor = f; }

  // Opens the record of a ray about to be traced; returns its position.
  std::size_t begin(RayKind kind, std::uint32_t depth, const glm::dvec3& o, const glm::dvec3& d) {
    room();
    RayRecord r;
    r.sample = m_sample, r.kind = kind, r.depth = depth, r.origin = o, r.direction = d;
    r.weight = (m_open.empty() ? glm::dvec3(1) : records[m_open.back()].weight) * m_factor;
    m_factor = glm::dvec3(1);
    records.push_back(r);
    m_open.push_back(records.size() - 1);
    return records.size() - 1;
  }
  void end() { m_open.pop_back(); }

  void hit(std::size_t r, double t, std::uint32_t tri, double b1, double b2) {
    records[r].t = t, records[r].triangle = tri, records[r].b1 = b1, records[r].b2 = b2;
  }
  // Radiance the open ray adds directly: its weight times `radiance`.
  void add(const glm::dvec3& radiance) {
    RayRecord& r = records[m_open.back()];
    r.contribution += r.weight * radiance;
  }
  // A child beyond max depth is not traced: its background counts for the open ray (its parent).
  void untraced(const glm::dvec3& background) {
    add(m_factor * background);
    m_factor = glm::dvec3(1);
  }
  // A shadow query of the open ray; `radiance` is what it lets through (0 when occluded).
  void shadow(const glm::dvec3& o, const glm::dvec3& d, std::optional<double> tMax, bool occluded,
              const glm::dvec3& radiance) {
    room();
    const RayRecord& parent = records[m_open.back()];
    RayRecord r;
    r.sample = m_sample, r.kind = RayKind::Shadow, r.depth = parent.depth, r.origin = o, r.direction = d;
    r.t = tMax, r.occluded = occluded, r.weight = parent.weight, r.contribution = parent.weight * radiance;
    records.push_back(r);
  }

 private:
  // The unwinding this throw starts ends every open RecordScope, as a normal return would.
  void room() const {
    if (m_limit && records.size() >= m_limit) rayRecordLimitExceeded(m_limit);
  }
  std::uint64_t m_limit = 0;        // rayRecordLimit() when recording started; 0: none
  std::vector<std::size_t> m_open;  // the rays whose trace() is running, innermost last
  glm::dvec3 m_factor{1};
  std::uint32_t m_sample = 0;
};

// Opens a record for the duration of one trace() call when recording; nothing otherwise.
template <bool Record>
struct RecordScope {
  template <class V>
  RecordScope(RayTreeRecorder*, RayKind, std::uint32_t, const V&, const V&) {}
  static constexpr std::size_t index = 0;
};
template <>
struct RecordScope<true> {
  template <class V>
  RecordScope(RayTreeRecorder* rec, RayKind kind, std::uint32_t depth, const V& o, const V& d)
      : m_rec(rec), index(rec->begin(kind, depth, glm::dvec3(o), glm::dvec3(d))) {}
  ~RecordScope() { m_rec->end(); }
  RecordScope(const RecordScope&) = delete;
  RecordScope& operator=(const RecordScope&) = delete;
  RayTreeRecorder* m_rec;
  std::size_t index;
};

}  // namespace rtb
