// The CPU ceiling: the rays an Embree render traces, dumped once per scene
// (embree_rays.h), traced again with no shading by each method of embree_ray_methods.h, against
// the whole Embree engine (single rays and packets) rendering the same image, in one process so
// that the ratios engine / ceiling compare runs on the same machine under the same load.
//
//   ceiling/<scene>/<kind>/<method>/threads:N       Rays/s of one kind's rays (real time)
//   engine/<scene>/depth:D/trace:<t>/threads:N      Rays/s of the engine, t = single, packet, wavefront
//
// Extra arguments (after Google Benchmark's own): --width W --height H (default 512x374, 1 spp),
// --scenes a,b (default pen-glass,pen-glass:tess=8), --threads 1,2 (default 1 and all cores),
// --depths 0,10 (engine). One thread is timed in CPU seconds (the ceiling's in its own thread, the
// engine's over the process), several in wall seconds. Run with --benchmark_repetitions=R
// --benchmark_enable_random_interleaving so the repetitions of every figure interleave; the summary after the table
// gives medians over the repetitions and the ratios of the medians. scripts/ceiling.sh makes results/cpu-2core/ceiling.
#include <benchmark/benchmark.h>
#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "embree/embree_device.h"
#include "embree/embree_engine.h"
#include "embree_ray_methods.h"
#include "embree_rays.h"
#include "rtb/error.h"
#include "rtb/scene_loaders.h"

namespace {

using namespace rtb;
using namespace rtb::bench;  // its RayKind (by hit kind) is spelt bench::RayKind: rtb has one too (rtb/ray_record.h)

struct Args {
  std::uint32_t width = 512, height = 374;
  std::vector<std::string> scenes = {"pen-glass", "pen-glass:tess=8"};
  std::vector<std::uint32_t> threads, depths = {0, 10};
} g_args;

// One scene, kept for the whole run so that interleaved repetitions find it built.
struct Prepared {
  FlatScene flat;
  RenderSettings settings;  // depth 10; engines override maxDepth
  std::unique_ptr<EmbreeDevice> device;
  std::unique_ptr<EmbreeIntersector> isect;
  DumpedRays rays;
  std::uint64_t digest[std::size_t(bench::RayKind::Count)] = {};  // single rays on one thread
  std::map<std::string, std::unique_ptr<Engine>> engines;
};
std::map<std::string, std::unique_ptr<Prepared>> g_scenes;

Prepared& prepare(const std::string& spec) {
  auto& slot = g_scenes[spec];
  if (slot) return *slot;
  auto p = std::make_unique<Prepared>();
  const Scene scene = makeBuiltinScene(spec);
  p->flat = flatten(scene);
  p->settings = scene.settings;
  p->settings.width = g_args.width, p->settings.height = g_args.height, p->settings.spp = 1, p->settings.maxDepth = 10;
  p->device = std::make_unique<EmbreeDevice>();
  slot = std::move(p);
  return *slot;
}

// The ray dump, made on first use so that engine-only runs (profiles) do no tracing besides theirs.
Prepared& prepareRays(const std::string& spec) {
  Prepared& p = prepare(spec);
  if (p.isect) return p;
  p.isect = std::make_unique<EmbreeIntersector>(*p.device, p.flat, EmbreeBuildOptions{});
  p.rays = dumpRays(p.flat, *p.isect, p.settings);
  for (std::size_t k = 0; k < std::size_t(bench::RayKind::Count); ++k) {
    const RayList& l = p.rays.kind[k];
    p.digest[k] = traceRays(*p.isect, l, 0, l.size(), isShadow(bench::RayKind(k)), Method::Single, false);
  }
  return p;
}

std::map<std::string, double> g_bvhPerTri;  // by engine benchmark name

// One thread is timed in CPU seconds: on a shared machine the time spent waiting for the core is
// not the tracer's. Several threads are timed in wall seconds.
double processCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

std::uint64_t traceAll(const Prepared& p, bench::RayKind kind, Method m, std::uint32_t threads) {
  const RayList& l = p.rays.of(kind);
  const bool shadow = isShadow(kind);
  // Streams and packets: coherent where the rays share an origin or a direction.
  const bool coherent =
      m != Method::Single && (kind == bench::RayKind::Primary || kind == bench::RayKind::ShadowOfPrimary);
  if (threads == 1) return traceRays(*p.isect, l, 0, l.size(), shadow, m, coherent);
  tbb::task_arena arena{int(threads)};
  return arena.execute([&] {
    return tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, (l.size() + 1023) / 1024), std::uint64_t(0),
        [&](const tbb::blocked_range<std::size_t>& r, std::uint64_t acc) {
          return acc +
                 traceRays(*p.isect, l, r.begin() * 1024, std::min(l.size(), r.end() * 1024), shadow, m, coherent);
        },
        [](std::uint64_t a, std::uint64_t b) { return a + b; });
  });
}

