// C++ view of the shared shading source in common/shading/ (DESIGN §3): the same files the GLSL
// shaders include, compiled here once per precision. rtb::f32 holds the float versions and
// rtb::f64 the double ones; pick one with rtb::Shading<Real>.
#pragma once

#include <cstdint>
#include <bit>

#include <glm/glm.hpp>
#include <glm/gtc/type_ptr.hpp>

namespace rtb {

using uint = std::uint32_t;
using glm::vec2;
using glm::vec3;

#define RTB_FN inline
#include "../../shading/prelude.glsl.h"
#include "../../shading/pcg.glsl.h"

namespace f32 {
using real = float;
using vec2r = glm::vec2;
using vec3r = glm::vec3;
using realbits = std::int32_t;
inline realbits realToBits(real x) { return std::bit_cast<realbits>(x); }
inline real bitsToReal(realbits b) { return std::bit_cast<real>(b); }
using glm::abs, glm::clamp, glm::cross, glm::dot, glm::fract, glm::max, glm::min, glm::normalize,
    glm::sqrt;
#undef RTB_SHADING_CAMERA
#undef RTB_SHADING_OPTICS
#undef RTB_SHADING_MATERIAL
#undef RTB_SHADING_SURFACE
#include "../../shading/camera.glsl.h"
#include "../../shading/material.glsl.h"
#include "../../shading/optics.glsl.h"
#include "../../shading/surface.glsl.h"
}  // namespace f32

namespace f64 {
using real = double;
using vec2r = glm::dvec2;
using vec3r = glm::dvec3;
using realbits = std::int64_t;
inline realbits realToBits(real x) { return std::bit_cast<realbits>(x); }
inline real bitsToReal(realbits b) { return std::bit_cast<real>(b); }
using glm::abs, glm::clamp, glm::cross, glm::dot, glm::fract, glm::max, glm::min, glm::normalize,
    glm::sqrt;
#undef RTB_SHADING_CAMERA
#undef RTB_SHADING_OPTICS
#undef RTB_SHADING_MATERIAL
#undef RTB_SHADING_SURFACE
#include "../../shading/camera.glsl.h"
#include "../../shading/material.glsl.h"
#include "../../shading/optics.glsl.h"
#include "../../shading/surface.glsl.h"
}  // namespace f64

// Shading<float> / Shading<double>: a tag to reach the right namespace from templates.
template <class Real> struct Shading;
template <> struct Shading<float> {
  using real = float;
  using vec2r = glm::vec2;
  using vec3r = glm::vec3;
  static vec3r cameraSpaceDir(uint i, uint j, vec2 o, uint w, uint h, real t, real a) { return f32::cameraSpaceDir(i, j, o, w, h, t, a); }
  static vec3r primaryDir(vec3r c, vec3r r, vec3r u, vec3r b) { return f32::primaryDir(c, r, u, b); }
  static vec3r reflectDir(vec3r d, vec3r n) { return f32::reflectDir(d, n); }
  static vec3r refractDir(vec3r d, vec3r n, real ior) { return f32::refractDir(d, n, ior); }
  static real fresnel(vec3r d, vec3r n, real ior) { return f32::fresnel(d, n, ior); }
  using Interface = f32::Interface;
  static Interface dielectricInterface(vec3r d, vec3r n, real ior) { return f32::dielectricInterface(d, n, ior); }
  static real stripes(vec2r uv, real c, real s, real k) { return f32::stripes(uv, c, s, k); }
  static real lambert(vec3r n, vec3r l) { return f32::lambert(n, l); }
  static real pointFalloff(real d2) { return f32::pointFalloff(d2); }
  static vec3r interpolate3(vec3r a, vec3r b, vec3r c, real b1, real b2) { return f32::interpolate3(a, b, c, b1, b2); }
  static vec2r interpolate2(vec2r a, vec2r b, vec2r c, real b1, real b2) { return f32::interpolate2(a, b, c, b1, b2); }
  static vec3r offsetBias(vec3r p, vec3r n, real side, real bias) { return f32::offsetBias(p, n, side, bias); }
  static vec3r offsetRobust(vec3r p, vec3r ng) { return f32::offsetRobust(p, ng); }
};
template <> struct Shading<double> {
  using real = double;
  using vec2r = glm::dvec2;
  using vec3r = glm::dvec3;
  static vec3r cameraSpaceDir(uint i, uint j, vec2 o, uint w, uint h, real t, real a) { return f64::cameraSpaceDir(i, j, o, w, h, t, a); }
  static vec3r primaryDir(vec3r c, vec3r r, vec3r u, vec3r b) { return f64::primaryDir(c, r, u, b); }
  static vec3r reflectDir(vec3r d, vec3r n) { return f64::reflectDir(d, n); }
  static vec3r refractDir(vec3r d, vec3r n, real ior) { return f64::refractDir(d, n, ior); }
  static real fresnel(vec3r d, vec3r n, real ior) { return f64::fresnel(d, n, ior); }
  using Interface = f64::Interface;
  static Interface dielectricInterface(vec3r d, vec3r n, real ior) { return f64::dielectricInterface(d, n, ior); }
  static real stripes(vec2r uv, real c, real s, real k) { return f64::stripes(uv, c, s, k); }
  static real lambert(vec3r n, vec3r l) { return f64::lambert(n, l); }
  static real pointFalloff(real d2) { return f64::pointFalloff(d2); }
  static vec3r interpolate3(vec3r a, vec3r b, vec3r c, real b1, real b2) { return f64::interpolate3(a, b, c, b1, b2); }
  static vec2r interpolate2(vec2r a, vec2r b, vec2r c, real b1, real b2) { return f64::interpolate2(a, b, c, b1, b2); }
  static vec3r offsetBias(vec3r p, vec3r n, real side, real bias) { return f64::offsetBias(p, n, side, bias); }
  static vec3r offsetRobust(vec3r p, vec3r ng) { return f64::offsetRobust(p, ng); }
};

}  // namespace rtb
