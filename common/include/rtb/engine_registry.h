// The one list of engines: every spec rtbench, the shards, ray records, the lock test and the
// scripts (through `rtbench --list-engines --json`, copied to scripts/engines.json) know an engine
// by. Adding an engine variant is one row here; a new backend also needs its factory in
// bench/harness/rtbench_engines.cpp (the only place that links every engine library).
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include "rtb/render.h"

namespace rtb {

enum class EngineBackend { Naive, Embree, Vulkan };

struct EngineVariant {
  std::string_view spec;               // as --engines and rows name it: "naive-double", "vulkan:query"
  EngineBackend backend;               // which library renders it
  std::string_view binary;             // its command-line program
  std::string_view binaryArgs;         // the flags that make `binary` this variant ("" for its default)
  bool gpu;                            // timed from GPU timestamps; ray counters cost time
  bool usesThreads;                    // the thread count changes how it runs
  bool byCrops;                        // single-threaded: a point over the budget is timed as concurrent crops
  bool inAll;                          // one of --engines all (one per backend, its default variant)
  bool picksAnother;                   // chooses another listed variant at run time (vulkan: query or pipeline)
  void (*setOptions)(EngineOptions&);  // the EngineOptions the spec decides
};

inline constexpr std::array<EngineVariant, 8> kEngineVariants = {{
    {"naive", EngineBackend::Naive, "rt-naive", "", false, false, true, true, false,
     [](EngineOptions& o) { o.doublePrecision = false; }},
    {"naive-double", EngineBackend::Naive, "rt-naive", "--real double", false, false, true, false, false,
     [](EngineOptions& o) { o.doublePrecision = true; }},
    {"embree", EngineBackend::Embree, "rt-embree", "", false, true, false, true, false,
     [](EngineOptions& o) { o.trace = "packet"; }},
    {"embree:single", EngineBackend::Embree, "rt-embree", "--trace single", false, true, false, false, false,
     [](EngineOptions& o) { o.trace = "single"; }},
    {"embree:wavefront", EngineBackend::Embree, "rt-embree", "--trace wavefront", false, true, false, false, false,
     [](EngineOptions& o) { o.trace = "wavefront"; }},
    {"vulkan", EngineBackend::Vulkan, "rt-vulkan", "", true, false, false, true, true,
     [](EngineOptions& o) { o.mode = "auto"; }},
    {"vulkan:query", EngineBackend::Vulkan, "rt-vulkan", "--mode query", true, false, false, false, false,
     [](EngineOptions& o) { o.mode = "query"; }},
    {"vulkan:pipeline", EngineBackend::Vulkan, "rt-vulkan", "--mode pipeline", true, false, false, false, false,
     [](EngineOptions& o) { o.mode = "pipeline"; }},
}};

// The variant named `spec`, or nullptr.
const EngineVariant* findEngineVariant(std::string_view spec);
// The specs of --engines all, in order (whether built or not).
std::vector<std::string> defaultEngineSet();
// Whether `binary` ("rt-vulkan") renders on a GPU: a pipeline per recursion depth, so its cost
// estimate pilots the render's depth only.
bool engineBinaryIsGpu(std::string_view binary);
// The program and flags that render like the engine an Engine::name() or spec names ("naive",
// "vulkan:query", "naive-double-watertight": a "-watertight" suffix adds --watertight).
std::string engineCommand(std::string_view engineName);

}  // namespace rtb
