// Micro-benchmarks of the contract math every engine shares (common/shading/ and the naive
// Moeller-Trumbore test): ray-triangle, Fresnel / refraction, PCG sample offsets. Inputs are
// precomputed arrays walked in order so the loop measures the function, not the input generation.
#include <cstdint>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "naive/naive_intersector.h"
#include "rtb/shading.h"

namespace {

constexpr std::size_t kCount = 4096;  // fits in L1/L2: measures arithmetic, not memory

template <class Real>
struct TriangleCase {
  using vec3r = typename rtb::Shading<Real>::vec3r;
  std::vector<vec3r> v0, e1, e2, o, d;
  explicit TriangleCase(double hitFraction) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1), h(0, 1);
    for (std::size_t k = 0; k < kCount; ++k) {
      const vec3r a(u(rng), u(rng), -3), b(u(rng), u(rng), -3), c(u(rng), u(rng), -3);
      v0.push_back(a), e1.push_back(b - a), e2.push_back(c - a);
      o.push_back(vec3r(0));
      // Aim at the centroid for a hit, or well outside for a miss.
      const vec3r target = h(rng) < hitFraction ? (a + b + c) / Real(3) : vec3r(5, 5, -3);
      d.push_back(glm::normalize(target));
    }
  }
};

template <class Real>
void BM_RayTriangle(benchmark::State& state) {
  const TriangleCase<Real> c(double(state.range(0)) / 100.0);
  std::size_t k = 0, hits = 0;
  Real t = 0, u = 0, v = 0;
  for (auto _ : state) {
    hits += rtb::NaiveIntersector<Real>::hitTriangle(c.v0[k], c.e1[k], c.e2[k], c.o[k], c.d[k],
                                                     std::numeric_limits<Real>::infinity(), t, u, v);
    benchmark::DoNotOptimize(t);
    k = (k + 1) % kCount;
  }
  benchmark::DoNotOptimize(hits);
  state.SetItemsProcessed(state.iterations());
  state.counters["hit_fraction"] = double(hits) / double(state.iterations());
}
BENCHMARK(BM_RayTriangle<float>)->Arg(0)->Arg(50)->Arg(100)->ArgName("hit%");
BENCHMARK(BM_RayTriangle<double>)->Arg(0)->Arg(50)->Arg(100)->ArgName("hit%");

template <class Real>
struct DirectionCase {
  using vec3r = typename rtb::Shading<Real>::vec3r;
  std::vector<vec3r> d, n;
  DirectionCase() {
    std::mt19937 rng(11);
    std::normal_distribution<double> g;
    for (std::size_t k = 0; k < kCount; ++k) {
      d.push_back(glm::normalize(vec3r(g(rng), g(rng), g(rng))));
      n.push_back(glm::normalize(vec3r(g(rng), g(rng), g(rng))));  // both sides, incl. total internal reflection
    }
  }
};

template <class Real>
void BM_Fresnel(benchmark::State& state) {
  const DirectionCase<Real> c;
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(rtb::Shading<Real>::fresnel(c.d[k], c.n[k], Real(1.5)));
    k = (k + 1) % kCount;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Fresnel<float>);
BENCHMARK(BM_Fresnel<double>);

// Fresnel and refraction together, as the integrator calls them at every dielectric hit.
template <class Real>
void BM_DielectricInterface(benchmark::State& state) {
  const DirectionCase<Real> c;
  std::size_t k = 0;
  for (auto _ : state) {
    auto f = rtb::Shading<Real>::dielectricInterface(c.d[k], c.n[k], Real(1.5));
    benchmark::DoNotOptimize(f);
    k = (k + 1) % kCount;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DielectricInterface<float>);
BENCHMARK(BM_DielectricInterface<double>);

void BM_PcgHash(benchmark::State& state) {
  rtb::uint v = 0;
  for (auto _ : state) {
    v = rtb::pcgHash(v);
    benchmark::DoNotOptimize(v);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PcgHash);

// The per-sample offset of DESIGN §2 (three chained hashes plus the second coordinate's).
void BM_SampleOffset(benchmark::State& state) {
  rtb::uint pixel = 0;
  for (auto _ : state) {
    rtb::vec2 o = rtb::sampleOffset(pixel, pixel & 63u, 0u, 64u);
    benchmark::DoNotOptimize(o);
    ++pixel;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SampleOffset);

}  // namespace

BENCHMARK_MAIN();
