// Brute-force intersector for the shared integrator: every triangle, closest hit; shadow queries
// test only shadow casters and stop at the first hit. Two triangle tests:
//  - Moeller-Trumbore ("Fast, Minimum Storage Ray/Triangle Intersection", JGT 1997), the lesson's;
//  - watertight (Woop, Benthin, Wald, "Watertight Ray/Triangle Intersection", JCGT 2(1), 2013):
//    edge functions in a ray-aligned shear space, so a ray through a shared edge or vertex hits at
//    least one of the triangles that share it (no leaks through closed meshes).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "integrator.h"

namespace rtb {

template <class Real, bool Watertight = false>
class NaiveIntersector {
 public:
  using vec3r = typename Shading<Real>::vec3r;

  // Per-ray constants of the watertight test: the dominant axis kz, the other two, the shear.
  struct Shear {
    int kx, ky, kz;
    Real sx, sy, sz;
  };
  static Shear shearFor(const vec3r& d) {
    const vec3r a = glm::abs(d);
    Shear s;
    s.kz = a.x > a.y ? (a.x > a.z ? 0 : 2) : (a.y > a.z ? 1 : 2);
    s.kx = (s.kz + 1) % 3;
    s.ky = (s.kx + 1) % 3;
    if (d[s.kz] < Real(0)) std::swap(s.kx, s.ky);  // keep the winding
    s.sx = d[s.kx] / d[s.kz];
    s.sy = d[s.ky] / d[s.kz];
    s.sz = Real(1) / d[s.kz];
    return s;
  }

  // Watertight test (JCGT 2013, section 4); barycentrics u, v of vertices 1 and 2.
  static bool hitWatertight(const vec3r& p0, const vec3r& p1, const vec3r& p2, const vec3r& o, const Shear& s,
                            Real tMax, Real& t, Real& u, Real& v) {
    const vec3r a = p0 - o, b = p1 - o, c = p2 - o;
    const Real ax = a[s.kx] - s.sx * a[s.kz], ay = a[s.ky] - s.sy * a[s.kz];
    const Real bx = b[s.kx] - s.sx * b[s.kz], by = b[s.ky] - s.sy * b[s.kz];
    const Real cx = c[s.kx] - s.sx * c[s.kz], cy = c[s.ky] - s.sy * c[s.kz];
    Real e0 = cx * by - cy * bx, e1 = ax * cy - ay * cx, e2 = bx * ay - by * ax;
    if constexpr (sizeof(Real) == 4) {
      if (e0 == 0 || e1 == 0 || e2 == 0) {  // on an edge in float: decide it in double
        e0 = Real(double(cx) * double(by) - double(cy) * double(bx));
        e1 = Real(double(ax) * double(cy) - double(ay) * double(cx));
        e2 = Real(double(bx) * double(ay) - double(by) * double(ax));
      }
    }
    if ((e0 < 0 || e1 < 0 || e2 < 0) && (e0 > 0 || e1 > 0 || e2 > 0)) return false;
    const Real det = e0 + e1 + e2;
    if (det == Real(0) || !(det == det)) return false;
    const Real az = s.sz * a[s.kz], bz = s.sz * b[s.kz], cz = s.sz * c[s.kz];
    const Real tScaled = e0 * az + e1 * bz + e2 * cz;
    const Real inv = Real(1) / det;
    t = tScaled * inv;
    u = e1 * inv;
    v = e2 * inv;
    return t > Real(0) && t < tMax;
  }

  struct Tri {
    vec3r v0, e1, e2;     // the watertight test rebuilds p1 = v0 + e1 exactly only for exact sums,
    std::uint32_t index;  // so it keeps the original vertices too
    vec3r p1, p2;
  };

  explicit NaiveIntersector(const FlatScene& scene) {
    const std::size_t n = scene.triangleCount();
    m_tris.reserve(n);
    for (std::uint32_t t = 0; t < n; ++t) {
      Tri tri{vec3r(scene.p[3 * t]),
              vec3r(scene.p[3 * t + 1]) - vec3r(scene.p[3 * t]),
              vec3r(scene.p[3 * t + 2]) - vec3r(scene.p[3 * t]),
              t,
              vec3r(scene.p[3 * t + 1]),
              vec3r(scene.p[3 * t + 2])};
      m_tris.push_back(tri);
      if (scene.castsShadow(t)) m_casters.push_back(tri);
    }
  }

  // Moeller-Trumbore: t in (0, tMax), barycentrics u, v of vertices 1 and 2.
  static bool hitTriangle(const vec3r& v0, const vec3r& e1, const vec3r& e2, const vec3r& o, const vec3r& d, Real tMax,
                          Real& t, Real& u, Real& v) {
    const vec3r pv = glm::cross(d, e2);
    const Real det = glm::dot(e1, pv);
    if (det == Real(0) || !(det == det)) return false;  // parallel, or degenerate triangle
    const Real inv = Real(1) / det;
    const vec3r tv = o - v0;
    u = glm::dot(tv, pv) * inv;
    if (u < Real(0) || u > Real(1)) return false;
    const vec3r qv = glm::cross(tv, e1);
    v = glm::dot(d, qv) * inv;
    if (v < Real(0) || u + v > Real(1)) return false;
    t = glm::dot(e2, qv) * inv;
    return t > Real(0) && t < tMax;
  }

  bool test(const Tri& tri, const vec3r& o, const vec3r& d, const Shear& s, Real tMax, Real& t, Real& u,
            Real& v) const {
    if constexpr (Watertight)
      return hitWatertight(tri.v0, tri.p1, tri.p2, o, s, tMax, t, u, v);
    else
      return hitTriangle(tri.v0, tri.e1, tri.e2, o, d, tMax, t, u, v);
  }

  bool intersect(const vec3r& o, const vec3r& d, Hit<Real>& hit) const {
    bool found = false;
    Real t, u, v;
    const Shear s = Watertight ? shearFor(d) : Shear{};
    for (const Tri& tri : m_tris) {
      if (test(tri, o, d, s, hit.t, t, u, v)) {
        hit.t = t, hit.b1 = u, hit.b2 = v, hit.tri = tri.index;
        found = true;
      }
    }
    return found;
  }

  bool occluded(const vec3r& o, const vec3r& d, Real tMax) const {
    Real t, u, v;
    const Shear s = Watertight ? shearFor(d) : Shear{};
    for (const Tri& tri : m_casters)
      if (test(tri, o, d, s, tMax, t, u, v)) return true;
    return false;
  }

 private:
  std::vector<Tri> m_tris, m_casters;
};

}  // namespace rtb