void ceiling(benchmark::State& state, const std::string& spec, bench::RayKind kind, Method m, std::uint32_t threads) {
  const Prepared& p = prepareRays(spec);
  const std::size_t n = p.rays.of(kind).size();
  if (n == 0) return state.SkipWithError("no rays of this kind");
  std::uint64_t digest = 0;
  for (auto _ : state) digest = traceAll(p, kind, m, threads);
  if (digest != p.digest[std::size_t(kind)]) return state.SkipWithError("answers differ from rtcIntersect1's");
  const double rays = double(n) * double(state.iterations());
  state.counters["Rays/s"] = benchmark::Counter(rays, benchmark::Counter::kIsRate);
  state.counters["rays"] = double(n);
  state.counters["same_answers"] = 1;
}

void engine(benchmark::State& state, const std::string& spec, std::uint32_t depth, const std::string& trace,
            std::uint32_t threads, const std::string& name) {
  Prepared& p = prepare(spec);
  const std::string key = trace + "/" + std::to_string(threads);
  auto& e = p.engines[key];
  if (!e) {
    EngineOptions o;
    o.threads = threads, o.trace = trace;
    e = makeEmbreeEngine(o);
    e->build(p.flat);
  }
  RenderSettings s = p.settings;
  s.maxDepth = depth;
  std::uint64_t rays = 0;
  double seconds = 0;
  RenderResult r;
  double wall = 0, cpu = 0;
  for (auto _ : state) {
    const double cpu0 = processCpuSeconds();
    r = e->render(s, {});
    const double c = processCpuSeconds() - cpu0, t = threads == 1 ? c : r.renderSeconds;
    rays += r.rays.total(), seconds += t, wall += r.renderSeconds, cpu += c;
    state.SetIterationTime(t);
  }
  // Thread scaling needs wall time at every thread count, and rays per CPU-second (the parallel
  // efficiency) is what a loaded machine still measures.
  state.counters["Rays/wall-s"] = double(rays) / wall;
  state.counters["Rays/cpu-s"] = double(rays) / cpu;
  for (const auto& [k, v] : r.extra)
    if (k == "bvh_bytes_per_triangle") g_bvhPerTri[name] = v;
  state.counters["Rays/s"] = double(rays) / seconds;
  state.counters["rays"] = double(r.rays.total());
}

std::string ceilingName(const std::string& spec, bench::RayKind k, Method m, std::uint32_t t) {
  return "ceiling/" + spec + "/" + rayKindName(k) + "/" + methodName(m) + "/threads:" + std::to_string(t);
}
std::string engineName(const std::string& spec, std::uint32_t depth, const std::string& trace, std::uint32_t t) {
  return "engine/" + spec + "/depth:" + std::to_string(depth) + "/trace:" + trace + "/threads:" + std::to_string(t);
}

