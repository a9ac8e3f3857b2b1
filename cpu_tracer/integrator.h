// The Whitted integrator of DESIGN §2, written once for every CPU engine: templated on the real
// type (float, or double for the reference) and on an intersector, so the naive and the Embree
// engines differ only in how they find hits and in how they schedule pixels.
//
// An Intersector provides, for rays in world space with t in (0, tMax):
//   bool intersect(const vec3r& o, const vec3r& d, Hit<Real>& hit) const;   // closest hit, any mesh
//   bool occluded(const vec3r& o, const vec3r& d, Real tMax) const;         // any shadow caster
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "rtb/render.h"
#include "rtb/scene.h"
#include "rtb/shading.h"
#include "ray_recorder.h"

namespace rtb {

// CPU template specialization, the counterpart of the Vulkan engine's specialization constants:
// an integrator instantiated without a feature keeps no code for it (the branches are compile-time
// constants, so the optimizer drops them). A scene's variant is the smallest compiled one that
// covers every feature it uses (featureVariant), so the image and the ray counts never change;
// EngineOptions::specialize = false takes the full variant. Measured in
// results/cpu-2core/stability (instructions by callgrind, timings too noisy on 2 shared cores): it
// buys little on CPUs (render instructions full/specialized: Embree still-life 1.17x, every other
// CPU case within 1.2%), unlike the Vulkan constants on lavapipe (1.15-1.25x in time).
namespace features {
inline constexpr unsigned kMirror = 1, kDielectric = 2, kLights = 4, kStripes = 8;
inline constexpr unsigned kAll = kMirror | kDielectric | kLights | kStripes;
inline constexpr unsigned kDiffuseOnly = kLights | kStripes;          // e.g. still-life
inline constexpr unsigned kNoDielectric = kMirror | kLights | kStripes;  // e.g. mirror-box
}  // namespace features

inline unsigned sceneFeatureBits(const SceneFeatures& f) {
  using namespace features;
  return (f.mirror ? kMirror : 0u) | (f.dielectric ? kDielectric : 0u) | (f.lights() ? kLights : 0u) |
         (f.stripes ? kStripes : 0u);
}

// The compiled variant for a scene: the first of kDiffuseOnly, kNoDielectric, kAll holding all its bits.
inline unsigned featureVariant(const SceneFeatures& f, bool specialize) {
  using namespace features;
  const unsigned need = sceneFeatureBits(f);
  if (!specialize) return kAll;
  for (unsigned v : {kDiffuseOnly, kNoDielectric})
    if ((need & ~v) == 0) return v;
  return kAll;
}

// Calls fn(std::integral_constant<unsigned, V>{}) for the compiled variant V == variant.
template <class Fn>
decltype(auto) withFeatureVariant(unsigned variant, Fn&& fn) {
  using namespace features;
  switch (variant) {
    case kDiffuseOnly: return fn(std::integral_constant<unsigned, kDiffuseOnly>{});
    case kNoDielectric: return fn(std::integral_constant<unsigned, kNoDielectric>{});
    default: return fn(std::integral_constant<unsigned, kAll>{});
  }
}

template <class Real>
struct Hit {
  Real t = std::numeric_limits<Real>::infinity();
  std::uint32_t tri = 0;
  Real b1 = 0, b2 = 0;  // barycentric weights of vertices 1 and 2
};

// Record = true (--trace-pixel only) writes every ray into a RayTreeRecorder; the rendering
// instantiations have Record = false and compile none of it.
template <class Real, class Intersector, unsigned Features = features::kAll, bool Record = false>
class WhittedIntegrator {
 public:
  using S = Shading<Real>;
  using vec2r = typename S::vec2r;
  using vec3r = typename S::vec3r;

  WhittedIntegrator(const FlatScene& scene, const Intersector& isect, const RenderSettings& settings,
                    float minWeight = 0.0f, RayTreeRecorder* recorder = nullptr)
      : m_scene(scene), m_isect(isect), m_settings(settings), m_minWeight(minWeight), m_rec(recorder) {
    RTB_CHECK(Record == (recorder != nullptr));
    m_tanHalfFov = Real(std::tan(double(scene.fovDeg) * 3.14159265358979323846 / 360.0));
    m_aspect = Real(settings.width) / Real(settings.height);
    m_background = vec3r(scene.background);
  }

