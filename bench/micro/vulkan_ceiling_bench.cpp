// The GPU ceiling, the Vulkan counterpart of embree_ceiling_bench.cpp: the rays of a real render
// (Embree's, dumped once per scene by embree_rays.h: primary, shadow, reflection, refraction) traced
// on the device with no shading by a minimal ray-tracing pipeline and by a ray-query compute shader
// (vulkan_ceiling.h), their answers checked against Embree's; then the whole Vulkan engine on the
// same scene per depth, in the same process, against the ceiling's rate on the engine's own mix
// of rays. Rates are GPU time from timestamp queries (Google Benchmark manual time).
//
//   ceiling/<scene>/<kind>/<path>            Rays/s of one kind's rays, path = pipeline, query
//   engine/<scene>/depth:D/mode:<path>       Rays/s of the engine (timed without ray counters)
//
// Extra arguments (after Google Benchmark's own): --width W --height H (default 1024x747),
// --spp N (engine, default 64; the dump is 1 spp), --dump-depth D (default 10), --depths 0,5,10,16
// (engine), --scenes a,b (default pen-glass,pen-glass:tess=8) or --scene SPEC (repeatable, for specs
// with commas), --offset bias|robust (dump and engine), --modes pipeline,query (those the
// device lacks are left out), --device N, --check (exit 1 when answers differ from Embree's beyond
// AnswerCheck's bound or a validation message was seen: the smoke test). The summary after the
// table gives medians over repetitions and engine / ceiling on the engine's mix.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "embree/embree_device.h"
#include "embree_rays.h"
#include "gpu_tracer/vulkan_engine.h"
#include "rtb/error.h"
#include "rtb/scene_loaders.h"
#include "vulkan_ceiling.h"

