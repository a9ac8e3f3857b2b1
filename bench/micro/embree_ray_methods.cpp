#include "embree_ray_methods.h"

#include <cstring>
#include <memory>
#include <vector>

#include "embree/embree_packets.h"

namespace rtb::bench {

const char* methodName(Method m) {
  switch (m) {
    case Method::Single:
      return "single";
    case Method::Packet4:
      return "packet4";
    case Method::Packet8:
      return "packet8";
    case Method::Packet16:
      return "packet16";
    case Method::Stream1M:
      return "stream1M";
    case Method::StreamNp:
      return "streamNp";
    case Method::Count:
      break;
  }
  return "?";
}

namespace {

constexpr std::size_t kStream = 256;

std::uint32_t bits(float x) {
  std::uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

// One ray's answer mixed with its index: the sum over rays does not depend on the order traced.
std::uint64_t digest(std::size_t index, bool hit, std::uint32_t tri, float t, float u, float v) {
  if (!hit) return 0;
  std::uint64_t h = (std::uint64_t(index) + 1) * 0x9E3779B97F4A7C15ull;
  for (std::uint32_t w : {tri, bits(t), bits(u), bits(v)}) h = (h ^ w) * 0x100000001B3ull;
  return h;
}

RTCIntersectContext context(bool coherent) {
  RTCIntersectContext c;
  rtcInitIntersectContext(&c);
  if (coherent) c.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  return c;
}

void setRay(RTCRay& r, const RayList& rays, std::size_t k, unsigned mask) {
  r.org_x = rays.o[k].x, r.org_y = rays.o[k].y, r.org_z = rays.o[k].z, r.tnear = 0.0f;
  r.dir_x = rays.d[k].x, r.dir_y = rays.d[k].y, r.dir_z = rays.d[k].z, r.time = 0.0f;
  r.tfar = EmbreeIntersector::floatBelow(rays.tMax[k]);
  r.mask = mask, r.id = 0, r.flags = 0;
}

template <int W>
std::uint64_t tracePackets(const EmbreeIntersector& isect, const RayList& rays, std::size_t begin, std::size_t end,
                           bool shadow, bool coherent) {
  std::uint64_t sum = 0;
  EmbreePacket<W> p;
  for (std::size_t b = begin; b < end; b += W) {
    p.clear();
    const int n = int(std::min<std::size_t>(W, end - b));
    for (int l = 0; l < n; ++l) p.set(l, rays.o[b + l], rays.d[b + l], rays.tMax[b + l]);
    if (shadow) {
      p.occlude(isect, coherent);
      for (int l = 0; l < n; ++l) sum += digest(b + l, p.occluded(l), 0, 0, 0, 0);
    } else {
      p.intersect(isect, coherent);
      for (int l = 0; l < n; ++l) {
        Hit<float> h;
        const bool hit = p.hit(l, isect, h);
        sum += digest(b + l, hit, h.tri, h.t, h.b1, h.b2);
      }
    }
  }
  return sum;
}

// Component arrays for rtcIntersectNp / rtcOccludedNp.
struct SoA {
  float ox[kStream], oy[kStream], oz[kStream], tn[kStream], dx[kStream], dy[kStream], dz[kStream], tm[kStream],
      tf[kStream], ngx[kStream], ngy[kStream], ngz[kStream], u[kStream], v[kStream];
  unsigned mask[kStream], id[kStream], flags[kStream], prim[kStream], geom[kStream], inst[kStream];
  RTCRayHitNp np() {
    RTCRayHitNp r;
    r.ray = {ox, oy, oz, tn, dx, dy, dz, tm, tf, mask, id, flags};
    r.hit.Ng_x = ngx, r.hit.Ng_y = ngy, r.hit.Ng_z = ngz, r.hit.u = u, r.hit.v = v;
    r.hit.primID = prim, r.hit.geomID = geom, r.hit.instID[0] = inst;
    return r;
  }
};

}  // namespace

std::uint64_t traceRays(const EmbreeIntersector& isect, const RayList& rays, std::size_t begin, std::size_t end,
                        bool shadow, Method method, bool coherent) {
  RTCScene scene = shadow ? isect.shadowScene() : isect.scene();
  const unsigned mask = shadow ? isect.shadowMask() : EmbreeIntersector::kVisibleMask;
  if (!scene) return 0;
  std::uint64_t sum = 0;
  switch (method) {
    case Method::Packet4:
      return tracePackets<4>(isect, rays, begin, end, shadow, coherent);
    case Method::Packet8:
      return tracePackets<8>(isect, rays, begin, end, shadow, coherent);
    case Method::Packet16:
      return tracePackets<16>(isect, rays, begin, end, shadow, coherent);
    case Method::Single: {
      RTCIntersectContext c = context(coherent);
      for (std::size_t k = begin; k < end; ++k) {
        RTCRayHit rh;
        setRay(rh.ray, rays, k, mask);
        if (shadow) {
          rtcOccluded1(scene, &c, &rh.ray);
          sum += digest(k, rh.ray.tfar < 0.0f, 0, 0, 0, 0);
        } else {
          rh.hit.geomID = rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
          rtcIntersect1(scene, &c, &rh);
          const bool hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
          sum +=
              digest(k, hit, hit ? isect.triangle(rh.hit.geomID, rh.hit.primID) : 0, rh.ray.tfar, rh.hit.u, rh.hit.v);
        }
      }
      return sum;
    }
    case Method::Stream1M: {
      std::vector<RTCRayHit> rh(kStream);
      for (std::size_t b = begin; b < end; b += kStream) {
        const std::size_t n = std::min(kStream, end - b);
        for (std::size_t l = 0; l < n; ++l) {
          setRay(rh[l].ray, rays, b + l, mask);
          rh[l].hit.geomID = rh[l].hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        }
        RTCIntersectContext c = context(coherent);
        if (shadow) {
          rtcOccluded1M(scene, &c, &rh[0].ray, unsigned(n), sizeof(RTCRayHit));
          for (std::size_t l = 0; l < n; ++l) sum += digest(b + l, rh[l].ray.tfar < 0.0f, 0, 0, 0, 0);
        } else {
          rtcIntersect1M(scene, &c, rh.data(), unsigned(n), sizeof(RTCRayHit));
          for (std::size_t l = 0; l < n; ++l) {
            const bool hit = rh[l].hit.geomID != RTC_INVALID_GEOMETRY_ID;
            sum += digest(b + l, hit, hit ? isect.triangle(rh[l].hit.geomID, rh[l].hit.primID) : 0, rh[l].ray.tfar,
                          rh[l].hit.u, rh[l].hit.v);
          }
        }
      }
      return sum;
    }
    case Method::StreamNp: {
      auto s = std::make_unique<SoA>();
      for (std::size_t b = begin; b < end; b += kStream) {
        const std::size_t n = std::min(kStream, end - b);
        for (std::size_t l = 0; l < n; ++l) {
          const glm::vec3 &o = rays.o[b + l], &d = rays.d[b + l];
          s->ox[l] = o.x, s->oy[l] = o.y, s->oz[l] = o.z, s->tn[l] = 0.0f;
          s->dx[l] = d.x, s->dy[l] = d.y, s->dz[l] = d.z, s->tm[l] = 0.0f;
          s->tf[l] = EmbreeIntersector::floatBelow(rays.tMax[b + l]);
          s->mask[l] = mask, s->id[l] = 0, s->flags[l] = 0;
          s->geom[l] = s->inst[l] = RTC_INVALID_GEOMETRY_ID;
        }
        RTCIntersectContext c = context(coherent);
        RTCRayHitNp np = s->np();
        if (shadow) {
          rtcOccludedNp(scene, &c, &np.ray, unsigned(n));
          for (std::size_t l = 0; l < n; ++l) sum += digest(b + l, s->tf[l] < 0.0f, 0, 0, 0, 0);
        } else {
          rtcIntersectNp(scene, &c, &np, unsigned(n));
          for (std::size_t l = 0; l < n; ++l) {
            const bool hit = s->geom[l] != RTC_INVALID_GEOMETRY_ID;
            sum += digest(b + l, hit, hit ? isect.triangle(s->geom[l], s->prim[l]) : 0, s->tf[l], s->u[l], s->v[l]);
          }
        }
      }
      return sum;
    }
    case Method::Count:
      break;
  }
  return sum;
}

}  // namespace rtb::bench
