// How parsing and planning grow with the size of what strangers send: a sweep of n points (parsed,
// expanded and partitioned onto 64 shards by predicted cost) and a scene of n materials, at
// n = 10^4, 10^5, 10^6. Each must grow at most as n log n (Google Benchmark fits the complexity:
// the "BigO" line). rtbench's own start, through Google Benchmark to the first point, is timed by
// scripts/sweep_scaling.py.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <benchmark/benchmark.h>

#include "rtb/scene_loaders.h"
#include "rtbench_shard.h"
#include "rtbench_sweep.h"

namespace {

// n points in a few hundred bytes: 1000 depths (0..999) x n/1000 spp.
std::string sweepOf(std::int64_t n) {
  std::string depths, spp;
  for (int d = 0; d < 1000; ++d) depths += (d ? "," : "") + std::to_string(d);
  for (std::int64_t k = 1; k <= n / 1000; ++k) spp += (k > 1 ? "," : "") + std::to_string(k);
  return R"({"engines": ["naive"], "scenes": ["mirror-box"], "sizes": ["8x6"], "reference": false, "depths": [)" +
         depths + "], \"spp\": [" + spp + "]}";
}

void BM_SweepParseAndPlan(benchmark::State& state) {
  const std::string text = sweepOf(state.range(0));
  std::size_t points = 0;
  for (auto _ : state) {
    const rtb::bench::SweepFile file = rtb::bench::parseSweepJson(text, "scaling.json");
    const std::vector<rtb::bench::SweepPoint> all = rtb::bench::planPoints(file.sweeps);
    rtb::bench::Predictions predictions;
    for (std::size_t i = 0; i < all.size(); i += 2) predictions[all[i].settingsKey()] = double(i % 97);
    const rtb::bench::Plan plan = rtb::bench::partition(all, 64, predictions);
    points = plan.points.size();
    benchmark::DoNotOptimize(plan.shard.data());
  }
  state.counters["points"] = double(points);
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_SweepParseAndPlan)
    ->RangeMultiplier(10)
    ->Range(10000, 1000000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oNLogN);

// A scene of n materials (and one mesh using the last), parsed from text.
void BM_SceneOfNMaterials(benchmark::State& state) {
  const auto dir = std::filesystem::temp_directory_path() / ("rtb_scaling_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "quad.geo") << "1 4 0 1 2 3 0 0 0 1 0 0 1 1 0 0 1 0 0 0 1 0 0 1 0 0 1 0 0 1 0 0 1 0 1 1 0 1";
  const std::int64_t n = state.range(0);
  std::string text = R"({"camera": {"camera_to_world": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5,1]}, "materials": {)";
  for (std::int64_t k = 0; k < n; ++k)
    text += (k ? ", " : "") + std::string("\"m") + std::to_string(k) + R"(": {"albedo": [0.5, 0.5, 0.5]})";
  text += R"(}, "meshes": [{"file": "quad.geo", "material": "m)" + std::to_string(n - 1) + R"("}]})";
  for (auto _ : state) {
    const rtb::Scene s = rtb::parseSceneJson(text, "scaling.json", dir.string());
    benchmark::DoNotOptimize(s.materials.size());
  }
  state.counters["bytes"] = double(text.size());
  state.SetComplexityN(n);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_SceneOfNMaterials)
    ->RangeMultiplier(10)
    ->Range(10000, 1000000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oNLogN);

}  // namespace

BENCHMARK_MAIN();