  // Sample k of pixel (i, j): trace(o, d, 0) of its camera ray.
  vec3r sampleRadiance(std::uint32_t i, std::uint32_t j, std::uint32_t k, RayCounts& rays) const {
    const std::uint32_t pixel = j * m_settings.width + i;
    vec2 off = sampleOffset(pixel, k, m_settings.seed, m_settings.spp);
    vec3r c = S::cameraSpaceDir(i, j, off, m_settings.width, m_settings.height, m_tanHalfFov, m_aspect);
    vec3r d = S::primaryDir(c, vec3r(m_scene.camRight), vec3r(m_scene.camUp), vec3r(m_scene.camBack));
    return trace(vec3r(m_scene.camPos), d, 0, RayKind::Primary, Real(1), rays);
  }

  // Adds samples [k0, k1) of pixel (i, j) to sum in order, so that passes over consecutive ranges
  // add the same values in the same order as one loop over all spp (sample_passes.h relies on it).
  void accumulatePixel(std::uint32_t i, std::uint32_t j, std::uint32_t k0, std::uint32_t k1, vec3r& sum,
                       RayCounts& rays) const {
    for (std::uint32_t k = k0; k < k1; ++k) sum += sampleRadiance(i, j, k, rays);
  }

  // The mean of the pixel's spp samples (box filter), accumulating the rays it traced.
  glm::vec3 renderPixel(std::uint32_t i, std::uint32_t j, RayCounts& rays) const {
    vec3r sum(0);
    accumulatePixel(i, j, 0, m_settings.spp, sum, rays);
    return glm::vec3(sum / Real(m_settings.spp));
  }

  // Adds samples [k0, k1) of every pixel of the rectangle to sums (row-major, width wide); with a
  // cost image (sized for the whole image), also adds each pixel's rays and time (--cost-image).
  void accumulateRect(std::uint32_t colBegin, std::uint32_t colEnd, std::uint32_t rowBegin, std::uint32_t rowEnd,
                      std::uint32_t k0, std::uint32_t k1, vec3r* sums, RayCounts& rays,
                      CostImage* cost = nullptr) const {
    if (cost) return accumulateRectCosted(colBegin, colEnd, rowBegin, rowEnd, k0, k1, sums, rays, *cost);
    for (std::uint32_t j = rowBegin; j < rowEnd; ++j)
      for (std::uint32_t i = colBegin; i < colEnd; ++i)
        accumulatePixel(i, j, k0, k1, sums[std::size_t(j) * m_settings.width + i], rays);
  }

  // Renders rows [rowBegin, rowEnd) and columns [colBegin, colEnd) into image; with a cost image
  // (sized for the whole image), also each pixel's rays and time (--cost-image).
  void renderRect(std::uint32_t colBegin, std::uint32_t colEnd, std::uint32_t rowBegin,
                  std::uint32_t rowEnd, Image& image, RayCounts& rays, CostImage* cost = nullptr) const {
    if (cost) return renderRectCosted(colBegin, colEnd, rowBegin, rowEnd, image, rays, *cost);
    for (std::uint32_t j = rowBegin; j < rowEnd; ++j)
      for (std::uint32_t i = colBegin; i < colEnd; ++i) image.set(i, j, renderPixel(i, j, rays));
  }

 private:
  // Out of line, so the clock reads stay out of the plain loop.
  // Out of line, so that the clock reads stay out of the plain loop (the cost image's overhead is
  // paid only when asked for).
  [[gnu::noinline]] void accumulateRectCosted(std::uint32_t colBegin, std::uint32_t colEnd, std::uint32_t rowBegin,
                                              std::uint32_t rowEnd, std::uint32_t k0, std::uint32_t k1, vec3r* sums,
                                              RayCounts& rays, CostImage& cost) const {
    using Clock = std::chrono::steady_clock;
    for (std::uint32_t j = rowBegin; j < rowEnd; ++j)
      for (std::uint32_t i = colBegin; i < colEnd; ++i) {
        const std::size_t p = std::size_t(j) * m_settings.width + i;
        const std::uint64_t before = rays.total();
        const auto t0 = Clock::now();
        accumulatePixel(i, j, k0, k1, sums[p], rays);
        cost.seconds[p] += std::chrono::duration<float>(Clock::now() - t0).count();
        cost.rays[p] += rays.total() - before;
      }
  }