void registerAll() {
  for (const std::string& spec : g_args.scenes)
    for (std::uint32_t t : g_args.threads) {
      for (std::size_t k = 0; k < std::size_t(bench::RayKind::Count); ++k)
        for (std::size_t m = 0; m < std::size_t(Method::Count); ++m) {
          const std::string name = ceilingName(spec, bench::RayKind(k), Method(m), t);
          auto* b = benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& st) {
                      ceiling(st, spec, bench::RayKind(k), Method(m), t);
                    })->Unit(benchmark::kMillisecond);
          if (t > 1) b->UseRealTime();
        }
      for (std::uint32_t depth : g_args.depths)
        for (const char* trace : {"single", "packet", "wavefront"}) {
          const std::string name = engineName(spec, depth, trace, t);
          benchmark::RegisterBenchmark(name.c_str(),
                                       [=](benchmark::State& st) { engine(st, spec, depth, trace, t, name); })
              ->Unit(benchmark::kMillisecond)
              ->UseManualTime();
        }
    }
}

std::vector<std::uint32_t> parseList(const char* s) {
  std::vector<std::uint32_t> v;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    v.push_back(item == "all" ? std::uint32_t(tbb::info::default_concurrency()) : std::uint32_t(std::stoul(item)));
  return v;
}

}  // namespace

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// Markdown tables of the medians over the repetitions (Mrays/s) and the engine / ceiling ratios.
void summarize(const std::map<std::string, std::vector<double>>& rates) {
  auto med = [&](const std::string& name) {
    auto it = rates.find(name);
    return it == rates.end() ? 0.0 : median(it->second) / 1e6;
  };
  auto reps = [&](const std::string& name) {
    auto it = rates.find(name);
    return it == rates.end() ? std::size_t(0) : it->second.size();
  };
  std::printf("\n## Summary: %ux%u, 1 spp; medians over repetitions, Mrays/s\n", g_args.width, g_args.height);
  for (const std::string& spec : g_args.scenes) {
    const Prepared& p = prepare(spec);
    for (std::uint32_t t : g_args.threads) {
      std::printf("\n### %s (%zu triangles), threads %u: ceiling (no shading)\n\n| kind | rays |", spec.c_str(),
                  p.flat.triangleCount(), t);
      for (std::size_t m = 0; m < std::size_t(Method::Count); ++m) std::printf(" %s |", methodName(Method(m)));
      std::printf("\n|---|---:|");
      for (std::size_t m = 0; m < std::size_t(Method::Count); ++m) std::printf("---:|");
      std::printf("\n");
      double best[std::size_t(bench::RayKind::Count)] = {};
      for (std::size_t k = 0; k < std::size_t(bench::RayKind::Count); ++k) {
        if (!p.isect) break;  // ceilings filtered out of this run
        std::printf("| %s | %zu |", rayKindName(bench::RayKind(k)), p.rays.kind[k].size());
        for (std::size_t m = 0; m < std::size_t(Method::Count); ++m) {
          const double r = med(ceilingName(spec, bench::RayKind(k), Method(m), t));
          best[k] = std::max(best[k], r);
          std::printf(" %.2f |", r);
        }
        std::printf("\n");
      }
      // Single-ray time for exactly a render's rays: depth 0 traces the primary rays and their
      // shadow rays, depth 10 every kind (the dump is a depth-10 render).
      auto mix = [&](std::uint32_t depth, bool bestMethod) {
        double rays = 0, seconds = 0;
        for (std::size_t k = 0; k < std::size_t(bench::RayKind::Count); ++k) {
          if (depth == 0 && bench::RayKind(k) != bench::RayKind::Primary &&
              bench::RayKind(k) != bench::RayKind::ShadowOfPrimary)
            continue;
          const double n = double(p.rays.kind[k].size());
          const double r = bestMethod ? best[k] : med(ceilingName(spec, bench::RayKind(k), Method::Single, t));
          if (n == 0) continue;
          if (r <= 0) return 0.0;
          rays += n, seconds += n / r;
        }
        return seconds > 0 ? rays / seconds : 0.0;
      };
      const double c1 = med(ceilingName(spec, bench::RayKind::Primary, Method::Single, t));
      std::printf("\n### %s, threads %u: engine against the ceiling\n\n", spec.c_str(), t);
      std::printf(
          "C1 = primary rays through rtcIntersect1 (%.2f); Cmix = the same render's rays, each kind "
          "through rtcIntersect1/rtcOccluded1; Cbest = each kind by its fastest method.\n\n",
          c1);
      std::printf(
          "| depth | trace | reps | engine | engine/C1 | Cmix | engine/Cmix | Cbest | engine/Cbest | BVH B/tri |\n");
      std::printf("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
      for (std::uint32_t depth : g_args.depths)
        for (const char* trace : {"single", "packet", "wavefront"}) {
          const std::string name = engineName(spec, depth, trace, t);
          const double e = med(name);
          const bool known = depth == 0 || depth == p.settings.maxDepth;
          const double cm = known ? mix(depth, false) : 0.0, cb = known ? mix(depth, true) : 0.0;
          std::printf("| %u | %s | %zu | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.1f |\n", depth, trace, reps(name),
                      e, c1 > 0 ? e / c1 : 0.0, cm, cm > 0 ? e / cm : 0.0, cb, cb > 0 ? e / cb : 0.0,
                      g_bvhPerTri.count(name) ? g_bvhPerTri.at(name) : 0.0);
        }
    }
    if (g_args.threads.size() > 1) {
      const std::uint32_t t0 = g_args.threads.front(), tn = g_args.threads.back();
      std::printf(
          "\n### %s: thread scaling, engine %u threads / %u: wall-clock rate ratio (parallel speedup) and "
          "rays-per-CPU-second ratio (parallel efficiency, 1 = none lost)\n\n"
          "| depth | single wall | packet wall | wavefront wall | single cpu | packet cpu | wavefront cpu |\n"
          "|---:|---:|---:|---:|---:|---:|---:|\n",
          spec.c_str(), tn, t0);
      for (std::uint32_t depth : g_args.depths) {
        auto sc = [&](const char* trace, const char* clock) {
          const double a = med(engineName(spec, depth, trace, t0) + clock);
          return a > 0 ? med(engineName(spec, depth, trace, tn) + clock) / a : 0.0;
        };
        std::printf("| %u | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", depth, sc("single", "#wall-s"),
                    sc("packet", "#wall-s"), sc("wavefront", "#wall-s"), sc("single", "#cpu-s"), sc("packet", "#cpu-s"),
                    sc("wavefront", "#cpu-s"));
      }
    }
  }
}

// Google Benchmark reports a ceiling's rate only in its table; the summary needs each
// repetition's, so a reporter wrapper keeps them (real time, the rate's denominator).
class KeepRates : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Iteration && !r.error_occurred) {
        std::string name = r.benchmark_name();
        for (const char* suffix : {"/real_time", "/manual_time"})
          if (name.find(suffix) != std::string::npos) name = name.substr(0, name.find(suffix));
        for (const char* counter : {"Rays/s", "Rays/wall-s", "Rays/cpu-s"}) {
          auto it = r.counters.find(counter);
          const std::string suffix = std::string(counter) == "Rays/s" ? "" : std::string("#") + (counter + 5);
          if (it != r.counters.end()) m_rates[name + suffix].push_back(it->second.value);
        }
      }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, std::vector<double>> m_rates;
};

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    const bool hasValue = i + 1 < argc;
    if (!std::strcmp(argv[i], "--width") && hasValue)
      g_args.width = std::uint32_t(std::stoul(argv[++i]));
    else if (!std::strcmp(argv[i], "--height") && hasValue)
      g_args.height = std::uint32_t(std::stoul(argv[++i]));
    else if (!std::strcmp(argv[i], "--threads") && hasValue)
      g_args.threads = parseList(argv[++i]);
    else if (!std::strcmp(argv[i], "--depths") && hasValue)
      g_args.depths = parseList(argv[++i]);
    else if (!std::strcmp(argv[i], "--scenes") && hasValue) {
      g_args.scenes.clear();
      std::stringstream in(argv[++i]);
      std::string item;
      while (std::getline(in, item, ',')) g_args.scenes.push_back(item);
    } else {
      std::fprintf(stderr, "rtb_ceiling_bench: unknown argument '%s'\n", argv[i]);
      return 2;
    }
  }
  if (g_args.threads.empty()) g_args.threads = parseList("1,all");
  registerAll();
  KeepRates reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  summarize(reporter.m_rates);
  g_scenes.clear();
  return 0;
}
