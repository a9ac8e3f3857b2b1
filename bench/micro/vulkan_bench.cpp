// Micro-benchmarks of the Vulkan engine. GPU time comes from the engine's timestamp queries and is
// reported as Google Benchmark manual time; a counted render before the timed loop gives the ray
// count, and the timed renders run without counters (the timing configuration). Options (after
// Google Benchmark's own): --scenes=a,b --modes=auto,query,pipeline --size=WxH --spp=1,64
// --depth=10 --tess=1,2,4,8 (build scaling) --device=N.
//
//   vulkan_bench --size=1024x747 --spp=1,64 --benchmark_format=json
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "gpu_tracer/vulkan_engine.h"
#include "rtb/error.h"
#include "rtb/scene_loaders.h"

namespace {

struct Config {
  std::vector<std::string> scenes{"pen-glass"};
  std::vector<std::string> modes{"auto"};
  std::uint32_t width = 1024, height = 747;
  std::vector<std::uint32_t> spp{1, 64};
  std::uint32_t depth = 10;
  std::vector<std::uint32_t> tess{1, 2, 4, 8};
  int device = -1;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

std::vector<std::uint32_t> splitUints(const std::string& s) {
  std::vector<std::uint32_t> out;
  for (const auto& v : split(s)) out.push_back(std::uint32_t(std::stoul(v)));
  return out;
}

Config parse(int argc, char** argv) {
  Config c;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* key) -> const char* {
      const std::size_t n = std::strlen(key);
      return a.compare(0, n, key) == 0 ? a.c_str() + n : nullptr;
    };
    if (const char* v = value("--scenes="))
      c.scenes = split(v);
    else if (const char* v = value("--modes="))
      c.modes = split(v);
    else if (const char* v = value("--spp="))
      c.spp = splitUints(v);
    else if (const char* v = value("--tess="))
      c.tess = splitUints(v);
    else if (const char* v = value("--depth="))
      c.depth = std::uint32_t(std::stoul(v));
    else if (const char* v = value("--device="))
      c.device = std::stoi(v);
    else if (const char* v = value("--size=")) {
      if (std::sscanf(v, "%ux%u", &c.width, &c.height) != 2) throw rtb::Error("--size: expected WxH, got " + a);
    } else {
      throw rtb::Error("unknown option " + a + " (see the comment at the top of vulkan_bench.cpp)");
    }
  }
  return c;
}

// Engines are expensive to create (instance, device, pipelines); one per (mode, counting),
// released before main returns (at static destruction the driver may already be gone).
std::map<std::pair<std::string, bool>, std::unique_ptr<rtb::Engine>> g_engines;
rtb::Engine& engine(const Config& c, const std::string& mode, bool countRays) {
  auto& e = g_engines[{mode, countRays}];
  if (!e) {
    rtb::EngineOptions o;
    o.mode = mode;
    o.device = c.device;
    o.countRays = countRays;
    e = rtb::makeVulkanEngine(o);
  }
  return *e;
}

void renderBenchmark(benchmark::State& state, const Config& c, const std::string& sceneName, const std::string& mode,
                     std::uint32_t spp) {
  const rtb::Scene scene = rtb::makeBuiltinScene(sceneName);
  const rtb::FlatScene flat = rtb::flatten(scene);
  rtb::RenderSettings s = scene.settings;
  s.width = c.width, s.height = c.height, s.spp = spp, s.maxDepth = c.depth;
  rtb::Engine& counted = engine(c, mode, true);
  counted.build(flat);
  const rtb::RenderResult ref = counted.render(s, {});  // warm-up and ray count
  rtb::Engine& timed = engine(c, mode, false);
  timed.build(flat);
  timed.render(s, {});  // warm-up: pipeline creation, first-touch allocations
  double total = 0;
  for (auto _ : state) {
    const rtb::RenderResult r = timed.render(s, {});
    state.SetIterationTime(r.renderSeconds);
    total += r.renderSeconds;
  }
  const double mean = total / double(state.iterations());
  const double rays = double(ref.rays.total());
  state.counters["rays"] = rays;
  state.counters["Mrays/s"] = rays / mean * 1e-6;
  state.counters["Mrays/s_counted"] = rays / ref.renderSeconds * 1e-6;
  state.counters["build_ms"] = ref.buildSeconds * 1e3;
  state.SetLabel(ref.engine + " on " + ref.device);
}

void buildBenchmark(benchmark::State& state, const Config& c, const std::string& sceneSpec, const std::string& mode) {
  const rtb::FlatScene flat = rtb::flatten(rtb::makeBuiltinScene(sceneSpec));
  rtb::Engine& e = engine(c, mode, false);
  e.build(flat);  // warm-up
  rtb::VulkanBuildStats sum;
  for (auto _ : state) {
    e.build(flat);
    const rtb::VulkanBuildStats& b = *rtb::vulkanBuildStats(e);
    state.SetIterationTime((b.blasMs + b.compactMs + b.tlasMs) * 1e-3);
    sum.blasMs += b.blasMs, sum.compactMs += b.compactMs, sum.tlasMs += b.tlasMs;
    sum = {sum.blasMs,       sum.compactMs, sum.tlasMs,  0,          b.blasBytes,
           b.compactedBytes, b.tlasBytes,   b.blasCount, b.triangles};
  }
  const double n = double(state.iterations());
  state.counters["triangles"] = double(sum.triangles);
  state.counters["blas_ms"] = sum.blasMs / n;
  state.counters["compact_ms"] = sum.compactMs / n;
  state.counters["tlas_ms"] = sum.tlasMs / n;
  state.counters["blas_MiB"] = double(sum.blasBytes) / (1 << 20);
  state.counters["compacted_MiB"] = double(sum.compactedBytes) / (1 << 20);
  state.counters["Mtris/s"] = double(sum.triangles) / ((sum.blasMs + sum.compactMs + sum.tlasMs) / n * 1e-3) * 1e-6;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  try {
    static const Config c = parse(argc, argv);
    for (const auto& mode : c.modes) {
      engine(c, mode, true);  // fail early, with one line, when the device cannot run this mode
      for (const auto& scene : c.scenes)
        for (std::uint32_t spp : c.spp) {
          const std::string name = "Render/" + scene + "/" + mode + "/" + std::to_string(c.width) + "x" +
                                   std::to_string(c.height) + "/spp:" + std::to_string(spp) +
                                   "/depth:" + std::to_string(c.depth);
          benchmark::RegisterBenchmark(name.c_str(),
                                       [=](benchmark::State& st) { renderBenchmark(st, c, scene, mode, spp); })
              ->UseManualTime()
              ->Unit(benchmark::kMillisecond);
        }
      for (const auto& scene : c.scenes)
        for (std::uint32_t t : c.tess) {
          const std::string spec = scene + ":tess=" + std::to_string(t);
          benchmark::RegisterBenchmark(("Build/" + spec + "/" + mode).c_str(),
                                       [=](benchmark::State& st) { buildBenchmark(st, c, spec, mode); })
              ->UseManualTime()
              ->Unit(benchmark::kMillisecond);
        }
    }
    benchmark::RunSpecifiedBenchmarks();
  } catch (const rtb::Error& e) {
    g_engines.clear();
    std::fprintf(stderr, "vulkan_bench: %s\n", e.what());
    return 1;
  }
  g_engines.clear();
  benchmark::Shutdown();
  return 0;
}
