// What rtbench measures: sweep definitions (flags or a JSON file) expanded into sweep points, each
// with a stable key that identifies it in the results table across runs.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "rtb/image.h"
#include "rtb/scene.h"
#include "rtbench_checksums.h"

namespace rtb::bench {

// One measured configuration: a scene rendered by one engine at one set of render settings.
struct SweepPoint {
  std::string scene;   // scene spec, e.g. "pen-glass:tess=4"
  std::string engine;  // engine spec, e.g. "naive", "embree", "vulkan:pipeline"
  std::uint32_t width = 0, height = 0, spp = 1, maxDepth = 0;
  OffsetMode offset = OffsetMode::Bias;
  std::uint32_t threads = 0;  // as requested (0: all cores); 1 for single-threaded engines
  float bias = 0.001f;
  std::uint32_t seed = 0;
  // The reference this point is compared with; empty: none.
  std::optional<RenderSettings> reference;
  std::string referenceEngine = "auto";
  float referenceMinWeight = 0.0f;
  std::string machine;        // the machine id the row is recorded under
  bool threadsMatter = true;  // false for engines the thread count does not change (naive, GPU)

  RenderSettings settings() const;
  // What is rendered and timed: scene, engine and render settings, in a fixed order.
  std::string settingsKey() const;
  // Identity of the point in the CSV: settingsKey() plus every other setting that changes its row
  // (the reference settings and the machine). Two points are the same measurement exactly when
  // their keys are equal.
  std::string key() const;
  // Google Benchmark name, e.g. "pen-glass/embree/320x240/spp:4/depth:5/bias/threads:2". The
  // thread count is left out where it says nothing (0: all cores; engines it does not change), so
  // that points of two engines differ only in the engine ("compare.py filters F naive embree").
  std::string benchmarkName() const;
  // A file-name-safe form of the key (for images).
  std::string fileStem() const;
};

// The reference image each point is compared with: same scene and size, far more work.
struct ReferenceSpec {
  bool enabled = true;
  std::string engine = "auto";  // auto: the fastest engine available in this build
  std::uint32_t spp = 0;        // 0: 4x the largest spp of the sweep
  std::uint32_t maxDepth = 0;   // 0: max(32, the largest depth of the sweep)
  OffsetMode offset = OffsetMode::Bias;
  // Branches whose path weight falls below this are not traced (EngineOptions::minWeight): a glass's
  // Whitted tree grows geometrically with depth, and its faint branches barely change the image
  // (results/h100/stability/README.md, "--min-weight").
  float minWeight = 1e-5f;
  // The reference's sampling seed; unset: referenceSeed(the sweep's seed), independent of the
  // samples of the images it grades (DESIGN §6).
  std::optional<std::uint32_t> seed;
};

// A cross product of settings. The engine "all" means every engine in the build; no list may be empty.
struct Sweep {
  std::vector<std::string> scenes{"pen-glass"};
  std::vector<std::string> engines{"all"};
  std::vector<std::pair<std::uint32_t, std::uint32_t>> sizes{{80, 60}};
  std::vector<std::uint32_t> depths{0, 1, 2, 3, 5, 10, 16, 32};
  std::vector<std::uint32_t> spp{1, 4, 16, 64};
  std::vector<std::uint32_t> threads{0};
  std::vector<OffsetMode> offsets{OffsetMode::Bias};
  float bias = 0.001f;
  std::uint32_t seed = 0;
  ReferenceSpec reference;
};

// A sweep file: one sweep, or {"sweeps": [...]} whose entries override the top-level fields
// (e.g. the depth x spp grid plus a tessellation ladder), plus run options that flags override.
// Throws rtb::Error naming the file and the offending key.
struct SweepFile {
  std::vector<Sweep> sweeps;
  std::optional<int> repetitions;
  std::optional<double> maxSecondsPerPoint;
  std::optional<double> minTime;
  std::optional<std::uint32_t> crops;  // naive points over the budget by N crops (0: hardware threads)
};
SweepFile parseSweepJson(const std::string& text, const std::string& where);
// Relative scene file paths in it are resolved against the sweep file's folder.
SweepFile loadSweepFile(const std::string& path);
// Throws rtb::Error naming the first scene that is neither a built-in nor an existing file (with
// the closest built-in name): a typo is refused when the sweep is planned, not recorded per point.
void checkSceneSpecs(const std::vector<Sweep>& sweeps);

// Parsers for flag values; throw rtb::Error naming the flag and the expected form.
std::vector<std::pair<std::uint32_t, std::uint32_t>> parseSizes(const std::string& text, const std::string& flag);
std::vector<std::uint32_t> parseUintList(const std::string& text, const std::string& flag);
std::vector<std::string> parseStringList(const std::string& text);
OffsetMode parseOffset(const std::string& text, const std::string& flag);

// The ranges of the engine CLIs (rtb/cli.h, checkRenderSettings), for sweep files and flags alike:
// depth [0, 1024], spp [1, 1048576], sizes [1, 32768] and 2^28 pixels, bias finite in [0, 1e6),
// threads [0, kMaxThreads]. Each throws rtb::Error "WHERE: ..." naming the value.
void checkDepths(const std::vector<std::uint32_t>& depths, const std::string& where);
void checkSpps(const std::vector<std::uint32_t>& spps, const std::string& where);
void checkThreadCounts(const std::vector<std::uint32_t>& threads, const std::string& where);
void checkBias(double bias, const std::string& where);
// All of a sweep's values; `prefix` goes before each key's name ("sweep.json: depths: ...").
void checkSweepValues(const Sweep& s, const std::string& prefix);
const char* offsetName(OffsetMode mode);

// Turns engine specs into concrete ones ("all" -> the build's engines) and fixes the thread count
// of engines that ignore it, so that equivalent points collapse into one.
struct EngineResolver {
  std::function<std::vector<std::string>(const std::string& spec)> expand;
  std::function<std::uint32_t(const std::string& engine, std::uint32_t threads)> normalizeThreads;
};

// All points of the sweeps, without duplicates, ordered so that each (scene, engine) is built once,
// the naive engine runs before the others at each scene (its images are the agreement baseline),
// and depths and spp ascend (cheaper points first: their pilots bound the costlier ones).
std::vector<SweepPoint> expandSweeps(const std::vector<Sweep>& sweeps, const EngineResolver& resolver);

// The parts of a key() (as recorded in a CSV row): its settingsKey(), its reference settings
// ("none" or "spp:...,depth:...") and its machine.
std::string settingsKeyOf(const std::string& key);
std::string referencePartOf(const std::string& key);
// A key as key() writes it today: older versions named the reference engine ("engine:NAME," at the
// start of the reference part); rows read from disk are migrated with this.
std::string currentKey(const std::string& key);

// Reference render settings for a scene at one size, from every sweep that uses that scene. The
// seed is referenceSeed(sweep.seed): the reference draws samples independent of the images it grades
// (with the sweep's seed an spp-2 image's samples would be among the spp-8 reference's).
RenderSettings referenceSettings(const Sweep& sweep, std::uint32_t width, std::uint32_t height);
std::uint32_t referenceSeed(std::uint32_t sweepSeed);

// Content hash of (scene spec, scene content, code version, settings, pruning): the reference
// image's cache name. 16 hex digits (FNV-1a 64).
std::string referenceHash(const std::string& scene, const std::string& sceneHash, const std::string& codeVersion,
                          const RenderSettings& settings, float minWeight);

}  // namespace rtb::bench
