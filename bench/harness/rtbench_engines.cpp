#include "rtbench_engines.h"

#include <algorithm>
#include <map>
#include <memory>

#include "naive/naive_engine.h"
#include "rtb/error.h"

#include <nlohmann/json.hpp>

#ifdef RTBENCH_HAVE_EMBREE
#include <embree3/rtcore_config.h>

#include "embree/embree_engine.h"
#endif
#ifdef RTBENCH_HAVE_VULKAN
#include "gpu_tracer/vulkan_engine.h"
#endif
#ifdef RTBENCH_HAVE_OIIO
#include <OpenImageIO/oiioversion.h>
#endif

#include <benchmark/benchmark.h>
#include <glm/detail/setup.hpp>

namespace rtb::bench {

namespace {
// One factory per backend, with whether this binary has it: the rows of rtb/engine_registry.h say
// which backend renders each spec and which options the spec sets.
struct Backend {
  bool built;
  const char* note;  // why not, when !built
  std::unique_ptr<Engine> (*make)(const EngineOptions&);
};

Backend backendOf(EngineBackend b) {
  switch (b) {
    case EngineBackend::Naive:
      return {true, "", [](const EngineOptions& o) { return makeNaiveEngine(o); }};
    case EngineBackend::Embree:
#ifdef RTBENCH_HAVE_EMBREE
      return {true, "", [](const EngineOptions& o) { return makeEmbreeEngine(o); }};
#else
      return {false, "not in this build (configure with -DRTB_WITH_EMBREE=ON)", nullptr};
#endif
    case EngineBackend::Vulkan:
#ifdef RTBENCH_HAVE_VULKAN
      return {true, "", [](const EngineOptions& o) { return makeVulkanEngine(o); }};
#else
      return {false, "not in this build (configure with -DRTB_WITH_VULKAN=ON)", nullptr};
#endif
  }
  return {false, "unknown backend", nullptr};
}
}  // namespace

const std::vector<EngineInfo>& knownEngines() {
  static const std::vector<EngineInfo> kEngines = [] {
    std::vector<EngineInfo> out;
    for (const EngineVariant& v : kEngineVariants) {
      const Backend b = backendOf(v.backend);
      out.push_back({std::string(v.spec), b.built, b.note, v.usesThreads, v.gpu, &v});
    }
    return out;
  }();
  return kEngines;
}

std::string fixedReferenceEngine() { return findEngine("embree")->built ? "embree" : "naive"; }

const EngineInfo* findEngine(const std::string& spec) {
  for (const EngineInfo& e : knownEngines())
    if (e.spec == spec) return &e;
  return nullptr;
}

std::vector<std::string> expandEngineSpec(const std::string& spec) {
  if (spec == "all") {
    std::vector<std::string> out;
    for (const std::string& name : defaultEngineSet())
      if (findEngine(name)->built) out.push_back(name);
    return out;
  }
  if (!findEngine(spec)) throw Error("--engines: unknown engine '" + spec + "' (expected all, " + engineNames() + ")");
  return {spec};
}

std::string engineNames(bool allSetOnly) {
  std::string names;
  for (const EngineInfo& e : knownEngines())
    if (!allSetOnly || e.variant->inAll) names += (names.empty() ? "" : ", ") + e.spec;
  return names;
}

std::string engineListJson() {
  nlohmann::json list = nlohmann::json::array();
  for (const EngineInfo& e : knownEngines()) {
    const EngineVariant& v = *e.variant;
    list.push_back({{"name", e.spec},
                    {"binary", std::string(v.binary)},
                    {"binary_args", std::string(v.binaryArgs)},
                    {"gpu", v.gpu},
                    {"uses_threads", v.usesThreads},
                    {"in_all", v.inAll},
                    {"picks_another", v.picksAnother},
                    {"built", e.built},
                    {"note", e.note}});
  }
  return list.dump(2) + "\n";
}

std::uint32_t normalizeThreads(const std::string& spec, std::uint32_t threads) {
  const EngineInfo* e = findEngine(spec);
  if (e && e->gpu) return 0;
  if (e && !e->usesThreads) return 1;
  return threads;
}

std::unique_ptr<Engine> createEngine(const std::string& spec, EngineOptions o) {
  const EngineInfo* info = findEngine(spec);
  if (!info) throw Error("unknown engine '" + spec + "'");
  if (!info->built) throw Error(spec + ": " + info->note);
  info->variant->setOptions(o);
  return backendOf(info->variant->backend).make(o);
}

std::unique_ptr<Engine> createEngine(const std::string& spec, std::uint32_t threads, bool countRays, float minWeight) {
  EngineOptions o;
  o.threads = threads;
  o.countRays = countRays;
  o.minWeight = minWeight;
  return createEngine(spec, o);
}

std::function<std::vector<std::string>(const std::string& spec)> usableEngines(
    std::vector<std::pair<std::string, std::string>>& notes) {
  auto usable = std::make_shared<std::map<std::string, bool>>();
  return [&notes, usable](const std::string& spec) {
    std::vector<std::string> out;
    for (const std::string& e : expandEngineSpec(spec)) {
      const EngineInfo* info = findEngine(e);
      if (!info->built) {
        const std::pair<std::string, std::string> note{e, "skipped, " + info->note};
        if (std::find(notes.begin(), notes.end(), note) == notes.end()) notes.push_back(note);
        continue;
      }
      if (info->gpu) {
        // A build with Vulkan on a machine without a ray-tracing device: skipped with the reason.
        if (!usable->count(e)) {
          try {
            createEngine(e, 0, true);
            (*usable)[e] = true;
          } catch (const Error& err) {
            (*usable)[e] = false;
            notes.push_back({e, std::string("skipped, no usable device (") + err.what() + ")"});
          }
        }
        if (!(*usable)[e]) continue;
      }
      out.push_back(e);
    }
    return out;
  };
}

std::vector<std::pair<std::string, std::string>> libraryVersions() {
  std::vector<std::pair<std::string, std::string>> v;
#ifdef RTBENCH_BENCHMARK_VERSION
  v.emplace_back("google_benchmark", RTBENCH_BENCHMARK_VERSION);
#endif
#ifdef RTBENCH_HAVE_EMBREE
  v.emplace_back("embree", RTC_VERSION_STRING);
#endif
#ifdef RTBENCH_HAVE_OIIO
  v.emplace_back("openimageio", OIIO_VERSION_STRING);
#endif
#ifdef RTBENCH_GLSLANG_VERSION
  v.emplace_back("glslang", RTBENCH_GLSLANG_VERSION);
#endif
#ifdef RTBENCH_VULKAN_VERSION
  v.emplace_back("vulkan_headers", RTBENCH_VULKAN_VERSION);
#endif
  v.emplace_back("glm", std::to_string(GLM_VERSION_MAJOR) + "." + std::to_string(GLM_VERSION_MINOR) + "." +
                            std::to_string(GLM_VERSION_PATCH) + "." + std::to_string(GLM_VERSION_REVISION));
  return v;
}

}  // namespace rtb::bench
