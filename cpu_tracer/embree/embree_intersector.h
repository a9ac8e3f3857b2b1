// The shared integrator's intersector (see integrator.h) on Embree 3 BVHs: rtcIntersect1 for closest
// hits over all meshes, rtcOccluded1 for shadow rays against shadow casters only. One Embree geometry
// per mesh, attached with the mesh index as geometry ID, so (geomID, primID) maps back to the
// FlatScene triangle meshFirstTri[geomID] + primID. Float rays only (Embree has no double rays).
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include <embree3/rtcore.h>

#include "embree/embree_device.h"
#include "embree/embree_engine.h"  // EmbreeShadowMode
#include "integrator.h"

namespace rtb {

struct EmbreeBuildOptions {
  bool robust = false;  // RTC_SCENE_FLAG_ROBUST: no optimizations that lose accuracy
  RTCBuildQuality quality = RTC_BUILD_QUALITY_HIGH;
  EmbreeShadowMode shadows = EmbreeShadowMode::Auto;
};

struct EmbreeBuildStats {
  std::uint64_t triangles = 0, casterTriangles = 0;
  std::uint64_t bufferBytes = 0;  // vertex and index buffers Embree holds
  std::uint64_t bvhBytes = 0;     // both BVHs (Scene mode) after the build
  std::uint64_t peakBytes = 0;    // the most Embree held during the build
  bool masks = false;             // which shadow mode was used
  double seconds = 0;             // geometry upload + BVH builds
};

class EmbreeIntersector {
 public:
  using vec3r = glm::vec3;
  static constexpr bool kSpecularOutOfLine = true;  // fewer instructions (WhittedIntegrator::scatter)

  // Builds the BVHs; throws rtb::Error on an Embree error (e.g. RTC_ERROR_OUT_OF_MEMORY when the
  // device's memory limit is reached). `scene` must outlive the intersector.
  EmbreeIntersector(EmbreeDevice& device, const FlatScene& scene, const EmbreeBuildOptions& options);
  ~EmbreeIntersector();
  EmbreeIntersector(const EmbreeIntersector&) = delete;
  EmbreeIntersector& operator=(const EmbreeIntersector&) = delete;

  // A conservative estimate of the bytes Embree needs at its peak to build `scene` (buffers, BVHs
  // and builder temporaries), used to refuse scenes that cannot fit before any work starts.
  static std::uint64_t estimatePeakBytes(const FlatScene& scene, bool twoScenes);

  const EmbreeBuildStats& stats() const { return m_stats; }

  // Closest hit with t in (0, hit.t). Embree accepts t in (tnear, tfar]; tfar = the float below
  // hit.t makes the upper bound strict like the naive Moeller-Trumbore test (t > 0 && t < tMax).
  bool intersect(const vec3r& o, const vec3r& d, Hit<float>& hit) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    setRay(rh.ray, o, d, hit.t, kVisibleMask);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(m_scene, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    hit.t = rh.ray.tfar;
    hit.b1 = rh.hit.u;  // Embree's u, v weight vertices 1 and 2, as Hit's b1, b2 do
    hit.b2 = rh.hit.v;
    hit.tri = m_firstTri[rh.hit.geomID] + rh.hit.primID;
    return true;
  }

  // Any shadow caster with t in (0, tMax).
  bool occluded(const vec3r& o, const vec3r& d, float tMax) const {
    if (!m_shadowScene) return false;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray;
    setRay(ray, o, d, tMax, m_shadowMask);
    rtcOccluded1(m_shadowScene, &context, &ray);
    return ray.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
  }

  // For packet tracers (embree_packets.h): the scenes, the shadow rays' mask, the triangle index.
  static constexpr unsigned kVisibleMask = 1u, kCasterMask = 2u;
  RTCScene scene() const { return m_scene; }
  RTCScene shadowScene() const { return m_shadowScene; }
  unsigned shadowMask() const { return m_shadowMask; }
  std::uint32_t triangle(unsigned geomID, unsigned primID) const { return m_firstTri[geomID] + primID; }

  // std::nextafter(x, 0.0f) for x > 0 (FLT_MAX for +inf) without the libm call; x <= 0 unchanged.
  static float floatBelow(float x) {
    if (!(x > 0.0f)) return x;
    std::uint32_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    --bits;
    std::memcpy(&x, &bits, sizeof bits);
    return x;
  }

 private:
  void build(EmbreeDevice& device, const FlatScene& scene, const EmbreeBuildOptions& options);
  void release();

  static void setRay(RTCRay& r, const vec3r& o, const vec3r& d, float tMax, unsigned mask) {
    r.org_x = o.x, r.org_y = o.y, r.org_z = o.z, r.tnear = 0.0f;
    r.dir_x = d.x, r.dir_y = d.y, r.dir_z = d.z, r.time = 0.0f;
    r.tfar = floatBelow(tMax);
    r.mask = mask, r.id = 0, r.flags = 0;
  }

  RTCScene m_scene = nullptr;
  RTCScene m_shadowScene = nullptr;  // == m_scene with masks; null when nothing casts shadows
  unsigned m_shadowMask = 0xffffffffu;
  std::vector<std::uint32_t> m_firstTri;  // by geometry ID (= mesh index)
  EmbreeBuildStats m_stats;
};

}  // namespace rtb
