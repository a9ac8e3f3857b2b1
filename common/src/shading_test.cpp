// Exact-answer tests of the shared contract math (common/shading/), in float and double.
#include <gtest/gtest.h>

#include <cmath>

#include "rtb/shading.h"

namespace rtb {
namespace {

template <class Real>
class ShadingTest : public ::testing::Test {};
using Reals = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ShadingTest, Reals);

template <class Real>
Real tol() {
  return sizeof(Real) == 4 ? Real(2e-6) : Real(1e-13);
}

TEST(Pcg, PinnedValues) {
  // Computed independently (Python, from the JCGT 2020 formula).
  EXPECT_EQ(pcgHash(0u), 129708002u);
  EXPECT_EQ(pcgHash(1u), 2831084092u);
  EXPECT_EQ(pcgHash(2u), 2055130248u);
  EXPECT_EQ(pcgHash(12345u), 4099845390u);
  EXPECT_EQ(pcgHash(0xffffffffu), 3861530882u);
  EXPECT_EQ(sampleHash(7u, 3u, 0u), 3694074391u);
  const vec2 o = sampleOffset(7u, 3u, 0u, 4u);
  EXPECT_FLOAT_EQ(o.x, 0.8600937128067017f);
  EXPECT_FLOAT_EQ(o.y, 0.23406946659088135f);
}

TEST(Pcg, OneSampleIsThePixelCentre) {
  const vec2 o = sampleOffset(123u, 0u, 99u, 1u);
  EXPECT_EQ(o.x, 0.5f);
  EXPECT_EQ(o.y, 0.5f);
}

TEST(Pcg, OffsetsStayInUnitSquare) {
  for (uint k = 0; k < 20000; ++k) {
    const vec2 o = sampleOffset(k * 7919u, k, 5u, 16u);
    ASSERT_GE(o.x, 0.0f);
    ASSERT_LT(o.x, 1.0f);
    ASSERT_GE(o.y, 0.0f);
    ASSERT_LT(o.y, 1.0f);
  }
}

TYPED_TEST(ShadingTest, CentrePixelLooksDownMinusZ) {
  using S = Shading<TypeParam>;
  using v3 = typename S::vec3r;
  // Odd size: pixel (2, 1) of 5x3 is the centre; with offset 0.5 it maps to x = y = 0.
  v3 c = S::cameraSpaceDir(2, 1, vec2(0.5f), 5, 3, TypeParam(std::tan(0.3)), TypeParam(5.0 / 3.0));
  EXPECT_NEAR(c.x, 0, tol<TypeParam>());
  EXPECT_NEAR(c.y, 0, tol<TypeParam>());
  EXPECT_EQ(c.z, -1);
  // Top-left corner of the image: x = -a*s, y = +s.
  v3 tl = S::cameraSpaceDir(0, 0, vec2(0.0f), 5, 3, TypeParam(0.5), TypeParam(2));
  EXPECT_NEAR(tl.x, -1.0, tol<TypeParam>());
  EXPECT_NEAR(tl.y, 0.5, tol<TypeParam>());
  // World direction uses the camera basis: back = +z means looking down -z.
  v3 d = S::primaryDir(c, v3(1, 0, 0), v3(0, 1, 0), v3(0, 0, 1));
  EXPECT_NEAR(d.z, -1, tol<TypeParam>());
}

TYPED_TEST(ShadingTest, ReflectionIsAnInvolutionAndKeepsTheAngle) {
  using S = Shading<TypeParam>;
  using v3 = typename S::vec3r;
  const v3 n = glm::normalize(v3(0.2, 1, -0.3));
  for (int k = 0; k < 50; ++k) {
    const v3 d = glm::normalize(v3(std::sin(k * 0.7), -1.0 - 0.1 * k, std::cos(k * 1.3)));
    const v3 r = S::reflectDir(d, n);
    EXPECT_NEAR(glm::dot(r, n), -glm::dot(d, n), 4 * tol<TypeParam>());
    EXPECT_NEAR(glm::length(r), 1, 4 * tol<TypeParam>());
    const v3 back = S::reflectDir(r, n);
    EXPECT_NEAR(glm::length(back - d), 0, 8 * tol<TypeParam>());
  }
}

TYPED_TEST(ShadingTest, RefractionObeysSnellsLaw) {
  using S = Shading<TypeParam>;
  using v3 = typename S::vec3r;
  using R = TypeParam;
  const v3 n(0, 1, 0);
  for (R ior : {R(1.33), R(1.5), R(2.42)}) {
    for (int k = 1; k < 89; ++k) {
      const R a = R(k) * R(kPi / 180);
      const v3 d(std::sin(a), -std::cos(a), 0);  // entering from outside (dot(d, n) < 0)
      const v3 t = glm::normalize(S::refractDir(d, n, ior));
      const R sinT = std::sqrt(std::max(R(0), 1 - t.y * t.y));
      EXPECT_NEAR(ior * sinT, std::sin(a), 8 * tol<TypeParam>()) << "ior " << ior << " angle " << k;
      EXPECT_LT(t.y, 0);  // continues downwards, into the material
      // Leaving the material along the reversed refracted ray gives back the original direction.
      const v3 back = glm::normalize(S::refractDir(-t, n, ior));
      EXPECT_NEAR(glm::length(back + d), 0, 64 * tol<TypeParam>());
    }
  }
}

TYPED_TEST(ShadingTest, FresnelAtNormalIncidence) {
  using S = Shading<TypeParam>;
  using v3 = typename S::vec3r;
  using R = TypeParam;
  for (R ior : {R(1.0001), R(1.33), R(1.5), R(2.42), R(4.0)}) {
    const R expected = ((ior - 1) / (ior + 1)) * ((ior - 1) / (ior + 1));
    EXPECT_NEAR(S::fresnel(v3(0, -1, 0), v3(0, 1, 0), ior), expected, 4 * tol<R>());
    EXPECT_NEAR(S::fresnel(v3(0, 1, 0), v3(0, 1, 0), ior), expected, 4 * tol<R>());  // from inside
  }
  EXPECT_EQ(S::fresnel(v3(0, -1, 0), v3(0, 1, 0), R(1)), R(0));  // no interface
}

TYPED_TEST(ShadingTest, FresnelBoundsTotalInternalReflectionAndGrazing) {
  using S = Shading<TypeParam>;
  using v3 = typename S::vec3r;
  using R = TypeParam;
  const v3 n(0, 1, 0);
  const R ior = R(1.5);
  const R critical = std::asin(R(1) / ior);
  for (int k = 0; k <= 9000; ++k) {
    const R a = R(k) * R(kPi / 2 / 9000);
    const v3 in(std::sin(a), -std::cos(a), 0), out(std::sin(a), std::cos(a), 0);
    const R krIn = S::fresnel(in, n, ior), krOut = S::fresnel(out, n, ior);
    ASSERT_TRUE(krIn >= 0 && krIn <= 1) << a;
    ASSERT_TRUE(krOut >= 0 && krOut <= 1) << a;
    if (a > critical * R(1.0001)) {
      ASSERT_EQ(krOut, R(1)) << "past the critical angle, inside: total internal reflection at " << a;
    }
    const auto f = S::dielectricInterface(out, n, ior);
    ASSERT_TRUE(f.kr == R(1) || std::abs(glm::length(f.refracted) - 1) < 8 * tol<R>());
    ASSERT_TRUE(f.kr + (1 - f.kr) == R(1));
  }
  // Grazing incidence from outside: kr -> 1.
  EXPECT_GT(S::fresnel(v3(std::sin(R(1.5706)), -std::cos(R(1.5706)), 0), n, ior), R(0.99));
  EXPECT_EQ(S::fresnel(v3(1, 0, 0), n, ior), R(1));
}

TYPED_TEST(ShadingTest, StripesPattern) {
  using S = Shading<TypeParam>;
  using v2 = typename S::vec2r;
  using R = TypeParam;
  // Angle 0: s = u; scale 2 -> stripes of width 0.25 in u.
  EXPECT_EQ(S::stripes(v2(0.1, 0.7), R(1), R(0), R(2)), R(1));
  EXPECT_EQ(S::stripes(v2(0.3, 0.7), R(1), R(0), R(2)), R(0));
  EXPECT_EQ(S::stripes(v2(-0.1, 0.0), R(1), R(0), R(2)), R(0));  // fract of negative numbers
  // Angle 90 degrees: s = -v.
  EXPECT_EQ(S::stripes(v2(0.0, 0.1), R(0), R(1), R(2)), R(0));
  EXPECT_EQ(S::stripes(v2(0.0, 0.3), R(0), R(1), R(2)), R(1));
}

TYPED_TEST(ShadingTest, RobustOffsetLeavesTheSurfaceOnTheRightSide) {
  using S = Shading<TypeParam>;
  using v3 = typename S::vec3r;
  const v3 n = glm::normalize(v3(0.3, 0.9, -0.2));
  for (double scale : {1e-4, 1e-2, 1.0, 1e2, 1e4, 1e5}) {
    const v3 p = v3(0.37, -0.81, 0.55) * TypeParam(scale);
    const v3 q = S::offsetRobust(p, n);
    EXPECT_GT(glm::dot(q - p, n), 0) << scale;
    EXPECT_LT(glm::length(q - p), TypeParam(1e-3 * std::max(1.0, scale))) << scale;
    const v3 r = S::offsetRobust(p, -n);
    EXPECT_LT(glm::dot(r - p, n), 0) << scale;
  }
}

// The conductor Fresnel at its two closed forms, and as k -> 0 the dielectric's from outside.
TYPED_TEST(ShadingTest, ConductorFresnelMeetsItsKnownAnswers) {
  using R = TypeParam;
  using S = Shading<R>;
  const auto f = [](R c, R eta, R k) {
    if constexpr (sizeof(R) == 4)
      return f32::conductorFresnel(c, eta, k);
    else
      return f64::conductorFresnel(c, eta, k);
  };
  // Normal incidence: ((n - 1)^2 + k^2) / ((n + 1)^2 + k^2); gold at 659 nm: 0.962585 (Python).
  const R n = R(0.14), k = R(3.697);
  EXPECT_NEAR(f(R(1), n, k), ((n - 1) * (n - 1) + k * k) / ((n + 1) * (n + 1) + k * k), 4 * tol<R>());
  EXPECT_NEAR(f(R(1), n, k), R(0.962585), R(1e-5));
  EXPECT_NEAR(f(R(0), n, k), R(1), 4 * tol<R>());  // grazing: everything is reflected
  for (R c : {R(0.1), R(0.5), R(0.9)}) {           // a vanishing k is a dielectric of index eta, seen from outside
    const typename S::vec3r d(std::sqrt(R(1) - c * c), -c, R(0)), up(R(0), R(1), R(0));
    EXPECT_NEAR(f(c, R(1.5), R(1e-7)), S::fresnel(d, up, R(1.5)), R(1e-5)) << c;
  }
}

}  // namespace
}  // namespace rtb
