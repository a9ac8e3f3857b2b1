#include "rtb/flip.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "rtb/error.h"

namespace rtb {
namespace {

Image uniform(std::uint32_t w, std::uint32_t h, glm::vec3 c) {
  Image img(w, h);
  for (std::uint32_t j = 0; j < h; ++j)
    for (std::uint32_t i = 0; i < w; ++i) img.set(i, j, c);
  return img;
}

Image noise(std::uint32_t w, std::uint32_t h, unsigned seed, float amplitude, const Image* base = nullptr) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-amplitude, amplitude);
  Image img = base ? *base : uniform(w, h, glm::vec3(0.5f));
  for (float& v : img.rgb) v = std::clamp(v + u(rng), 0.0f, 1.0f);
  return img;
}

TEST(Flip, IdenticalImagesAreZero) {
  const Image a = noise(40, 30, 1, 0.5f);
  const FlipResult r = computeFlip(a, a);
  EXPECT_EQ(r.mean, 0.0);
  for (float e : r.errorMap) EXPECT_EQ(e, 0.0f);
}

// The paper normalizes colour error so the largest difference, green vs blue, is exactly 1.
TEST(Flip, GreenVersusBlueIsOne) {
  const FlipResult r = computeFlip(uniform(24, 24, {0, 1, 0}), uniform(24, 24, {0, 0, 1}));
  EXPECT_NEAR(r.mean, 1.0, 1e-6);
  for (float e : r.errorMap) EXPECT_NEAR(e, 1.0f, 1e-5f);
}

// Black vs white, uniform (no features): HyAB distance 100 in Hunt-adjusted L*a*b*, mapped with the
// paper's qc = 0.7, pc = 0.4, pt = 0.95 and cmax from the published CIELAB (D65) values of sRGB
// green (87.7347, -86.1827, 83.1793) and blue (32.2970, 79.1875, -107.8602).
TEST(Flip, BlackVersusWhiteMatchesThePaperFormula) {
  const double gL = 87.7347, ga = -86.1827 * 0.01 * gL, gb = 83.1793 * 0.01 * gL;
  const double bL = 32.2970, ba = 79.1875 * 0.01 * bL, bb = -107.8602 * 0.01 * bL;
  const double cmax = std::pow(std::abs(gL - bL) + std::hypot(ga - ba, gb - bb), 0.7);
  const double e = std::pow(100.0, 0.7), pcmax = 0.4 * cmax;
  ASSERT_GT(e, pcmax);
  const double expected = 0.95 + (e - pcmax) / (cmax - pcmax) * 0.05;
  const FlipResult r = computeFlip(uniform(20, 20, {0, 0, 0}), uniform(20, 20, {1, 1, 1}));
  EXPECT_NEAR(r.mean, expected, 2e-4);
  EXPECT_GT(r.mean, 0.96);
  EXPECT_LT(r.mean, 0.97);
}

TEST(Flip, IsSymmetric) {
  const Image a = noise(33, 21, 2, 0.5f), b = noise(33, 21, 3, 0.5f);
  const FlipResult ab = computeFlip(a, b), ba = computeFlip(b, a);
  EXPECT_NEAR(ab.mean, ba.mean, 1e-12);
  for (std::size_t i = 0; i < ab.errorMap.size(); ++i) EXPECT_NEAR(ab.errorMap[i], ba.errorMap[i], 1e-6f);
}

TEST(Flip, GrowsWithNoiseAndStaysInRange) {
  const Image base = uniform(48, 32, glm::vec3(0.5f));
  double previous = 0;
  for (float amplitude : {0.01f, 0.05f, 0.2f, 0.5f}) {
    const FlipResult r = computeFlip(base, noise(48, 32, 4, amplitude, &base));
    EXPECT_GT(r.mean, previous) << "amplitude " << amplitude;
    previous = r.mean;
    for (float e : r.errorMap) {
      EXPECT_GE(e, 0.0f);
      EXPECT_LE(e, 1.0f);
    }
  }
}

// A vertical black/white edge moved by two pixels: the difference is an edge feature, so the error
// sits at the two edge positions and falls to zero far away from them.
TEST(Flip, ShiftedEdgeErrorIsLocal) {
  const std::uint32_t w = 64, h = 16;
  Image a(w, h), b(w, h);
  for (std::uint32_t j = 0; j < h; ++j)
    for (std::uint32_t i = 0; i < w; ++i) {
      a.set(i, j, glm::vec3(i >= 32 ? 1.0f : 0.0f));
      b.set(i, j, glm::vec3(i >= 34 ? 1.0f : 0.0f));
    }
  const FlipResult r = computeFlip(a, b);
  auto at = [&](std::uint32_t i) { return r.errorMap[8 * w + i]; };
  EXPECT_GT(at(33), 0.5f);  // black in one image, white in the other
  EXPECT_LT(at(2), 1e-3f);
  EXPECT_LT(at(62), 1e-3f);
  EXPECT_GT(at(28), at(10));  // the feature term spreads the error around the edge
}

TEST(Flip, NonFiniteAndOverOneAreClampedLikeADisplay) {
  Image a = uniform(16, 16, glm::vec3(1.0f)), b = uniform(16, 16, glm::vec3(7.0f));
  EXPECT_EQ(computeFlip(a, b).mean, 0.0);  // both display as white
}

TEST(Flip, RejectsSizeMismatch) {
  EXPECT_THROW(computeFlip(Image(4, 4), Image(4, 5)), Error);
  EXPECT_THROW(computeFlip(Image(), Image()), Error);
}

}  // namespace
}  // namespace rtb
