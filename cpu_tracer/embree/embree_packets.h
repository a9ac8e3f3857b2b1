// Packets of W = 4, 8 or 16 rays through one EmbreeIntersector's BVHs (rtcIntersect4/8/16,
// rtcOccluded4/8/16), with the single-ray path's bounds: t in (0, tMax), tfar the float below tMax.
// Embree traverses a packet with the same triangle test per ray as rtcIntersect1, so a packet's hits
// are bit for bit those of the single rays (EmbreePackets tests check it on every built-in scene).
#pragma once

#include <cstdint>

#include <embree3/rtcore.h>

#include "embree/embree_intersector.h"

namespace rtb {

template <int W>
struct EmbreePacketTypes;
template <>
struct EmbreePacketTypes<4> {
  using Ray = RTCRay4;
  using RayHit = RTCRayHit4;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect4(v, s, c, r); }
  static void occluded(const int* v, RTCScene s, RTCIntersectContext* c, Ray* r) { rtcOccluded4(v, s, c, r); }
};
template <>
struct EmbreePacketTypes<8> {
  using Ray = RTCRay8;
  using RayHit = RTCRayHit8;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect8(v, s, c, r); }
  static void occluded(const int* v, RTCScene s, RTCIntersectContext* c, Ray* r) { rtcOccluded8(v, s, c, r); }
};
template <>
struct EmbreePacketTypes<16> {
  using Ray = RTCRay16;
  using RayHit = RTCRayHit16;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect16(v, s, c, r); }
  static void occluded(const int* v, RTCScene s, RTCIntersectContext* c, Ray* r) { rtcOccluded16(v, s, c, r); }
};

// The widest packet this Embree build traces natively on this CPU (16, 8 or 4; 1 when none).
int nativePacketWidth(RTCDevice device);

template <int W>
class EmbreePacket {
 public:
  using T = EmbreePacketTypes<W>;

  // Lane l gets o, d, t in (0, tMax); lanes not set stay inactive.
  void set(int l, const glm::vec3& o, const glm::vec3& d, float tMax) {
    typename T::Ray& r = m_rh.ray;
    r.org_x[l] = o.x, r.org_y[l] = o.y, r.org_z[l] = o.z, r.tnear[l] = 0.0f;
    r.dir_x[l] = d.x, r.dir_y[l] = d.y, r.dir_z[l] = d.z, r.time[l] = 0.0f;
    r.tfar[l] = EmbreeIntersector::floatBelow(tMax);
    r.id[l] = 0, r.flags[l] = 0;
    m_rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
    m_rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
    m_valid[l] = -1;
  }
  void clear() {
    for (int l = 0; l < W; ++l) m_valid[l] = 0;
  }
  bool active(int l) const { return m_valid[l] != 0; }

  // Closest hits of the active lanes; then hit(l, h) reads lane l's.
  void intersect(const EmbreeIntersector& isect, bool coherent) {
    for (int l = 0; l < W; ++l) m_rh.ray.mask[l] = EmbreeIntersector::kVisibleMask;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    if (coherent) context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    T::intersect(m_valid, isect.scene(), &context, &m_rh);
  }
  bool hit(int l, const EmbreeIntersector& isect, Hit<float>& h) const {
    if (m_rh.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) return false;
    h.t = m_rh.ray.tfar[l];
    h.b1 = m_rh.hit.u[l];
    h.b2 = m_rh.hit.v[l];
    h.tri = isect.triangle(m_rh.hit.geomID[l], m_rh.hit.primID[l]);
    return true;
  }

  // Shadow queries of the active lanes against the shadow casters; then occluded(l) reads lane l's.
  void occlude(const EmbreeIntersector& isect, bool coherent) {
    if (!isect.shadowScene()) {
      m_none = true;
      return;
    }
    m_none = false;
    for (int l = 0; l < W; ++l) m_rh.ray.mask[l] = isect.shadowMask();
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    if (coherent) context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    T::occluded(m_valid, isect.shadowScene(), &context, &m_rh.ray);
  }
  bool occluded(int l) const { return !m_none && m_rh.ray.tfar[l] < 0.0f; }  // Embree: tfar = -inf on a hit

 private:
  alignas(64) typename T::RayHit m_rh;
  alignas(64) int m_valid[W] = {};
  bool m_none = false;
};

}  // namespace rtb
