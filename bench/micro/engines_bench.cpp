// Engine micro-benchmarks (Google Benchmark, in the style of Embree's benchmark mode): per
// configuration, scene generation and the BVH build happen once, outside the timed loop; each
// iteration is one render, timed by the engine's own render clock (manual time).
//
//   engines/pen-glass/<engine>/threads:N  the same image at 1 spp, depth 10 by naive and embree
//   scaling/pen-glass/embree/tile:S/threads:N   thread scaling at the scene's 1024x747
//   tess/<engine>/tess:T                  pen-glass:tess=T, from ~3k to ~4M triangles
//
// Extra arguments (after Google Benchmark's own): --width W --height H (pen-glass comparison,
// default 160x117), --tess-width W --tess-height H (scaling, default 80x58), --max-tess T
// (default 37: ~4.1M triangles), --naive-max-tess T (default 4: the naive engine is O(triangles) per ray).
// A summary (speedups, thread scaling, BVH bytes per triangle, peak RSS) follows the table.
#include <benchmark/benchmark.h>
#include <tbb/info.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "embree/embree_engine.h"
#include "naive/naive_engine.h"
#include "rtb/error.h"
#include "rtb/scene_loaders.h"

namespace {

struct Args {
  std::uint32_t width = 160, height = 117;
  std::uint32_t tessWidth = 80, tessHeight = 58;
  int maxTess = 37, naiveMaxTess = 4;
} g_args;

// Peak resident set size since the last resetPeakRss() (VmHWM), in bytes.
void resetPeakRss() { std::ofstream("/proc/self/clear_refs") << "5"; }
double peakRssBytes() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmHWM:") {
      double kib = 0;
      in >> kib;
      return kib * 1024.0;
    }
    in.ignore(1 << 20, '\n');
  }
  return 0;
}

double extra(const rtb::RenderResult& r, const std::string& key) {
  for (const auto& [k, v] : r.extra)
    if (k == key) return v;
  return 0;
}

// The scene and engine of the configuration being measured. Google Benchmark calls a benchmark
// function more than once (to pick the iteration count); the build is kept across those calls and
// dropped when the next configuration starts, so only one large scene is resident at a time.
struct Prepared {
  std::string key;
  rtb::FlatScene flat;
  rtb::RenderSettings settings;
  std::unique_ptr<rtb::Engine> engine;
  double buildSeconds = 0;
  std::size_t triangles = 0;
};
std::unique_ptr<Prepared> g_prepared;

// width, height 0: the scene's own resolution.
Prepared& prepare(const std::string& sceneSpec, const std::string& engine, std::uint32_t threads, std::uint32_t width,
                  std::uint32_t height, std::uint32_t tile) {
  const std::string key = sceneSpec + "/" + engine + "/" + std::to_string(threads) + "/" + std::to_string(tile) + "/" +
                          std::to_string(width) + "x" + std::to_string(height);
  if (g_prepared && g_prepared->key == key) return *g_prepared;
  g_prepared.reset();
  resetPeakRss();
  auto p = std::make_unique<Prepared>();
  p->key = key;
  {
    const rtb::Scene scene = rtb::makeBuiltinScene(sceneSpec);
    p->flat = rtb::flatten(scene);
    p->settings = scene.settings;
  }
  if (width) p->settings.width = width, p->settings.height = height;
  p->settings.spp = 1, p->settings.maxDepth = 10;
  p->triangles = p->flat.triangleCount();
  rtb::EngineOptions options;
  options.threads = threads;
  rtb::EmbreeConfig config;
  config.tileSize = tile;
  p->engine = engine == "embree" ? rtb::makeEmbreeEngine(options, config) : rtb::makeNaiveEngine(options);
  p->engine->build(p->flat);
  g_prepared = std::move(p);
  return *g_prepared;
}

struct Measured {
  double mrays = 0, mraysPerCpuSecond = 0, triangles = 0, bvhBytesPerTri = 0, embreePeakPerTri = 0, peakRss = 0,
         buildSeconds = 0;
};
std::map<std::string, Measured> g_measured;

// CPU time of all the process's threads: rays per CPU-second is robust to other load on a shared
// machine, where wall-clock rates are not.
double processCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