namespace {

using namespace rtb;
using namespace rtb::bench;
constexpr std::size_t kKinds = std::size_t(bench::RayKind::Count), kPaths = std::size_t(GpuPath::Count);

struct Args {
  std::uint32_t width = 1024, height = 747, spp = 64, dumpDepth = 10;
  int device = -1;
  bool check = false;
  OffsetMode offset = OffsetMode::Bias;
  std::vector<std::string> scenes = {"pen-glass", "pen-glass:tess=8"}, modes = {"pipeline", "query"};
  std::vector<std::uint32_t> depths = {0, 5, 10, 16};
} g_args;

bool g_failed = false;                        // --check: an answer check failed
std::map<std::string, std::size_t> g_differ;  // by ceiling benchmark name: answers unlike Embree's
std::unique_ptr<vk::Context> g_ctx;

struct Prepared {
  FlatScene flat;
  RenderSettings settings;  // the dump's: 1 spp, dumpDepth
  std::unique_ptr<EmbreeDevice> device;
  std::unique_ptr<EmbreeIntersector> isect;
  DumpedRays rays;
  std::unique_ptr<VulkanCeiling> gpu;
  std::map<std::string, std::unique_ptr<Engine>> engines;  // by mode and counting
  std::map<std::string, RayCounts> engineRays;             // by engine benchmark name
};
std::map<std::string, std::unique_ptr<Prepared>> g_scenes;

vk::Context& context() {
  if (!g_ctx) g_ctx = std::make_unique<vk::Context>(g_args.device);
  return *g_ctx;
}

Prepared& prepare(const std::string& spec) {
  auto& slot = g_scenes[spec];
  if (slot) return *slot;
  auto p = std::make_unique<Prepared>();
  const Scene scene = makeBuiltinScene(spec);
  p->flat = flatten(scene);
  p->settings = scene.settings;
  p->settings.width = g_args.width, p->settings.height = g_args.height, p->settings.spp = 1;
  p->settings.maxDepth = g_args.dumpDepth;
  p->settings.offset = g_args.offset;
  p->device = std::make_unique<EmbreeDevice>();
  p->isect = std::make_unique<EmbreeIntersector>(*p->device, p->flat, EmbreeBuildOptions{});
  p->rays = dumpRays(p->flat, *p->isect, p->settings);
  p->gpu = std::make_unique<VulkanCeiling>(context(), p->flat);
  for (std::size_t k = 0; k < kKinds; ++k)
    if (p->rays.kind[k].size() > 0) p->gpu->upload(bench::RayKind(k), p->rays.kind[k]);
  slot = std::move(p);
  return *slot;
}

std::string ceilingName(const std::string& spec, bench::RayKind k, GpuPath p);

void ceiling(benchmark::State& state, const std::string& spec, bench::RayKind kind, GpuPath path) {
  Prepared& p = prepare(spec);
  const std::size_t n = p.rays.of(kind).size();
  if (n == 0) return state.SkipWithError("no rays of this kind");
  if (!p.gpu->has(path)) return state.SkipWithError("the device lacks this path");
  p.gpu->trace(kind, path);  // warm-up: drivers may finish compiling on first use
  double seconds = 0;
  for (auto _ : state) {
    const double t = p.gpu->trace(kind, path);
    state.SetIterationTime(t);
    seconds += t;
  }
  // Checked once per benchmark: repetitions trace the same rays.
  const std::string name = ceilingName(spec, kind, path);
  AnswerCheck c{n, 0};
  if (auto d = g_differ.find(name); d != g_differ.end())
    c.differ = d->second;
  else
    c = checkAnswers(*p.isect, p.rays.of(kind), isShadow(kind), p.gpu->answers(kind));
  state.counters["differ"] = double(c.differ);
  g_differ[name] = c.differ;
  state.counters["rays"] = double(n);
  state.counters["Rays/s"] = double(n) * double(state.iterations()) / seconds;
  // Without --check a difference is a finding to report (e.g. shadow answers at extreme scales).
  if (!c.ok() && g_args.check) {
    g_failed = true;
    state.SkipWithError(("answers differ from Embree's on " + std::to_string(c.differ) + " rays").c_str());
  }
}

Engine& engineFor(Prepared& p, const std::string& mode, bool counted) {
  auto& e = p.engines[mode + (counted ? "/counted" : "")];
  if (!e) {
    EngineOptions o;
    o.mode = mode, o.device = g_args.device, o.countRays = counted;
    e = makeVulkanEngine(o);
    e->build(p.flat);
  }
  return *e;
}

void engine(benchmark::State& state, const std::string& spec, std::uint32_t depth, const std::string& mode,
            const std::string& name) {
  Prepared& p = prepare(spec);
  if (!p.gpu->has(mode == "query" ? GpuPath::Query : GpuPath::Pipeline))
    return state.SkipWithError("the device lacks this path");
  RenderSettings s = p.settings;
  s.maxDepth = depth, s.spp = g_args.spp;  // the dump's offset mode
  const RenderResult counted = engineFor(p, mode, true).render(s, {});
  p.engineRays[name] = counted.rays;
  Engine& timed = engineFor(p, mode, false);
  timed.render(s, {});  // warm-up: this depth's pipeline
  double seconds = 0;
  for (auto _ : state) {
    const RenderResult r = timed.render(s, {});
    state.SetIterationTime(r.renderSeconds);
    seconds += r.renderSeconds;
  }
  state.counters["rays"] = double(counted.rays.total());
  state.counters["Rays/s"] = double(counted.rays.total()) * double(state.iterations()) / seconds;
}

std::string ceilingName(const std::string& spec, bench::RayKind k, GpuPath p) {
  return "ceiling/" + spec + "/" + rayKindName(k) + "/" + gpuPathName(p);
}
std::string engineName(const std::string& spec, std::uint32_t depth, const std::string& mode) {
  return "engine/" + spec + "/depth:" + std::to_string(depth) + "/mode:" + mode;
}

void registerAll() {
  for (const std::string& spec : g_args.scenes) {
    for (std::size_t k = 0; k < kKinds; ++k)
      for (const std::string& mode : g_args.modes) {
        const GpuPath path = mode == "query" ? GpuPath::Query : GpuPath::Pipeline;
        benchmark::RegisterBenchmark(ceilingName(spec, bench::RayKind(k), path).c_str(),
                                     [=](benchmark::State& st) { ceiling(st, spec, bench::RayKind(k), path); })
            ->Unit(benchmark::kMillisecond)
            ->UseManualTime();
      }
    for (std::uint32_t depth : g_args.depths)
      for (const std::string& mode : g_args.modes) {
        const std::string name = engineName(spec, depth, mode);
        benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& st) { engine(st, spec, depth, mode, name); })
            ->Unit(benchmark::kMillisecond)
            ->UseManualTime();
      }
  }
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

using Rates = std::map<std::string, std::vector<double>>;
double med(const Rates& rates, const std::string& name) {
  auto it = rates.find(name);
  return it == rates.end() ? 0.0 : median(it->second);
}

