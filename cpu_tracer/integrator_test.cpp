// Analytic scenes whose exact answer is known, rendered by the shared integrator through the
// naive intersector, in float and double.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "naive/naive_intersector.h"

namespace rtb {
namespace {

Mesh quad(glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d, glm::vec3 n, std::uint32_t material) {
  Mesh m;
  m.positions = {a, b, c, d};
  m.indices = {0, 1, 2, 0, 2, 3};
  m.normals = std::vector<glm::vec3>(6, n);
  m.uvs = std::vector<glm::vec2>(6, glm::vec2(0));
  m.material = material;
  return m;
}

Scene cameraAt(glm::vec3 eye, glm::vec3 forward) {
  Scene s;
  glm::vec3 back = -glm::normalize(forward);
  glm::vec3 right = glm::normalize(glm::cross(glm::vec3(0, 1, 0), back));
  if (!(glm::length(right) > 0.5f)) right = glm::vec3(1, 0, 0);
  glm::vec3 up = glm::cross(back, right);
  s.camera.cameraToWorld = glm::mat4(glm::vec4(right, 0), glm::vec4(up, 0), glm::vec4(back, 0), glm::vec4(eye, 1));
  s.camera.fovDeg = 30;
  s.background = glm::vec3(0);
  return s;
}

template <class Real>
Image render(const Scene& scene, const RenderSettings& st, RayCounts& rays) {
  const FlatScene flat = flatten(scene);
  NaiveIntersector<Real> isect(flat);
  WhittedIntegrator<Real, NaiveIntersector<Real>> integ(flat, isect, st);
  Image img(st.width, st.height);  // one loop over all spp per pixel, as no engine renders
  for (std::uint32_t j = 0; j < st.height; ++j)
    for (std::uint32_t i = 0; i < st.width; ++i) img.set(i, j, integ.renderPixel(i, j, rays));
  return img;
}

template <class Real>
class IntegratorTest : public ::testing::Test {};
using Reals = ::testing::Types<float, double>;
TYPED_TEST_SUITE(IntegratorTest, Reals);

// A diffuse plane filling the view under a distant light: every pixel is albedo * E * cos(theta).
TYPED_TEST(IntegratorTest, DiffusePlaneUnderDistantLight) {
  Scene s = cameraAt({0, 5, 0}, {0, -1, 0.001f});
  Material m;
  m.albedo = glm::vec3(0.5f, 0.25f, 0.125f);
  s.materials.push_back(m);
  s.meshes.push_back(quad({-100, 0, -100}, {100, 0, -100}, {100, 0, 100}, {-100, 0, 100}, {0, 1, 0}, 0));
  Light l;
  l.direction = glm::normalize(glm::vec3(1, -2, 0));
  l.intensity = 2;
  s.lights.push_back(l);
  RenderSettings st;
  st.width = 9, st.height = 7, st.spp = 4, st.maxDepth = 3;
  RayCounts rays;
  const Image img = render<TypeParam>(s, st, rays);
  const double cosT = 2 / std::sqrt(5.0);
  for (std::uint32_t j = 0; j < st.height; ++j)
    for (std::uint32_t i = 0; i < st.width; ++i) {
      const glm::vec3 c = img.at(i, j);
      EXPECT_NEAR(c.x, 0.5 * 2 * cosT, 1e-6);
      EXPECT_NEAR(c.y, 0.25 * 2 * cosT, 1e-6);
      EXPECT_NEAR(c.z, 0.125 * 2 * cosT, 1e-6);
    }
  EXPECT_EQ(rays.primary, 9u * 7u * 4u);
  EXPECT_EQ(rays.shadow, rays.primary);
  EXPECT_EQ(rays.reflection + rays.refraction, 0u);
}

// A point light at distance r over the plane: irradiance I / (4 pi r^2) at normal incidence.
TYPED_TEST(IntegratorTest, PointLightFalloff) {
  Scene s = cameraAt({0, 5, 0}, {0, -1, 0.001f});
  Material m;
  m.albedo = glm::vec3(1);
  s.materials.push_back(m);
  s.meshes.push_back(quad({-100, 0, -100}, {100, 0, -100}, {100, 0, 100}, {-100, 0, 100}, {0, 1, 0}, 0));
  Light l;
  l.type = LightType::Point;
  l.position = glm::vec3(0, 3, 0);
  l.intensity = 100;
  s.lights.push_back(l);
  RenderSettings st;
  st.width = st.height = 1;
  RayCounts rays;
  const Image img = render<TypeParam>(s, st, rays);
  EXPECT_NEAR(img.at(0, 0).x, 100 / (4 * kPi * 9), 1e-4);
}

// A closed glass slab between the camera and a lit diffuse wall, viewed at normal incidence:
// the pixel is the sum over the internal bounces that fit in max_depth, each crossing of an
// interface transmitting 1 - R and reflecting R, R = ((n-1)/(n+1))^2.
TYPED_TEST(IntegratorTest, DielectricSlabTransmitsTheAnalyticFraction) {
  const float ior = 1.5f;
  Scene s = cameraAt({0, 0, 10}, {0, 0, -1});
  Material glass;
  glass.type = MaterialType::Dielectric;
  glass.ior = ior;
  glass.castsShadow = false;
  Material wall;
  wall.albedo = glm::vec3(0.8f);
  s.materials = {glass, wall};
  // Slab z in [-1, 1], a box with outward normals.
  const float h = 50;
  s.meshes.push_back(quad({-h, -h, 1}, {h, -h, 1}, {h, h, 1}, {-h, h, 1}, {0, 0, 1}, 0));
  s.meshes.push_back(quad({-h, -h, -1}, {h, -h, -1}, {h, h, -1}, {-h, h, -1}, {0, 0, -1}, 0));
  s.meshes.push_back(quad({-h, -h, -5}, {h, -h, -5}, {h, h, -5}, {-h, h, -5}, {0, 0, 1}, 1));
  Light l;
  l.direction = glm::vec3(0, 0, -1);
  l.intensity = 1;
  s.lights.push_back(l);
  const double R = std::pow((ior - 1.0) / (ior + 1.0), 2.0), L = 0.8;
  for (std::uint32_t maxDepth : {0u, 1u, 2u, 3u, 4u, 6u, 10u}) {
    // inside(d): a ray cast at depth d inside the slab, heading to the far face.
    std::function<double(std::uint32_t, bool)> inside = [&](std::uint32_t d, bool towardsWall) -> double {
      if (d > maxDepth) return 0;
      const double through = towardsWall ? (d + 1 <= maxDepth ? L : 0) : 0;  // exits: wall or camera side
      return R * inside(d + 1, !towardsWall) + (1 - R) * through;
    };
    const double expected = (1 - R) * inside(1, true);  // front face: reflected part sees black
    RenderSettings st;
    st.width = st.height = 1, st.maxDepth = maxDepth;
    RayCounts rays;
    const Image img = render<TypeParam>(s, st, rays);
    EXPECT_NEAR(img.at(0, 0).x, expected, 2e-6) << "max_depth " << maxDepth;
  }
}

// Two parallel mirrors facing each other, camera between them looking along the normal: every
// ray bounces until max_depth, one reflection ray per level; the pixel is background * tint^depth.
TYPED_TEST(IntegratorTest, FacingMirrorsReachMaxDepth) {
  Scene s = cameraAt({0, 0, 0}, {0, 0, -1});
  Material mirror;
  mirror.type = MaterialType::Mirror;
  mirror.albedo = glm::vec3(0.5f);
  s.materials.push_back(mirror);
  s.background = glm::vec3(1);
  const float h = 1e4f;
  s.meshes.push_back(quad({-h, -h, -2}, {h, -h, -2}, {h, h, -2}, {-h, h, -2}, {0, 0, 1}, 0));
  s.meshes.push_back(quad({-h, -h, 2}, {h, -h, 2}, {h, h, 2}, {-h, h, 2}, {0, 0, -1}, 0));
  for (std::uint32_t maxDepth : {0u, 1u, 5u, 31u, 64u}) {
    RenderSettings st;
    st.width = st.height = 1, st.maxDepth = maxDepth;
    RayCounts rays;
    const Image img = render<TypeParam>(s, st, rays);
    EXPECT_EQ(rays.primary, 1u);
    EXPECT_EQ(rays.reflection, maxDepth);
    EXPECT_NEAR(img.at(0, 0).x, std::pow(0.5, maxDepth + 1), 1e-7);
  }
}

}  // namespace
}  // namespace rtb