void runRenders(benchmark::State& state, Prepared& p, const std::string& name) {
  std::uint64_t rays = 0;
  double seconds = 0, cpuSeconds = 0;
  rtb::RenderResult last;
  for (auto _ : state) {
    const double cpu0 = processCpuSeconds();
    last = p.engine->render(p.settings, {});
    cpuSeconds += processCpuSeconds() - cpu0;
    rays += last.rays.total();
    seconds += last.renderSeconds;
    state.SetIterationTime(last.renderSeconds);
  }
  Measured m;
  m.mrays = seconds > 0 ? double(rays) / seconds / 1e6 : 0;
  m.mraysPerCpuSecond = cpuSeconds > 0 ? double(rays) / cpuSeconds / 1e6 : 0;
  m.embreePeakPerTri = p.triangles ? extra(last, "embree_peak_bytes") / double(p.triangles) : 0;
  m.triangles = double(p.triangles);
  m.bvhBytesPerTri = extra(last, "bvh_bytes_per_triangle");
  m.peakRss = peakRssBytes();
  m.buildSeconds = last.buildSeconds;
  g_measured[name] = m;
  state.counters["Mrays/s"] = m.mrays;
  state.counters["Mrays/cpu-s"] = m.mraysPerCpuSecond;
  state.counters["rays"] = double(last.rays.total());
  state.counters["tris"] = m.triangles;
  state.counters["build_s"] = m.buildSeconds;
  state.counters["threads"] = last.threads;
  if (m.bvhBytesPerTri > 0) state.counters["bvh_B/tri"] = m.bvhBytesPerTri;
  if (m.embreePeakPerTri > 0) state.counters["embree_peak_B/tri"] = m.embreePeakPerTri;
  state.counters["peak_rss_MiB"] = m.peakRss / double(1 << 20);
}

// pen-glass has ~3k triangles at tess=1 and ~3k*tess^2 above: 3.1M at 32, 4.1M at 37.
const int kTessLevels[] = {1, 2, 4, 8, 16, 32, 37};

std::uint32_t allThreads() { return std::uint32_t(tbb::info::default_concurrency()); }

void registerAll() {
  std::vector<std::uint32_t> threadCounts = {1};
  if (allThreads() > 1) threadCounts.push_back(allThreads());

  auto add = [](const std::string& name, std::string scene, std::string engine, std::uint32_t threads, std::uint32_t w,
                std::uint32_t h, bool slow, std::uint32_t tile = 16) {
    auto* b = benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& state) {
      try {
        runRenders(state, prepare(scene, engine, threads, w, h, tile), name);
      } catch (const rtb::Error& e) {
        state.SkipWithError(e.what());
      }
    });
    b->Unit(benchmark::kMillisecond)->UseManualTime();
    if (slow) b->Iterations(1);
  };

  add("engines/pen-glass/naive/threads:1", "pen-glass", "naive", 1, g_args.width, g_args.height, true);
  for (std::uint32_t t : threadCounts)
    add("engines/pen-glass/embree/threads:" + std::to_string(t), "pen-glass", "embree", t, g_args.width, g_args.height,
        false);

  // Thread scaling at the scene's own resolution (1024x747: 22M rays, ~3000 tiles), where the
  // image has enough tiles to balance the glass's expensive pixels over many threads.
  std::vector<std::uint32_t> scaling;
  for (std::uint32_t t = 1; t < allThreads(); t *= 2) scaling.push_back(t);
  scaling.push_back(allThreads());
  for (std::uint32_t t : scaling)
    add("scaling/pen-glass/embree/tile:16/threads:" + std::to_string(t), "pen-glass", "embree", t, 0, 0, false);
  for (std::uint32_t tile : {8u, 32u})
    add("scaling/pen-glass/embree/tile:" + std::to_string(tile) + "/threads:" + std::to_string(allThreads()),
        "pen-glass", "embree", allThreads(), 0, 0, false, tile);

  for (int tess : kTessLevels) {
    if (tess > g_args.maxTess) break;
    const std::string spec = "pen-glass:tess=" + std::to_string(tess);
    if (tess <= g_args.naiveMaxTess)
      add("tess/naive/tess:" + std::to_string(tess), spec, "naive", 1, g_args.tessWidth, g_args.tessHeight, true);
    for (std::uint32_t t : threadCounts)
      add("tess/embree/threads:" + std::to_string(t) + "/tess:" + std::to_string(tess), spec, "embree", t,
          g_args.tessWidth, g_args.tessHeight, false);
  }
}