  [[gnu::noinline]] void renderRectCosted(std::uint32_t colBegin, std::uint32_t colEnd, std::uint32_t rowBegin,
                                          std::uint32_t rowEnd, Image& image, RayCounts& rays, CostImage& cost) const {
    using Clock = std::chrono::steady_clock;
    for (std::uint32_t j = rowBegin; j < rowEnd; ++j)
      for (std::uint32_t i = colBegin; i < colEnd; ++i) {
        const std::uint64_t before = rays.total();
        const auto t0 = Clock::now();
        image.set(i, j, renderPixel(i, j, rays));
        const std::size_t p = std::size_t(j) * m_settings.width + i;
        cost.seconds[p] = std::chrono::duration<float>(Clock::now() - t0).count();
        cost.rays[p] = rays.total() - before;
      }
  }

  static void count(RayKind kind, RayCounts& rays) {
    switch (kind) {
      case RayKind::Primary: ++rays.primary; break;
      case RayKind::Reflection: ++rays.reflection; break;
      case RayKind::Refraction: ++rays.refraction; break;
      default: break;  // shadow rays are counted where they are cast
    }
  }

  // Origin for a new ray leaving the surface at p towards `dir`. bias mode: p + n*bias*side, with
  // the side chosen by the caller per DESIGN §2; robust mode: ULP offset along the geometric normal
  // turned towards dir.
  vec3r spawn(const vec3r& p, const vec3r& n, Real side, const vec3r& ng, const vec3r& dir) const {
    if (m_settings.offset == OffsetMode::Robust) return S::offsetRobust(p, dot(ng, dir) < Real(0) ? -ng : ng);
    return S::offsetBias(p, n, side, Real(m_settings.bias));
  }

