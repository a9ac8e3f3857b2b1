// The command-line front end every engine binary shares (rt-naive, rt-embree, rt-vulkan):
// scene selection, render settings, output, stats, progress. Each binary's main() is one call.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "rtb/render.h"

namespace CLI {
class App;  // CLI11's, declared only: the engine binaries include CLI11, this header's users need not
}  // namespace CLI

namespace rtb {

using EngineFactory = std::function<std::unique_ptr<Engine>(const EngineOptions&)>;

struct CliSpec {
  std::string program;      // "rt-naive"
  std::string description;  // one line for --help
  EngineFactory factory;
  // Engine-specific flags: called with the CLI11 app to add options bound into EngineOptions.
  std::function<void(CLI::App& app, EngineOptions& options)> addOptions;
  // Extra action flags such as --list-devices: return true when handled (the program then exits 0).
  std::function<bool()> preRun;
  // Flags this engine refuses on purpose, with the reason shown instead of CLI11's "not expected"
  // (rt-naive: --threads, since it is single-threaded by design).
  std::vector<std::pair<std::string, std::string>> refusedFlags;
};

// Parses argv, loads the scene, renders, writes --out and --stats. Returns the process exit code:
// 0 on success, 1 on a user error (one line on stderr), 2 on a bad command line.
int runCli(int argc, char** argv, const CliSpec& spec);

// The stats JSON written by --stats (and read by the harness): scene, settings, triangles,
// rays by kind, build and render seconds, Mrays/s; `phases` (name, wall seconds) become
// "phases_seconds", the CLI's cold-start breakdown (startup = exec to main).
std::string statsJson(const std::string& sceneSpec, const RenderSettings& settings, const SceneFeatures& features,
                      const RenderResult& result, const std::vector<std::pair<std::string, double>>& phases = {},
                      float minWeight = 0.0f);

// The option of `known` (long names with their dashes) that an unknown `flag` most likely meant:
// a common synonym (--samples: --spp) or a typo within two edits; empty when none is close.
std::string closestFlag(const std::string& flag, const std::vector<std::string>& known);

// The image size for the --width/--height given (0: not given): one side alone keeps the scene's
// aspect ratio, the other side rounded to the nearest pixel.
std::pair<std::uint32_t, std::uint32_t> resolveResolution(std::uint32_t sceneWidth, std::uint32_t sceneHeight,
                                                          std::optional<std::uint32_t> width,
                                                          std::optional<std::uint32_t> height);

// --crop X0,X1,Y0,Y1: four non-negative integers, else one rtb::Error line naming the flag.
PixelBounds parseCrop(const std::string& text);
// Refuses a window that is empty or not inside the width x height image (rtb::Error).
void checkCrop(const PixelBounds& crop, std::uint32_t width, std::uint32_t height);
// Worker threads of a multi-threaded engine (rt-embree --threads, rtbench's threads): 0 is all cores.
inline constexpr std::uint32_t kMaxThreads = 4096;

// Refuses absurd settings (size, spp, depth, bias) with one rtb::Error line.
void checkRenderSettings(const RenderSettings& s);

// Bytes a render needs on the host before the engine's own share: the scene in its loaded and
// flattened forms and the framebuffer.
std::uint64_t estimateSceneBytes(std::uint64_t triangles, const RenderSettings& s);

// Throws rtb::Error with the estimate when `bytes` exceeds `limit` (0: the memory available now,
// from /proc/meminfo).
void checkMemory(std::uint64_t bytes, std::uint64_t limit, const std::string& what);

}  // namespace rtb
