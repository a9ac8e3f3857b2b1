// The engines of rtb/engine_registry.h as this rtbench binary has them, created by spec ("naive",
// "embree:single", "vulkan:query", ...). Engines left out of the build are listed with a note and
// never stood in for by another engine.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rtb/engine_registry.h"
#include "rtb/render.h"

namespace rtb::bench {

struct EngineInfo {
  std::string spec;
  bool built = false;                      // compiled into this binary
  std::string note;                        // why not, when !built
  bool usesThreads = false;                // the thread count changes how it runs
  bool gpu = false;                        // timed from GPU timestamps (manual time); ray counters cost time
  const EngineVariant* variant = nullptr;  // its row of kEngineVariants
};

const std::vector<EngineInfo>& knownEngines();
const EngineInfo* findEngine(const std::string& spec);

// Every spec (or those of --engines all), comma-separated, for help texts and errors.
std::string engineNames(bool allSetOnly = false);
// `rtbench --list-engines --json`: every variant's row of the registry, with built and note.
std::string engineListJson();

// "all" -> the built engines of the default set (naive, embree, vulkan); a known engine -> itself.
// Throws rtb::Error for a name that is not an engine.
std::vector<std::string> expandEngineSpec(const std::string& spec);

// Expands an engine spec to the engines of it that can run here: those not built are left out with
// a note, and so are GPU engines without a usable device (with the reason). Notes are (engine,
// note), each once; a GPU's device is probed once per engine.
std::function<std::vector<std::string>(const std::string& spec)> usableEngines(
    std::vector<std::pair<std::string, std::string>>& notes);

// The engine of a reference whose engine is "auto" where it must be fixed before any pilot (shards,
// predictions): Embree where built, else the naive engine.
std::string fixedReferenceEngine();

// Single-threaded and GPU engines ignore the thread count: it is fixed (1, resp. 0) so that sweep
// points differing only in threads collapse.
std::uint32_t normalizeThreads(const std::string& spec, std::uint32_t threads);

// Creates an engine. Throws rtb::Error when the engine is not built, or (Vulkan) when there is no
// usable device.
// minWeight: EngineOptions::minWeight (prune secondary branches of smaller path weight).
// The same with every engine option (offset-independent ones: watertight, specialize, ...); the
// spec decides precision ("naive-double") and the Vulkan mode.
std::unique_ptr<Engine> createEngine(const std::string& spec, EngineOptions options);
std::unique_ptr<Engine> createEngine(const std::string& spec, std::uint32_t threads, bool countRays,
                                     float minWeight = 0.0f);

// Library versions compiled in (name -> version), for the manifest.
std::vector<std::pair<std::string, std::string>> libraryVersions();

}  // namespace rtb::bench