// The ceiling's rate on the engine's own mix of rays: the time the ceiling takes for as many rays
// of each kind as the engine traced. The engine counts shadow rays as one kind: a depth-0 render's
// are all shadow-primary, a deeper one's take the dump's shadow-primary / shadow-secondary split.
// 0 when a kind the engine traced has no ceiling rate.
double mixRate(const Rates& rates, const std::string& spec, const Prepared& p, const RayCounts& e, std::uint32_t depth,
               GpuPath path) {
  auto rate = [&](bench::RayKind k) { return med(rates, ceilingName(spec, k, path)); };
  double shadowRate = rate(bench::RayKind::ShadowOfPrimary);
  if (depth > 0) {
    const double a = double(p.rays.of(bench::RayKind::ShadowOfPrimary).size());
    const double b = double(p.rays.of(bench::RayKind::ShadowOfSecondary).size());
    const double rb = rate(bench::RayKind::ShadowOfSecondary);
    shadowRate = b == 0 ? shadowRate : (shadowRate > 0 && rb > 0 ? (a + b) / (a / shadowRate + b / rb) : 0.0);
  }
  const std::pair<std::uint64_t, double> parts[] = {{e.primary, rate(bench::RayKind::Primary)},
                                                    {e.reflection, rate(bench::RayKind::Reflection)},
                                                    {e.refraction, rate(bench::RayKind::Refraction)},
                                                    {e.shadow, shadowRate}};
  double seconds = 0;
  for (const auto& [n, r] : parts) {
    if (n == 0) continue;
    if (r <= 0) return 0.0;
    seconds += double(n) / r;
  }
  return seconds > 0 ? double(e.total()) / seconds : 0.0;
}

void printCeiling(const Rates& rates, const std::string& spec, const Prepared& p) {
  std::printf("\n### %s (%zu triangles): ceiling (no shading), %ux%u at 1 spp, depth %u\n\n| kind | rays |",
              spec.c_str(), p.flat.triangleCount(), g_args.width, g_args.height, g_args.dumpDepth);
  for (const std::string& mode : g_args.modes) std::printf(" %s | %s: unlike Embree |", mode.c_str(), mode.c_str());
  std::printf("\n|---|---:|");
  for (std::size_t i = 0; i < g_args.modes.size(); ++i) std::printf("---:|---:|");
  std::printf("\n");
  for (std::size_t k = 0; k < kKinds; ++k) {
    std::printf("| %s | %zu |", rayKindName(bench::RayKind(k)), p.rays.kind[k].size());
    for (const std::string& mode : g_args.modes) {
      const std::string name =
          ceilingName(spec, bench::RayKind(k), mode == "query" ? GpuPath::Query : GpuPath::Pipeline);
      auto d = g_differ.find(name);
      std::printf(" %.1f | %s |", med(rates, name) / 1e6,
                  d == g_differ.end() ? "-" : std::to_string(d->second).c_str());
    }
    std::printf("\n");
  }
}

// Markdown tables of the medians over repetitions (Mrays/s): the ceiling per kind, then the engine
// per depth against the ceiling on its own mix and against its own rate at the dump's depth.
void summarize(const Rates& rates) {
  std::printf("\n## Summary: %ux%u; engine %u spp; medians over repetitions, Mrays/s (GPU timestamps)\n", g_args.width,
              g_args.height, g_args.spp);
  for (const std::string& spec : g_args.scenes) {
    auto it = g_scenes.find(spec);
    if (it == g_scenes.end()) continue;  // filtered out of this run
    const Prepared& p = *it->second;
    printCeiling(rates, spec, p);
    std::printf("\n### %s: engine against the ceiling on its own mix of rays\n\n", spec.c_str());
    std::printf("| depth | mode | rays | engine | ceiling on the mix | engine/ceiling | engine/engine at depth %u |\n",
                g_args.dumpDepth);
    std::printf("|---:|---|---:|---:|---:|---:|---:|\n");
    for (std::uint32_t depth : g_args.depths)
      for (const std::string& mode : g_args.modes) {
        const std::string name = engineName(spec, depth, mode);
        auto rays = p.engineRays.find(name);
        if (rays == p.engineRays.end()) continue;
        const double e = med(rates, name), atDump = med(rates, engineName(spec, g_args.dumpDepth, mode));
        const double c =
            mixRate(rates, spec, p, rays->second, depth, mode == "query" ? GpuPath::Query : GpuPath::Pipeline);
        std::printf("| %u | %s | %llu | %.1f | %.1f | %.2f | %.2f |\n", depth, mode.c_str(),
                    static_cast<unsigned long long>(rays->second.total()), e / 1e6, c / 1e6, c > 0 ? e / c : 0.0,
                    atDump > 0 ? e / atDump : 0.0);
      }
  }
}

