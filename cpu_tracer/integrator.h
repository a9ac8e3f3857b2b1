// The Whitted integrator of DESIGN §2 for every CPU engine; its per-hit math is common/shading/'s,
// shared with the GPU loop. Templated on the real type (float, or double for the reference) and on
// an intersector, so the naive and the Embree engines differ only in how they find hits and
// schedule pixels; and on the scene's features, so a scene keeps only the materials it has (what
// that buys on a CPU: results/cpu-2core/stability).
//
// An Intersector provides, for rays in world space with t in (0, tMax):
//   bool intersect(const vec3r& o, const vec3r& d, Hit<Real>& hit) const;   // closest hit, any mesh
//   bool occluded(const vec3r& o, const vec3r& d, Real tMax) const;         // any shadow caster
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "rtb/render.h"
#include "rtb/scene.h"
#include "rtb/shading.h"
#include "ray_recorder.h"

namespace rtb {

// CPU template specialization, the counterpart of the Vulkan engine's specialization constants,
// from the same feature list (RTB_CPU_VARIANT_FEATURES): an integrator instantiated without a
// feature keeps no code for it. A scene's variant is the smallest compiled one that covers every
// feature it uses (featureVariant), so the image and the ray counts never change;
// EngineOptions::specialize = false takes the full variant.
namespace features {
#define RTB_FEATURE_BIT(name, id, test) inline constexpr unsigned k##name = 1u << (id);
RTB_CPU_VARIANT_FEATURES(RTB_FEATURE_BIT)
#undef RTB_FEATURE_BIT
#define RTB_OR_FEATURE_BIT(name, id, test) | k##name
inline constexpr unsigned kAll = 0u RTB_CPU_VARIANT_FEATURES(RTB_OR_FEATURE_BIT);
#undef RTB_OR_FEATURE_BIT
inline constexpr unsigned kDiffuseOnly = 0;         // e.g. still-life
inline constexpr unsigned kNoDielectric = kMirror;  // e.g. mirror-box
// The compiled variants, smallest first: variant i keeps the first i features of the list, so a
// scene without the list's later features (a conductor, say) compiles without them; the last is kAll.
#define RTB_VARIANT_COUNT(name, id, test) +1
inline constexpr std::size_t kVariantCount = 1 + (0 RTB_CPU_VARIANT_FEATURES(RTB_VARIANT_COUNT));
#undef RTB_VARIANT_COUNT
constexpr std::array<unsigned, kVariantCount> prefixVariants() {
#define RTB_LIST_BIT(name, id, test) , k##name
  const unsigned bits[] = {0u RTB_CPU_VARIANT_FEATURES(RTB_LIST_BIT)};
#undef RTB_LIST_BIT
  std::array<unsigned, kVariantCount> v{};
  for (std::size_t i = 1; i < kVariantCount; ++i) v[i] = v[i - 1] | bits[i];
  return v;
}
inline constexpr std::array<unsigned, kVariantCount> kVariants = prefixVariants();
static_assert(kVariants[1] == kNoDielectric && kVariants[kVariantCount - 1] == kAll);
}  // namespace features

inline unsigned sceneFeatureBits(const SceneFeatures& f) {
  using namespace features;
#define RTB_SCENE_FEATURE_BIT(name, id, test) | ((test) ? k##name : 0u)
  return 0u RTB_CPU_VARIANT_FEATURES(RTB_SCENE_FEATURE_BIT);
#undef RTB_SCENE_FEATURE_BIT
}

// The compiled variant for a scene: the first of features::kVariants holding all its bits.
inline unsigned featureVariant(const SceneFeatures& f, bool specialize) {
  using namespace features;
  const unsigned need = sceneFeatureBits(f);
  if (!specialize) return kAll;
  for (unsigned v : kVariants)
    if ((need & ~v) == 0) return v;
  return kAll;
}

// Calls fn(std::integral_constant<unsigned, V>{}) for the compiled variant V == variant (kAll for
// any other value).
template <std::size_t I = 0, class Fn>
decltype(auto) withFeatureVariant(unsigned variant, Fn&& fn) {
  constexpr unsigned v = features::kVariants[I];
  if constexpr (I + 1 == features::kVariantCount) {
    return fn(std::integral_constant<unsigned, v>{});
  } else {
    if (variant == v) return fn(std::integral_constant<unsigned, v>{});
    return withFeatureVariant<I + 1>(variant, std::forward<Fn>(fn));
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
  using Scatter = typename S::Scatter;

  WhittedIntegrator(const FlatScene& scene, const Intersector& isect, const RenderSettings& settings,
                    float minWeight = 0.0f, RayTreeRecorder* recorder = nullptr)
      : m_scene(scene),
        m_isect(isect),
        m_settings(settings),
        m_minWeight(minWeight),
        m_camera(cameraConstants<Real>(scene.fovDeg, settings.width, settings.height)),
        m_rec(recorder) {
    RTB_CHECK(Record == (recorder != nullptr));
    m_background = vec3r(scene.background);
    for (const Material& m : scene.materials) m_stripeCosSin.push_back(stripeCosSin(m));  // not per hit
  }

  // A shadow query of a diffuse hit: from o along d with t in (0, tMax); contrib is the light's
  // term, added to the hit's radiance when nothing occludes the query.
  struct ShadowQuery {
    vec3r o, d;
    Real tMax;
    vec3r contrib;
    std::uint32_t light;  // index in the scene's lights, for tracers that group queries by light
  };

  // Sample k of pixel (i, j): the primary ray of DESIGN §2.
  void primaryRay(std::uint32_t i, std::uint32_t j, std::uint32_t k, vec3r& o, vec3r& d) const {
    const vec2 off = sampleOffset(j * m_settings.width + i, k, m_settings.seed, m_settings.spp);
    const vec3r c =
        S::cameraSpaceDir(i, j, off, m_settings.width, m_settings.height, m_camera.tanHalfFov, m_camera.aspect);
    d = S::primaryDir(c, vec3r(m_scene.camRight), vec3r(m_scene.camUp), vec3r(m_scene.camBack));
    o = vec3r(m_scene.camPos);
  }

  // Sample k of pixel (i, j): trace(o, d, 0) of its camera ray.
  vec3r sampleRadiance(std::uint32_t i, std::uint32_t j, std::uint32_t k, RayCounts& rays) const {
    vec3r o, d;
    primaryRay(i, j, k, o, d);
    return trace(o, d, 0, RayKind::Primary, Real(1), rays);
  }

  // Adds samples [k0, k1) of pixel (i, j) to sum in order, so that passes over consecutive ranges
  // add the same values in the same order as one loop over all spp (sample_passes.h relies on it;
  // so does the packet tracer, embree_packet_tracer.h, which adds the same values in the same order).
  void accumulatePixel(std::uint32_t i, std::uint32_t j, std::uint32_t k0, std::uint32_t k1, vec3r& sum,
                       RayCounts& rays) const {
    for (std::uint32_t k = k0; k < k1; ++k) sum += sampleRadiance(i, j, k, rays);
  }

  // The mean of the pixel's spp samples (box filter), accumulating the rays it traced.
  glm::vec3 renderPixel(std::uint32_t i, std::uint32_t j, RayCounts& rays) const {
    vec3r sum(0);
    accumulatePixel(i, j, 0, m_settings.spp, sum, rays);
    return pixelValue(sum);
  }

  // The pixel value from the sum of its spp sample values.
  glm::vec3 pixelValue(const vec3r& sum) const { return glm::vec3(sum / Real(m_settings.spp)); }
  const vec3r& background() const { return m_background; }
  const RenderSettings& settings() const { return m_settings; }
  std::size_t lightCount() const { return m_scene.lights.size(); }

  // Where pixel (i, j) of the render's window (the whole image, or its crop) sits in per-pixel
  // buffers of the window's size (row-major).
  std::size_t windowIndex(std::uint32_t i, std::uint32_t j) const {
    const PixelBounds w = renderWindow(m_settings);
    return std::size_t(j - w.y0) * w.width() + (i - w.x0);
  }

  // Adds samples [k0, k1) of every pixel of the rectangle to sums (the window's, windowIndex); with
  // a cost image (the window's size), also adds each pixel's rays and time (--cost-image).
  void accumulateRect(std::uint32_t colBegin, std::uint32_t colEnd, std::uint32_t rowBegin, std::uint32_t rowEnd,
                      std::uint32_t k0, std::uint32_t k1, vec3r* sums, RayCounts& rays,
                      CostImage* cost = nullptr) const {
    if (cost) return accumulateRectCosted(colBegin, colEnd, rowBegin, rowEnd, k0, k1, sums, rays, *cost);
    for (std::uint32_t j = rowBegin; j < rowEnd; ++j)
      for (std::uint32_t i = colBegin; i < colEnd; ++i) accumulatePixel(i, j, k0, k1, sums[windowIndex(i, j)], rays);
  }

  // The pieces of trace() that packet tracers call (cpu_tracer/embree/embree_packet_tracer.h: a
  // wavefront that traces a tile's rays depth by depth and combines them as trace() does).
  static void count(RayKind kind, RayCounts& rays) {
    switch (kind) {
      case RayKind::Primary:
        ++rays.primary;
        break;
      case RayKind::Reflection:
        ++rays.reflection;
        break;
      case RayKind::Refraction:
        ++rays.refraction;
        break;
      default:
        break;  // shadow rays are counted where they are cast
    }
  }

 private:
  // Out of line, so that the clock reads stay out of the plain loop (the cost image's overhead is
  // paid only when asked for).
  [[gnu::noinline]] void accumulateRectCosted(std::uint32_t colBegin, std::uint32_t colEnd, std::uint32_t rowBegin,
                                              std::uint32_t rowEnd, std::uint32_t k0, std::uint32_t k1, vec3r* sums,
                                              RayCounts& rays, CostImage& cost) const {
    using Clock = std::chrono::steady_clock;
    for (std::uint32_t j = rowBegin; j < rowEnd; ++j)
      for (std::uint32_t i = colBegin; i < colEnd; ++i) {
        const std::size_t p = windowIndex(i, j);
        const std::uint64_t before = rays.total();
        const auto t0 = Clock::now();
        accumulatePixel(i, j, k0, k1, sums[p], rays);
        cost.seconds[p] += std::chrono::duration<float>(Clock::now() - t0).count();
        cost.rays[p] += rays.total() - before;
      }
  }

  bool robust() const { return m_settings.offset == OffsetMode::Robust; }

 public:
  // The material dispatch (common/shading/scatter.glsl.h) answers every hit; what is the
  // integrator's own is the recursion and the shadow queries it casts. depth <= maxDepth here:
  // the dispatch's depth cut answers deeper children without a trace() call. Out of line in every
  // variant: inlined into the diffuse-only variant's pixel loop, it leaves the naive intersector's
  // loop short of registers (results/cpu-2core/stability).
  [[gnu::noinline]] vec3r trace(const vec3r& o, const vec3r& d, std::uint32_t depth, RayKind kind, Real weight,
                                RayCounts& rays) const {
    count(kind, rays);
    [[maybe_unused]] const RecordScope<Record> scope(m_rec, kind, depth, o, d);
    Hit<Real> hit;
    if (!m_isect.intersect(o, d, hit)) {
      if constexpr (Record) m_rec->add(glm::dvec3(m_background));
      return m_background;
    }
    if constexpr (Record) m_rec->hit(scope.index, hit.t, hit.tri, hit.b1, hit.b2);
    const Surface s = surface(o, d, hit);
    const Scatter sc = scatter(d, s, depth, weight);
    if (sc.type != S::kScatterDiffuse) return shadeChildren(sc, depth, rays);
    vec3r sum(0);
    diffuseQueries(s, hit, [&](const ShadowQuery& q) {
      ++rays.shadow;
      const bool occluded = m_isect.occluded(q.o, q.d, q.tMax);
      if constexpr (Record)
        m_rec->shadow(glm::dvec3(q.o), glm::dvec3(q.d),
                      m_scene.lights[q.light].type == LightType::Point ? std::optional<double>(q.tMax) : std::nullopt,
                      occluded, occluded ? glm::dvec3(0) : glm::dvec3(q.contrib));
      if (!occluded) sum += q.contrib;
    });
    return sum;
  }

  // What shading needs of a hit: point, geometric and shading normals, material.
  struct Surface : S::SurfacePoint {
    std::uint32_t t3, material;
    const Material* m;
  };

  Surface surface(const vec3r& o, const vec3r& d, const Hit<Real>& hit) const {
    const std::uint32_t t3 = hit.tri * 3, material = m_scene.meshMaterial[m_scene.triMesh[hit.tri]];
    const vec3r p0(m_scene.p[t3]), p1(m_scene.p[t3 + 1]), p2(m_scene.p[t3 + 2]);
    const vec3r n0(m_scene.n[t3]), n1(m_scene.n[t3 + 1]), n2(m_scene.n[t3 + 2]);
    return {S::surfacePoint(robust(), o, d, hit.t, p0, p1, p2, n0, n1, n2, hit.b1, hit.b2), t3, material,
            &m_scene.materials[material]};
  }

  // Calls visit(query) for each light facing the diffuse surface s, in light order.
  template <class Visit>
  void diffuseQueries(const Surface& s, const Hit<Real>& hit, Visit&& visit) const {
    const Material& m = *s.m;
    vec3r albedo(m.albedo);
    if (m.pattern == Pattern::Stripes) {
      const std::uint32_t t3 = s.t3;
      const vec2r uv =
          S::interpolate2(vec2r(m_scene.uv[t3]), vec2r(m_scene.uv[t3 + 1]), vec2r(m_scene.uv[t3 + 2]), hit.b1, hit.b2);
      const glm::vec2 cs = m_stripeCosSin[s.material];
      albedo *= S::stripes(uv, Real(cs.x), Real(cs.y), Real(m.stripeScale));
    }
    for (std::uint32_t l = 0; l < m_scene.lights.size(); ++l) {
      const Light& light = m_scene.lights[l];
      const bool point = light.type == LightType::Point;
      const vec3r position(light.position);
      const auto li =
          S::lightIncidence(point, position, vec3r(light.direction), vec3r(light.color) * Real(light.intensity),
                            std::numeric_limits<Real>::infinity(), s);
      if (!(li.lam > Real(0))) continue;
      const auto r = S::shadowRay(s, li, point, position, albedo, robust(), Real(m_settings.bias));
      visit(ShadowQuery{r.o, r.d, r.tMax, r.contrib, l});
    }
  }

  // A mirror or dielectric hit by the recursion of DESIGN §2: its children traced in order, then
  // combined (a child past max_depth answers the background untraced).
  vec3r shadeChildren(const Scatter& sc, std::uint32_t depth, RayCounts& rays) const {
    // Read once: trace() might, for all the compiler knows, change sc.
    const std::uint32_t first = sc.first, end = sc.end;
    const bool pastDepth = sc.pastDepth;
    vec3r r[2] = {m_background, m_background};
    for (std::uint32_t c = first; c < end; ++c) {
      if constexpr (Record) m_rec->setChildFactor(glm::dvec3(S::scatterFactor(sc, c)));
      if (pastDepth) {
        if constexpr (Record) m_rec->untraced(glm::dvec3(m_background));
        continue;
      }
      r[c] = trace(sc.child[c].o, sc.child[c].d, depth + 1, childKind(sc, c), sc.child[c].weight, rays);
    }
    if constexpr (Record)
      if (sc.type == S::kScatterBackground) m_rec->add(glm::dvec3(m_background));  // a material not compiled in
    return combine(sc, r);
  }

 public:
  // The hit's dispatch, with this variant's materials. Public for packet tracers that trace the
  // children ahead (wavefront) and combine them after.
  Scatter scatter(const vec3r& d, const Surface& s, std::uint32_t depth, Real weight) const {
    const Material& m = *s.m;
    const Real minWeight(m_minWeight), bias(m_settings.bias);
    if constexpr (kSpecularOutOfLine)  // S::scatter's own split, with its specular half out of line
      return m.type == MaterialType::Diffuse ? S::diffuseScatter() : specularScatterOutOfLine(d, s, depth, weight);
    return S::scatter(m, d, s, weight, depth, m_settings.maxDepth, minWeight, robust(), bias, Features);
  }
  // A member, so that it is compiled once per variant with Features a constant (a free function
  // taking the features would keep every material's branch at run time).
  [[gnu::noinline, gnu::flatten]] Scatter specularScatterOutOfLine(const vec3r& d, const Surface& s,
                                                                   std::uint32_t depth, Real weight) const {
    return S::specularScatter(*s.m, d, s, weight, depth, m_settings.maxDepth, Real(m_minWeight), robust(),
                              Real(m_settings.bias), Features);
  }
  // Embree's intersector declares kSpecularOutOfLine: inlined, the specular half of the dispatch
  // grows its trace() past GCC's inlining budget and the small helpers trace() calls go out of line
  // (callgrind, pen-glass: 6% more instructions); the naive engine's trace() is faster with it inlined.
  static constexpr bool kSpecularOutOfLine = requires { Intersector::kSpecularOutOfLine; };
  static RayKind childKind(const Scatter& sc, std::uint32_t c) {
    return S::scatterRefracts(sc, c) ? RayKind::Refraction : RayKind::Reflection;
  }
  // The hit's radiance from its children's (r[c] for child c).
  vec3r combine(const Scatter& sc, const vec3r* r) const { return S::combineChildren(sc, r[0], r[1], m_background); }

 private:
  const FlatScene& m_scene;
  const Intersector& m_isect;
  RenderSettings m_settings;
  float m_minWeight;
  CameraConstants<Real> m_camera;
  vec3r m_background;
  std::vector<glm::vec2> m_stripeCosSin;  // stripeCosSin(material), by material index
  RayTreeRecorder* m_rec;                 // Record only
};

}  // namespace rtb
