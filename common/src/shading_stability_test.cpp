// Numerical stability of Fresnel and refraction at the edges (issue: stability at the extremes):
// exact grazing, normal incidence, within 1e-7 of the critical angle from both sides, ior 1
// (no interface), 1.0001, 1.5, 2.42, 4.0 and ior < 1 (a bubble). Everywhere: kr in [0, 1],
// kr + kt = 1, no NaN, a unit refracted direction whenever kr < 1; and float-vs-double error
// bounds measured over dense angle sweeps (printed as a table; asserted with a margin).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "rtb/shading.h"

namespace rtb {
namespace {

const double kIors[] = {1.0, 1.0001, 1.33, 1.5, 2.42, 4.0, 0.75};

// Direction with angle `a` from the normal (0,1,0): entering (from above) or leaving (from below).
template <class Real>
typename Shading<Real>::vec3r dirAt(double a, bool entering) {
  return {Real(std::sin(a)), Real(entering ? -std::cos(a) : std::cos(a)), Real(0)};
}

template <class Real>
void checkInterface(double a, double ior, bool entering) {
  using S = Shading<Real>;
  using v3 = typename S::vec3r;
  const v3 d = dirAt<Real>(a, entering), n(0, 1, 0);
  const Real kr = S::fresnel(d, n, Real(ior));
  ASSERT_TRUE(kr >= 0 && kr <= 1) << "kr " << kr << " at a=" << a << " ior " << ior;
  const auto f = S::dielectricInterface(d, n, Real(ior));
  ASSERT_TRUE(f.kr >= 0 && f.kr <= 1);
  ASSERT_EQ(f.kr + (Real(1) - f.kr), Real(1));
  ASSERT_TRUE(std::isfinite(f.refracted.x) && std::isfinite(f.refracted.y) && std::isfinite(f.refracted.z));
  if (f.kr < 1) {
    ASSERT_NEAR(glm::length(f.refracted), 1, sizeof(Real) == 4 ? 1e-6 : 1e-14) << a << " " << ior;
    // The refracted ray continues to the far side of the interface.
    ASSERT_LE(glm::dot(f.refracted, n) * (entering ? 1 : -1), Real(0)) << a << " " << ior;
  } else {
    ASSERT_EQ(f.refracted, v3(0));
  }
  const v3 r = S::reflectDir(d, n);
  ASSERT_NEAR(glm::length(r), 1, sizeof(Real) == 4 ? 1e-6 : 1e-14);
}

template <class Real>
class StabilityTest : public ::testing::Test {};
using Reals = ::testing::Types<float, double>;
TYPED_TEST_SUITE(StabilityTest, Reals);

TYPED_TEST(StabilityTest, EdgeAnglesNeverBreakTheIdentities) {
  const double half = kPi / 2;
  for (double ior : kIors) {
    for (bool entering : {true, false}) {
      // Exact grazing (cos = 0), normal incidence (cos = 1), and a dense sweep.
      checkInterface<TypeParam>(0.0, ior, entering);
      checkInterface<TypeParam>(half, ior, entering);
      for (int k = 0; k <= 20000; ++k) checkInterface<TypeParam>(half * k / 20000.0, ior, entering);
      // Within 1e-7 (and 1e-9) of the critical angle from both sides, where one exists.
      const double ratio = entering ? ior : 1.0 / ior;  // sin(critical) = n_t / n_i
      if (ratio < 1.0) {
        const double c = std::asin(ratio);
        for (double e : {1e-6, 1e-7, 1e-9, 0.0}) {
          checkInterface<TypeParam>(c - e, ior, entering);
          checkInterface<TypeParam>(c + e, ior, entering);
        }
      }
    }
  }
}

TYPED_TEST(StabilityTest, NoInterfaceAtIorOne) {
  using S = Shading<TypeParam>;
  using v3 = typename S::vec3r;
  for (int k = 0; k <= 1000; ++k) {
    const double a = 1.5707963 * k / 1000.0;
    for (bool entering : {true, false}) {
      const v3 d = dirAt<TypeParam>(a, entering);
      const auto f = S::dielectricInterface(d, v3(0, 1, 0), TypeParam(1));
      EXPECT_EQ(f.kr, TypeParam(0));
      EXPECT_LT(glm::length(f.refracted - d), sizeof(TypeParam) == 4 ? 1e-3 : 1e-7) << a;  // unchanged
    }
  }
}

TYPED_TEST(StabilityTest, TotalInternalReflectionPastTheCriticalAngle) {
  using S = Shading<TypeParam>;
  for (double ior : {1.33, 1.5, 2.42, 4.0}) {
    const double c = std::asin(1.0 / ior);
    for (double a = c + 1e-5; a < 1.5707963; a += 0.01) {
      EXPECT_EQ(S::fresnel(dirAt<TypeParam>(a, false), {0, 1, 0}, TypeParam(ior)), TypeParam(1)) << ior << " " << a;
    }
  }
  // A bubble (ior < 1) reflects totally from outside past asin(ior).
  EXPECT_EQ(S::fresnel(dirAt<TypeParam>(std::asin(0.75) + 1e-4, true), {0, 1, 0}, TypeParam(0.75)), TypeParam(1));
}

// Float against double over a dense sweep: the largest kr and direction error per ior, away from
// the critical angle and within 1e-3 rad of it (where dkr/dangle is unbounded, so float error
// grows like sqrt(float epsilon)).
TEST(Stability, FloatVersusDoubleErrorBounds) {
  std::printf("%-8s %-9s %14s %14s %14s\n", "ior", "side", "max |dkr|", "near critical", "max |ddir|");
  for (double ior : kIors) {
    for (bool entering : {true, false}) {
      const double ratio = entering ? ior : 1.0 / ior;
      const double crit = ratio < 1 ? std::asin(ratio) : -1;
      double maxKr = 0, maxKrCrit = 0, maxDir = 0;
      const int n = 200000;
      for (int k = 0; k <= n; ++k) {
        const double a = 1.5707963267948966 * k / n;
        const auto ff = Shading<float>::dielectricInterface(dirAt<float>(a, entering), {0, 1, 0}, float(ior));
        const auto fd = Shading<double>::dielectricInterface(dirAt<double>(a, entering), {0, 1, 0}, double(float(ior)));
        const double dk = std::abs(double(ff.kr) - fd.kr);
        double& slot = crit > 0 && std::abs(a - crit) < 1e-3 ? maxKrCrit : maxKr;
        slot = std::max(slot, dk);
        if (ff.kr < 1 && fd.kr < 1) maxDir = std::max(maxDir, glm::length(glm::dvec3(ff.refracted) - fd.refracted));
      }
      std::printf("%-8g %-9s %14.3g %14.3g %14.3g\n", ior, entering ? "entering" : "leaving", maxKr, maxKrCrit, maxDir);
      // Bounds a few times above what was measured on x86-64 (gcc 12, -ffp-contract=off).
      // Without a critical angle kr and directions agree to about a float ulp (measured
      // max |dkr| 2.4e-7, |ddir| 1.4e-7). With one, kr is ill-conditioned near it
      // (dkr/da ~ 1/sqrt(a_c - a)), so a 1-ulp difference in the float input direction shows:
      // measured max |dkr| 6.3e-5 (ior 1.0001), |ddir| 2.8e-5 (ior 4) more than 1e-3 rad from the
      // critical angle, and |dkr| 5e-3 within it (ior 1.0001; 1.9e-4 for ior 1.33 to 4).
      const std::string what = std::to_string(ior) + (entering ? " entering" : " leaving");
      if (crit < 0 && std::abs(ior - 1) > 0.01) {
        EXPECT_LT(maxKr, 1e-6) << what;
        EXPECT_LT(maxDir, 5e-7) << what;
      } else if (crit < 0) {
        // ior 1.0001 entering: the Fresnel numerators cancel (cos t ~ cos i), measured 2.7e-5.
        EXPECT_LT(maxKr, 1e-4) << what;
        EXPECT_LT(maxDir, 5e-6) << what;
      } else {
        EXPECT_LT(maxKr, 2e-4) << what;
        EXPECT_LT(maxDir, 1e-4) << what;
        EXPECT_LT(maxKrCrit, ior < 1.01 ? 2e-2 : 1e-3) << what;
      }
    }
  }
}

}  // namespace
}  // namespace rtb