// Keeps each repetition's Rays/s for the summary (Google Benchmark prints only its own table).
class KeepRates : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Iteration && !r.error_occurred) {
        std::string name = r.benchmark_name();
        if (name.find("/manual_time") != std::string::npos) name = name.substr(0, name.find("/manual_time"));
        auto it = r.counters.find("Rays/s");
        if (it != r.counters.end()) m_rates[name].push_back(it->second.value);
      }
    ConsoleReporter::ReportRuns(runs);
  }
  Rates m_rates;
};

std::vector<std::string> splitList(const char* s) {
  std::vector<std::string> v;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) v.push_back(item);
  return v;
}

std::uint32_t number(const char* flag, const char* s) {
  char* end = nullptr;
  const unsigned long v = std::strtoul(s, &end, 10);
  if (end == s || *end != 0 || v > 1000000) throw Error(std::string(flag) + ": expected a number, got '" + s + "'");
  return std::uint32_t(v);
}

// Returns false (after one line on stderr) on a usage error.
bool parseArgs(int argc, char** argv) {
  bool sceneGiven = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--check") {
      g_args.check = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "rtb_vulkan_ceiling_bench: unknown argument or missing value: '%s'\n", argv[i]);
      return false;
    }
    const char* v = argv[++i];
    if (a == "--width")
      g_args.width = number("--width", v);
    else if (a == "--height")
      g_args.height = number("--height", v);
    else if (a == "--spp")
      g_args.spp = number("--spp", v);
    else if (a == "--dump-depth")
      g_args.dumpDepth = number("--dump-depth", v);
    else if (a == "--device")
      g_args.device = int(number("--device", v));
    else if (a == "--scenes")
      g_args.scenes = splitList(v);
    else if (a == "--scene") {  // repeatable: for specs with commas (pen-glass:scale=1e4,shift=0)
      if (!sceneGiven) g_args.scenes.clear();
      sceneGiven = true;
      g_args.scenes.push_back(v);
    } else if (a == "--offset") {
      if (std::strcmp(v, "bias") && std::strcmp(v, "robust"))
        throw Error(std::string("--offset: expected bias or robust, got '") + v + "'");
      g_args.offset = std::strcmp(v, "robust") ? OffsetMode::Bias : OffsetMode::Robust;
    } else if (a == "--modes")
      g_args.modes = splitList(v);
    else if (a == "--depths") {
      g_args.depths.clear();
      for (const std::string& d : splitList(v)) g_args.depths.push_back(number("--depths", d.c_str()));
    } else {
      std::fprintf(stderr, "rtb_vulkan_ceiling_bench: unknown argument '%s'\n", a.c_str());
      return false;
    }
  }
  for (const std::string& m : g_args.modes)
    if (m != "pipeline" && m != "query") throw Error("--modes: expected pipeline and/or query, got '" + m + "'");
  if (g_args.width == 0 || g_args.height == 0 || g_args.spp == 0) throw Error("--width, --height, --spp: at least 1");
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  try {
    if (!parseArgs(argc, argv)) return 2;
    // Modes the device lacks are left out rather than reported as errors.
    const vk::DeviceInfo& info = context().info;
    std::erase_if(g_args.modes,
                  [&](const std::string& m) { return m == "query" ? !info.canQuery() : !info.canPipeline(); });
    std::printf("device: %s (%s); modes: %zu\n", info.name.c_str(), info.driver.c_str(), g_args.modes.size());
    registerAll();
    KeepRates reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    benchmark::Shutdown();
    summarize(reporter.m_rates);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rtb_vulkan_ceiling_bench: %s\n", e.what());
    g_scenes.clear();
    g_ctx.reset();
    return 1;
  }
  g_scenes.clear();  // before the context: the ceilings' buffers belong to its device
  g_ctx.reset();
  const std::uint64_t messages = vulkanValidationMessages();
  if (g_args.check && (g_failed || messages > 0)) {
    std::fprintf(stderr, "rtb_vulkan_ceiling_bench: check failed (%s; %llu validation messages)\n",
                 g_failed ? "answers differ from Embree's" : "answers agree",
                 static_cast<unsigned long long>(messages));
    return 1;
  }
  return 0;
}
