// Watertightness: rays through shared edges and vertices of a closed mesh must hit it.
#include <gtest/gtest.h>

#include <cmath>

#include "naive/naive_intersector.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

// A tessellated closed box (every face split into many triangles sharing edges and vertices).
FlatScene closedBox(int n) {
  Scene s;
  Mesh m;
  auto add = [&](glm::vec3 o, glm::vec3 du, glm::vec3 dv) {
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        auto p = [&](int a, int b) { return o + du * (float(a) / n) + dv * (float(b) / n); };
        const std::uint32_t base = std::uint32_t(m.positions.size());
        m.positions.insert(m.positions.end(), {p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)});
        m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
      }
  };
  const glm::vec3 x(2, 0, 0), y(0, 2, 0), z(0, 0, 2), lo(-1, -1, -1), hi(1, 1, 1);
  add(lo, x, y), add(lo, y, z), add(lo, z, x), add(hi, -y, -x), add(hi, -z, -y), add(hi, -x, -z);
  m.smooth = false;
  s.meshes.push_back(m);
  s.materials.push_back(Material{});
  return flatten(s);
}

template <bool W>
int countMisses(const FlatScene& box, bool throughVertices) {
  NaiveIntersector<float, W> isect(box);
  int misses = 0;
  // Rays from inside the box aimed at a grid line of a face (an edge shared by two quads) at a
  // varying position along it, or at a grid vertex (shared by up to six triangles).
  for (int k = 0; k < 4000; ++k) {
    const float a = float(k) * 0.61803398875f;
    const glm::vec3 o(0.31f * std::sin(a * 3.1f), 0.27f * std::cos(a * 1.7f), 0.23f * std::sin(a * 2.3f));
    const float u = -1 + 2 * float(k % 8) / 8, v = -1 + 2 * float((k / 8) % 8) / 8;
    const float along = throughVertices ? v : -1 + 2 * std::fmod(a, 1.0f);
    glm::vec3 target;
    switch (k % 3) {
      case 0:
        target = glm::vec3(u, along, 1);
        break;
      case 1:
        target = glm::vec3(-1, u, along);
        break;
      default:
        target = glm::vec3(along, 1, u);
        break;
    }
    const glm::vec3 d = glm::normalize(target - o);
    Hit<float> hit;
    if (!isect.intersect(o, d, hit)) ++misses;
  }
  return misses;
}

TEST(NaiveIntersector, WatertightTestNeverLeaksThroughEdgesOrVertices) {
  const FlatScene box = closedBox(8);
  const int mtEdge = countMisses<false>(box, false), mtVertex = countMisses<false>(box, true);
  const int wtEdge = countMisses<true>(box, false), wtVertex = countMisses<true>(box, true);
  std::printf("misses of 4000 rays into a closed box: Moeller-Trumbore edges %d, vertices %d; watertight %d, %d\n",
              mtEdge, mtVertex, wtEdge, wtVertex);
  EXPECT_EQ(wtEdge, 0);
  EXPECT_EQ(wtVertex, 0);
}

TEST(NaiveIntersector, WatertightAndMoellerTrumboreAgreeAwayFromEdges) {
  const FlatScene f = flatten(makeBuiltinScene("pen-glass"));
  NaiveIntersector<float, false> mt(f);
  NaiveIntersector<float, true> wt(f);
  int agree = 0, n = 0;
  for (int k = 0; k < 300; ++k) {
    const glm::vec3 o(0, 8, 16);
    const glm::vec3 d =
        glm::normalize(glm::vec3(-0.4f + 0.8f * float(k % 20) / 20, -0.45f + 0.5f * float(k / 20) / 15, -1));
    Hit<float> a, b;
    const bool ha = mt.intersect(o, d, a), hb = wt.intersect(o, d, b);
    ++n;
    if (ha == hb && (!ha || (a.tri == b.tri && std::abs(a.t - b.t) < 1e-4f * a.t && std::abs(a.b1 - b.b1) < 1e-3f)))
      ++agree;
  }
  EXPECT_GE(agree, n - 2);
}

}  // namespace
}  // namespace rtb
