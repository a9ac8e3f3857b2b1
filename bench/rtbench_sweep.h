// What rtbench measures: sweep definitions (flags or a JSON file) expanded into sweep points, each
// with a stable key that identifies it in the results table across runs.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "rtb/scene.h"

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
  // The reference this point is compared with (not part of the key); empty: none.
  std::optional<RenderSettings> reference;
  std::string referenceEngine = "auto";
  float referenceMinWeight = 0.0f;

  RenderSettings settings() const;
  // Identity of the point in the CSV: every field, in a fixed order. Two points are the same
  // measurement exactly when their keys are equal.
  std::string key() const;
  // Google Benchmark name, e.g. "pen-glass/embree/320x240/spp:4/depth:5/bias/threads:0".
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
  // Branches whose path weight falls below this are not traced (EngineOptions::minWeight). Without
  // pruning, a glass's Whitted ray tree grows ~1.5x per depth level; at 1e-5 pen-glass changes by
  // < 2e-4 per pixel at depth 16 while tracing ~25x fewer rays.
  float minWeight = 1e-5f;
  // The reference's own sampling seed, so that its samples are independent of those of the images
  // it grades (DESIGN §6); unset: the sweep's seed.
  std::optional<std::uint32_t> seed;
};

// A cross product of settings. An empty engine list, or "all", means every engine in the build.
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
};
SweepFile parseSweepJson(const std::string& text, const std::string& where);
SweepFile loadSweepFile(const std::string& path);

// Parsers for flag values; throw rtb::Error naming the flag and the expected form.
std::vector<std::pair<std::uint32_t, std::uint32_t>> parseSizes(const std::string& text, const std::string& flag);
std::vector<std::uint32_t> parseUintList(const std::string& text, const std::string& flag);
std::vector<std::string> parseStringList(const std::string& text);
OffsetMode parseOffset(const std::string& text, const std::string& flag);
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

// Reference render settings for a scene at one size, from every sweep that uses that scene.
RenderSettings referenceSettings(const Sweep& sweep, std::uint32_t width, std::uint32_t height);

// Content hash of (scene, settings, pruning): the reference image's cache name. 16 hex digits
// (FNV-1a 64).
std::string referenceHash(const std::string& scene, const RenderSettings& settings, float minWeight);
std::string fnv1aHex(const std::string& bytes);

}  // namespace rtb::bench
