#include "embree_rays.h"

#include <algorithm>

#include "integrator.h"
#include "rtb/error.h"

namespace rtb::bench {

const char* rayKindName(RayKind k) {
  switch (k) {
    case RayKind::Primary:
      return "primary";
    case RayKind::ShadowOfPrimary:
      return "shadow-primary";
    case RayKind::Reflection:
      return "reflection";
    case RayKind::Refraction:
      return "refraction";
    case RayKind::ShadowOfSecondary:
      return "shadow-secondary";
    case RayKind::Count:
      break;
  }
  return "?";
}

namespace {

// The integrator counts a query (rtb/render.h RayCounts) just before making it, so the counter
// that moved since the last query names the kind; a shadow query belongs to the last closest-hit
// query, the hit being shaded.
class RecordingIntersector {
 public:
  RecordingIntersector(const EmbreeIntersector& inner, const RayCounts& rays, DumpedRays& out)
      : m_inner(inner), m_rays(rays), m_out(out) {}

  bool intersect(const glm::vec3& o, const glm::vec3& d, Hit<float>& hit) const {
    RayKind k = RayKind::Primary;
    if (m_rays.reflection != m_seen.reflection) k = RayKind::Reflection;
    if (m_rays.refraction != m_seen.refraction) k = RayKind::Refraction;
    RTB_CHECK(m_rays.total() == m_seen.total() + 1);
    m_seen = m_rays;
    m_last = k;
    record(k, o, d, hit.t);
    return m_inner.intersect(o, d, hit);
  }

  bool occluded(const glm::vec3& o, const glm::vec3& d, float tMax) const {
    RTB_CHECK(m_rays.shadow == m_seen.shadow + 1);
    m_seen = m_rays;
    record(m_last == RayKind::Primary ? RayKind::ShadowOfPrimary : RayKind::ShadowOfSecondary, o, d, tMax);
    return m_inner.occluded(o, d, tMax);
  }

 private:
  void record(RayKind k, const glm::vec3& o, const glm::vec3& d, float tMax) const {
    RayList& l = m_out.kind[std::size_t(k)];
    l.o.push_back(o), l.d.push_back(d), l.tMax.push_back(tMax);
  }

  const EmbreeIntersector& m_inner;
  const RayCounts& m_rays;
  DumpedRays& m_out;
  mutable RayCounts m_seen;
  mutable RayKind m_last = RayKind::Primary;
};

}  // namespace

DumpedRays dumpRays(const FlatScene& scene, const EmbreeIntersector& isect, const RenderSettings& s) {
  DumpedRays out;
  RayCounts rays;
  const RecordingIntersector rec(isect, rays, out);
  const WhittedIntegrator<float, RecordingIntersector> integ(scene, rec, s);
  constexpr std::uint32_t kTile = 16, kBlock = 4;
  for (std::uint32_t ty = 0; ty < s.height; ty += kTile)
    for (std::uint32_t tx = 0; tx < s.width; tx += kTile)
      for (std::uint32_t by = ty; by < std::min(ty + kTile, s.height); by += kBlock)
        for (std::uint32_t bx = tx; bx < std::min(tx + kTile, s.width); bx += kBlock)
          for (std::uint32_t j = by; j < std::min(by + kBlock, s.height); ++j)
            for (std::uint32_t i = bx; i < std::min(bx + kBlock, s.width); ++i) integ.renderPixel(i, j, rays);
  out.counts = rays;
  RTB_CHECK(out.of(RayKind::Primary).size() == rays.primary);
  RTB_CHECK(out.of(RayKind::ShadowOfPrimary).size() + out.of(RayKind::ShadowOfSecondary).size() == rays.shadow);
  return out;
}

}  // namespace rtb::bench
