// C++ view of the shared shading source in common/shading/ (DESIGN §3): the same files the GLSL
// shaders include, compiled here once per precision. rtb::f32 holds the float versions and
// rtb::f64 the double ones; pick one with rtb::Shading<Real>.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>

#include <glm/glm.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "rtb/scene.h"

namespace rtb {

using uint = std::uint32_t;
using glm::vec2;
using glm::vec3;

#define RTB_FN inline
// The per-hit pieces take their structs by value, as GLSL does: inlined, the copies vanish.
#define RTB_FN_HIT inline __attribute__((always_inline))
#define RTB_IN(T) const T&
#include "../../shading/prelude.glsl.h"
#include "../../shading/scene_features.glsl.h"
#include "../../shading/pcg.glsl.h"

// The names prelude.glsl.h asks of a precision namespace.
#define RTB_SHADING_TYPES(Real, Vec2, Vec3, Bits)                                                                 \
  using real = Real;                                                                                              \
  using vec2r = Vec2;                                                                                             \
  using vec3r = Vec3;                                                                                             \
  using realbits = Bits;                                                                                          \
  using ShadingMaterial = rtb::Material;                                                                          \
  inline realbits realToBits(real x) { return std::bit_cast<realbits>(x); }                                       \
  inline real bitsToReal(realbits b) { return std::bit_cast<real>(b); }                                           \
  using glm::abs, glm::clamp, glm::cross, glm::fract, glm::length, glm::max, glm::min, glm::normalize, glm::sqrt; \
  /* glm::dot's own sum order; always inlined, where GCC's budget would call glm's out of line */                 \
  RTB_FN_HIT real dot(const vec3r& a, const vec3r& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

namespace f32 {
RTB_SHADING_TYPES(float, glm::vec2, glm::vec3, std::int32_t)
#include "../../shading/shading.glsl.h"
}  // namespace f32

namespace f64 {
RTB_SHADING_TYPES(double, glm::dvec2, glm::dvec3, std::int64_t)
#include "../../shading/shading.glsl.h"
}  // namespace f64
#undef RTB_SHADING_TYPES

// Shading<float> / Shading<double>: a tag to reach the right namespace from templates. Its
// members name the namespace's shared types and functions (references, so calls keep the
// functions' own signatures), generated from one list.
#define RTB_SHADING_SHARED_TYPES(X) \
  X(real) X(vec2r) X(vec3r) X(Interface) X(SurfacePoint) X(LightIncidence) X(ShadowRay) X(Branch) X(Scatter)
// clang-format off
#define RTB_SHADING_SHARED_FUNCTIONS(X)                                                            \
  X(cameraSpaceDir) X(primaryDir) X(reflectDir) X(refractDir) X(transmittedCos2) X(fresnel)        \
  X(dielectricInterface) X(stripes) X(lambert) X(pointFalloff) X(interpolate3) X(interpolate2)     \
  X(offsetBias) X(offsetRobust) X(surfacePoint) X(spawnOrigin) X(lightIncidence) X(shadowRay)      \
  X(mirrorBranch) X(refractionBranch) X(dielectricReflectionBranch) X(scatter) X(specularScatter)                   \
  X(diffuseScatter) X(combineChildren) X(scatterRefracts) X(scatterFactor)
// clang-format on
#define RTB_SHADING_SHARED_CONSTANTS(X) X(kScatterBackground) X(kScatterDiffuse) X(kScatterMirror) X(kScatterDielectric)
#define RTB_SHADING_TYPE(name) using name = RTB_SHADING_NS::name;
#define RTB_SHADING_FUNCTION(name) static constexpr auto& name = RTB_SHADING_NS::name;
#define RTB_SHADING_CONSTANT(name) static constexpr uint name = RTB_SHADING_NS::name;
#define RTB_SHADING_MEMBERS                          \
  RTB_SHADING_SHARED_TYPES(RTB_SHADING_TYPE)         \
  RTB_SHADING_SHARED_FUNCTIONS(RTB_SHADING_FUNCTION) \
  RTB_SHADING_SHARED_CONSTANTS(RTB_SHADING_CONSTANT)

template <class Real>
struct Shading;
#define RTB_SHADING_NS f32
template <>
struct Shading<float> {
  RTB_SHADING_MEMBERS
};
#undef RTB_SHADING_NS
#define RTB_SHADING_NS f64
template <>
struct Shading<double> {
  RTB_SHADING_MEMBERS
};
#undef RTB_SHADING_NS

// The camera constants of DESIGN §2, once per render on the host: s = tan(fov/2), evaluated in
// double and rounded once to Real, and a = width/height divided in Real.
template <class Real>
struct CameraConstants {
  Real tanHalfFov, aspect;
};
template <class Real>
CameraConstants<Real> cameraConstants(float fovDeg, uint width, uint height) {
  return {Real(std::tan(double(fovDeg) * kPi / 360.0)), Real(width) / Real(height)};
}

}  // namespace rtb