  // Out of line in every variant: the recursive ones cannot inline it anyway, and in the
  // diffuse-only one (nothing recurses) inlining it whole into the pixel loop made the compiler
  // build the naive intersector's loop around the pixel loop's registers: 14% more instructions per
  // ray on still-life (callgrind), the "specialized is slower" of results/cpu-2core/stability.
  [[gnu::noinline]] vec3r trace(const vec3r& o, const vec3r& d, std::uint32_t depth, RayKind kind, Real weight,
                                RayCounts& rays) const {
    if (depth > m_settings.maxDepth) {
      if constexpr (Record) m_rec->untraced(glm::dvec3(m_background));
      return m_background;
    }
    count(kind, rays);
    [[maybe_unused]] const RecordScope<Record> scope(m_rec, kind, depth, o, d);
    Hit<Real> hit;
    if (!m_isect.intersect(o, d, hit)) {
      if constexpr (Record) m_rec->add(glm::dvec3(m_background));
      return m_background;
    }
    if constexpr (Record) m_rec->hit(scope.index, hit.t, hit.tri, hit.b1, hit.b2);

    const std::uint32_t t3 = hit.tri * 3;
    const vec3r p0(m_scene.p[t3]), p1(m_scene.p[t3 + 1]), p2(m_scene.p[t3 + 2]);
    const vec3r ng = normalize(cross(p1 - p0, p2 - p0));
    const vec3r p = m_settings.offset == OffsetMode::Robust ? S::interpolate3(p0, p1, p2, hit.b1, hit.b2)
                                                            : o + d * hit.t;
    const vec3r n = normalize(S::interpolate3(vec3r(m_scene.n[t3]), vec3r(m_scene.n[t3 + 1]),
                                              vec3r(m_scene.n[t3 + 2]), hit.b1, hit.b2));
    const Material& m = m_scene.materialOf(hit.tri);

    switch (m.type) {
      case MaterialType::Diffuse: {
        vec3r albedo(m.albedo);
        if ((Features & features::kStripes) != 0 && m.pattern == Pattern::Stripes) {
          const vec2r uv = S::interpolate2(vec2r(m_scene.uv[t3]), vec2r(m_scene.uv[t3 + 1]),
                                           vec2r(m_scene.uv[t3 + 2]), hit.b1, hit.b2);
          const glm::vec2 cs = stripeCosSin(m);
          albedo *= S::stripes(uv, Real(cs.x), Real(cs.y), Real(m.stripeScale));
        }
        vec3r sum(0);
        if constexpr ((Features & features::kLights) == 0) return sum;
        for (const Light& light : m_scene.lights) {
          vec3r travel, e = vec3r(light.color) * Real(light.intensity);
          Real tMax = std::numeric_limits<Real>::infinity();
          if (light.type == LightType::Distant) {
            travel = vec3r(light.direction);
          } else {
            vec3r toP = p - vec3r(light.position);
            Real dist2 = dot(toP, toP);
            tMax = std::sqrt(dist2);
            travel = toP / tMax;
            e *= S::pointFalloff(dist2);
          }
          const Real lam = S::lambert(n, travel);
          if (!(lam > Real(0))) continue;
          ++rays.shadow;
          const vec3r so = spawn(p, n, Real(1), ng, -travel);
          if (light.type == LightType::Point) tMax = glm::length(vec3r(light.position) - so);
          const bool occluded = m_isect.occluded(so, -travel, tMax);
          if constexpr (Record)
            m_rec->shadow(glm::dvec3(so), glm::dvec3(-travel),
                          light.type == LightType::Point ? std::optional<double>(tMax) : std::nullopt, occluded,
                          occluded ? glm::dvec3(0) : glm::dvec3(albedo * e * lam));
          if (occluded) continue;
          sum += albedo * e * lam;
        }
        return sum;
      }
      case MaterialType::Mirror: {
        if constexpr ((Features & features::kMirror) == 0) break;  // not in this scene
        const vec3r tint(m.albedo);
        const Real w = weight * std::max(tint.x, std::max(tint.y, tint.z));
        if (w < Real(m_minWeight)) return vec3r(0);
        const Real side = dot(d, n) < Real(0) ? Real(1) : Real(-1);
        const vec3r r = S::reflectDir(d, n);
        if constexpr (Record) m_rec->setChildFactor(glm::dvec3(tint));
        return tint * trace(spawn(p, n, side, ng, r), r, depth + 1, RayKind::Reflection, w, rays);
      }
      case MaterialType::Dielectric: {
        if constexpr ((Features & features::kDielectric) == 0) break;  // not in this scene
        const auto f = S::dielectricInterface(d, n, Real(m.ior));
        const bool outside = dot(d, n) < Real(0);
        vec3r refr(0), refl(0);
        if (f.kr < Real(1)) {
          const Real w = weight * (Real(1) - f.kr);
          if constexpr (Record) m_rec->setChildFactor(glm::dvec3(double(Real(1) - f.kr)));
          if (!(w < Real(m_minWeight)))
            refr = trace(spawn(p, n, outside ? Real(-1) : Real(1), ng, f.refracted), f.refracted,
                         depth + 1, RayKind::Refraction, w, rays);
        }
        const Real w = weight * f.kr;
        if (!(w < Real(m_minWeight))) {
          const vec3r r = normalize(S::reflectDir(d, n));
          if constexpr (Record) m_rec->setChildFactor(glm::dvec3(double(f.kr)));
          refl = trace(spawn(p, n, outside ? Real(1) : Real(-1), ng, r), r, depth + 1,
                       RayKind::Reflection, w, rays);
        }
        return refl * f.kr + refr * (Real(1) - f.kr);
      }
    }
    if constexpr (Record) m_rec->add(glm::dvec3(m_background));
    return m_background;
  }

  const FlatScene& m_scene;
  const Intersector& m_isect;
  RenderSettings m_settings;
  float m_minWeight;
  Real m_tanHalfFov, m_aspect;
  vec3r m_background;
  RayTreeRecorder* m_rec;  // Record only
};

}  // namespace rtb