void printSummary() {
  auto get = [](const std::string& k) -> const Measured* {
    auto it = g_measured.find(k);
    return it == g_measured.end() ? nullptr : &it->second;
  };
  const std::string all = std::to_string(allThreads());
  std::printf("\nSummary (pen-glass %ux%u, 1 spp, depth 10; %u hardware threads)\n", g_args.width, g_args.height,
              allThreads());
  const Measured* naive = get("engines/pen-glass/naive/threads:1");
  const Measured* e1 = get("engines/pen-glass/embree/threads:1");
  const Measured* en = get("engines/pen-glass/embree/threads:" + all);
  if (naive)
    std::printf("  naive   1 thread : %10.4f Mrays/s  %10.4f Mrays/cpu-s\n", naive->mrays, naive->mraysPerCpuSecond);
  if (e1) std::printf("  embree  1 thread : %10.4f Mrays/s  %10.4f Mrays/cpu-s\n", e1->mrays, e1->mraysPerCpuSecond);
  if (en && allThreads() > 1)
    std::printf("  embree %2s threads: %10.4f Mrays/s  %10.4f Mrays/cpu-s\n", all.c_str(), en->mrays,
                en->mraysPerCpuSecond);
  if (naive && e1)
    std::printf("  speedup embree(1 thread) / naive : %8.1fx wall, %.1fx per CPU-second (target >= 100x)\n",
                e1->mrays / naive->mrays, e1->mraysPerCpuSecond / naive->mraysPerCpuSecond);
  if (naive && en)
    std::printf("  speedup embree(%s threads) / naive : %7.1fx\n", all.c_str(), en->mrays / naive->mrays);
  if (e1 && en && allThreads() > 1)
    std::printf("  thread scaling embree %s threads / 1 thread : %.2fx\n", all.c_str(), en->mrays / e1->mrays);

  std::printf("\nThread scaling (pen-glass at its own 1024x747, 1 spp, depth 10)\n");
  const Measured* s1 = get("scaling/pen-glass/embree/tile:16/threads:1");
  for (std::uint32_t t = 1;; t = std::min(t * 2, allThreads())) {
    const Measured* m = get("scaling/pen-glass/embree/tile:16/threads:" + std::to_string(t));
    if (m && s1)
      std::printf("  tile 16, %3u threads: %9.3f Mrays/s  %6.2fx one thread\n", t, m->mrays, m->mrays / s1->mrays);
    if (t == allThreads()) break;
  }
  for (std::uint32_t tile : {8u, 32u}) {
    const Measured* m = get("scaling/pen-glass/embree/tile:" + std::to_string(tile) + "/threads:" + all);
    if (m && s1)
      std::printf("  tile %2u, %3s threads: %9.3f Mrays/s  %6.2fx one thread\n", tile, all.c_str(), m->mrays,
                  m->mrays / s1->mrays);
  }

  std::printf("\nTessellation scaling (pen-glass:tess=T, %ux%u, 1 spp, depth 10)\n", g_args.tessWidth,
              g_args.tessHeight);
  std::printf("  %5s %10s %12s %12s %12s %9s %9s %11s %10s %10s\n", "tess", "triangles", "naive Mr/s", "embree1 Mr/s",
              ("embree" + all + " Mr/s").c_str(), "scaling", "BVH B/tri", "build B/tri", "build s", "peak MiB");
  for (int tess : kTessLevels) {
    if (tess > g_args.maxTess) break;
    const std::string t = std::to_string(tess);
    const Measured* n = get("tess/naive/tess:" + t);
    const Measured* a = get("tess/embree/threads:1/tess:" + t);
    const Measured* b = get("tess/embree/threads:" + all + "/tess:" + t);
    if (!a && !n) continue;
    const Measured* any = a ? a : n;
    std::printf("  %5d %10.0f %12s %12.3f %12.3f %9.2f %9.1f %11.1f %10.3f %10.0f\n", tess, any->triangles,
                n ? std::to_string(n->mrays).substr(0, 10).c_str() : "-", a ? a->mrays : 0.0, b ? b->mrays : 0.0,
                a && b ? b->mrays / a->mrays : 0.0, a ? a->bvhBytesPerTri : 0.0, a ? a->embreePeakPerTri : 0.0,
                a ? a->buildSeconds : 0.0, (b ? b : any)->peakRss / double(1 << 20));
  }
}

bool parseArg(int& i, int argc, char** argv, const char* flag, std::uint32_t& out) {
  if (std::strcmp(argv[i], flag) != 0 || i + 1 >= argc) return false;
  out = std::uint32_t(std::strtoul(argv[++i], nullptr, 10));
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    std::uint32_t v = 0;
    if (parseArg(i, argc, argv, "--width", g_args.width) || parseArg(i, argc, argv, "--height", g_args.height) ||
        parseArg(i, argc, argv, "--tess-width", g_args.tessWidth) ||
        parseArg(i, argc, argv, "--tess-height", g_args.tessHeight))
      continue;
    if (parseArg(i, argc, argv, "--max-tess", v)) {
      g_args.maxTess = int(v);
      continue;
    }
    if (parseArg(i, argc, argv, "--naive-max-tess", v)) {
      g_args.naiveMaxTess = int(v);
      continue;
    }
    std::fprintf(stderr, "rtb_engines_bench: unknown argument '%s'\n", argv[i]);
    return 2;
  }
  registerAll();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  g_prepared.reset();
  printSummary();
  return 0;
}
