#include "rtb/cli.h"

#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <chrono>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <sstream>
#include <tuple>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rtb/cli_estimate.h"
#include "rtb/engine_registry.h"
#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/interrupt.h"
#include "rtb/output_paths.h"
#include "rtb/progress_report.h"
#include "rtb/provenance.h"
#include "rtb/ray_record.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

// Seconds from the process's start (exec) to now: the dynamic linker, library constructors and
// static initialization before main(). /proc/self/stat field 22 is the start in clock ticks since
// boot (10 ms resolution at the usual USER_HZ of 100); negative when it cannot be read.
double secondsSinceProcessStart() {
  std::ifstream f("/proc/self/stat");
  std::string stat((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::size_t close = stat.rfind(')');  // the command name may hold spaces and parentheses
  if (close == std::string::npos) return -1;
  std::istringstream fields(stat.substr(close + 1));
  std::string field;
  for (int i = 3; i <= 22 && fields >> field; ++i)
    if (i == 22) {
      timespec now{};
      if (::clock_gettime(CLOCK_BOOTTIME, &now) != 0) return -1;
      const double start = std::stod(field) / double(::sysconf(_SC_CLK_TCK));
      return std::max(0.0, double(now.tv_sec) + now.tv_nsec * 1e-9 - start);
    }
  return -1;
}

// CLI11's "arguments were not expected" says nothing of what was meant: a flag this engine refuses
// gets its reason, a near miss gets the real flag; anything else keeps CLI11's words.
std::string explainExtras(const CLI::App& app, const CliSpec& spec, const std::string& fallback) {
  const std::vector<std::string> extras = app.remaining();
  for (const std::string& x : extras) {
    const std::string name = x.substr(0, x.find('='));
    for (const auto& [flag, reason] : spec.refusedFlags)
      if (name == flag) return flag + ": " + reason;
  }
  std::vector<std::string> known;
  for (const CLI::Option* o : app.get_options())
    for (const std::string& n : o->get_lnames()) known.push_back("--" + n);
  for (const std::string& x : extras) {
    if (x.size() < 2 || x[0] != '-' || std::isdigit(static_cast<unsigned char>(x[1]))) continue;
    const std::string guess = closestFlag(x, known);
    if (!guess.empty()) return "unknown option " + x.substr(0, x.find('=')) + "; did you mean " + guess + "?";
  }
  return fallback;
}

// The float as the user wrote it (0.001, not 0.0010000000474974513): the shortest decimal that reads
// back as the same float, as a double.
double shortestDouble(float v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::strtod(std::string(buf, end).c_str(), nullptr) : double(v);
}

// While the outputs are staged and committed, SIGINT and SIGTERM only set a flag: the second
// signal of InterruptGuard quits at once, which here would leave some outputs new and others old
// (or a temp file). A signal process-directed at any thread reaches this handler.
volatile sig_atomic_t g_heldSignal = 0;
extern "C" void holdSignal(int sig) {
  if (g_heldSignal == 0) g_heldSignal = sig;
}
class HoldInterrupts {
 public:
  HoldInterrupts() {
    struct sigaction sa {};
    sa.sa_handler = holdSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    ::sigaction(SIGINT, &sa, &m_oldInt);
    ::sigaction(SIGTERM, &sa, &m_oldTerm);
  }
  ~HoldInterrupts() {
    ::sigaction(SIGINT, &m_oldInt, nullptr);
    ::sigaction(SIGTERM, &m_oldTerm, nullptr);
  }
  HoldInterrupts(const HoldInterrupts&) = delete;
  HoldInterrupts& operator=(const HoldInterrupts&) = delete;
  static int held() { return g_heldSignal; }

 private:
  struct sigaction m_oldInt {
  }, m_oldTerm{};
};

// Testing: RTB_TEST_SIGNAL_AT_COMMIT_STEP=K sends this process SIGINT twice at step K of staging
// and committing the outputs (0: before the first is staged), as a user pressing Ctrl-C twice then.
std::function<void()> signalAtCommitStep() {
  const char* env = std::getenv("RTB_TEST_SIGNAL_AT_COMMIT_STEP");
  if (!env || !*env) return {};
  return [at = std::atoi(env), step = 0]() mutable {
    if (step++ == at) ::raise(SIGINT), ::raise(SIGINT);
  };
}

// The render's provenance, with how much of it the image holds (a Ctrl-C keeps a partial render).
std::vector<ImageAttribute> outputProvenance(const std::string& program, const std::string& sceneSpec,
                                             const RenderSettings& s, const RenderResult& r, float minWeight) {
  std::vector<ImageAttribute> a = renderProvenance(program, sceneSpec, s, r, minWeight);
  a.push_back({"rtb:spp_reached", std::int64_t(r.samplesDone)});
  a.push_back({"rtb:partial", std::string(r.samplesDone < s.spp ? "true" : "false")});
  return a;
}

}  // namespace

PixelBounds parseCrop(const std::string& text) {
  std::uint32_t v[4];
  const char* p = text.data();
  const char* end = text.data() + text.size();
  for (int n = 0; n < 4; ++n) {
    const auto [next, ec] = std::from_chars(p, end, v[n]);
    if (ec != std::errc() || next == p || (n < 3 && (next == end || *next != ',')) || (n == 3 && next != end))
      throw Error("--crop " + text + ": expected X0,X1,Y0,Y1, four pixel bounds (non-negative integers)");
    p = next + 1;
  }
  return {v[0], v[1], v[2], v[3]};
}

void checkCrop(const PixelBounds& c, std::uint32_t width, std::uint32_t height) {
  const std::string text =
      std::to_string(c.x0) + "," + std::to_string(c.x1) + "," + std::to_string(c.y0) + "," + std::to_string(c.y1);
  if (c.x0 >= c.x1 || c.y0 >= c.y1)
    throw Error("--crop " + text + ": the window is empty (it needs X0 < X1 and Y0 < Y1: pixels [X0,X1) x [Y0,Y1))");
  if (c.x1 > width || c.y1 > height)
    throw Error("--crop " + text + ": the window is not inside the " + std::to_string(width) + "x" +
                std::to_string(height) + " image (X1 <= width, Y1 <= height)");
}

void checkRenderSettings(const RenderSettings& s) {
  if (s.width < 1 || s.width > 32768 || s.height < 1 || s.height > 32768)
    throw Error("resolution " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                " out of range: width and height must be in [1, 32768]");
  if (std::uint64_t(s.width) * s.height > (std::uint64_t(1) << 28))
    throw Error("resolution " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                " is over 2^28 pixels; render tiles of it instead");
  if (s.spp < 1 || s.spp > (1u << 20)) throw Error("spp " + std::to_string(s.spp) + " out of range [1, 1048576]");
  if (s.maxDepth > 1024) throw Error("max depth " + std::to_string(s.maxDepth) + " out of range [0, 1024]");
  if (!(std::isfinite(s.bias) && s.bias >= 0 && s.bias < 1e6f))
    throw Error("bias must be a finite non-negative number");
}

std::uint64_t estimateSceneBytes(std::uint64_t triangles, const RenderSettings& s) {
  // Loaded mesh (3 indices + 3 normals + 3 uvs per triangle, ~1 position) and flattened soup
  // (3 positions, normals, uvs + mesh id), then two framebuffers (render and output conversion).
  const std::uint64_t mesh = triangles * (3 * 4 + 3 * 12 + 3 * 8 + 12);
  const std::uint64_t flat = triangles * (3 * 12 + 3 * 12 + 3 * 8 + 4);
  return mesh + flat + std::uint64_t(s.width) * s.height * 3 * sizeof(float) * 2;
}

void checkMemory(std::uint64_t bytes, std::uint64_t limit, const std::string& what) {
  MemoryBudget{limit}.check(bytes, what);
}

std::string statsJson(const std::string& sceneSpec, const RenderSettings& st, const SceneFeatures& f,
                      const RenderResult& r, const std::vector<std::pair<std::string, double>>& phases,
                      float minWeight) {
  nlohmann::ordered_json j;
  j["scene"] = sceneSpec;
  j["engine"] = r.engine;
  j["device"] = r.device;
  j["threads"] = r.threads;
  j["settings"] = {{"width", st.width},
                   {"height", st.height},
                   {"spp", st.spp},
                   {"max_depth", st.maxDepth},
                   {"bias", shortestDouble(st.bias)},
                   {"seed", st.seed},
                   {"offset", st.offset == OffsetMode::Robust ? "robust" : "bias"},
                   {"min_weight", shortestDouble(minWeight)}};  // the trace commands repeat it
  // A crop's image is the window of the settings' full size; its rays are the window's.
  if (!st.crop.whole())
    j["crop"] = {{"x0", st.crop.x0},
                 {"x1", st.crop.x1},
                 {"y0", st.crop.y0},
                 {"y1", st.crop.y1},
                 {"image_width", st.crop.width()},
                 {"image_height", st.crop.height()},
                 {"full_width", st.width},
                 {"full_height", st.height}};
  // A render stopped early (Ctrl-C, SIGTERM) is the mean of the samples it reached.
  j["partial"] = r.samplesDone < st.spp;
  j["spp_reached"] = r.samplesDone;
  j["triangles"] = f.triangles;
  j["features"] = f.describe();
  for (const RayKindInfo& k : kRayKinds) j["rays"][k.name] = r.rays.*k.count;
  j["rays"]["total"] = r.rays.total();
  j["build_seconds"] = r.buildSeconds;
  j["render_seconds"] = r.renderSeconds;
  j["wall_seconds"] = r.wallSeconds;
  // No rays counted (rt-vulkan --no-count-rays): no rate, rather than a rate of 0.
  if (r.rays.total() > 0 && r.renderSeconds > 0)
    j["mrays_per_second"] = double(r.rays.total()) / r.renderSeconds / 1e6;
  else
    j["mrays_per_second"] = nullptr;
  j["non_finite_values"] = r.image.nonFiniteCount();
  for (const auto& [key, value] : r.extra) j[key] = value;
  if (!phases.empty()) {
    nlohmann::ordered_json p = nlohmann::ordered_json::object();
    for (const auto& [key, value] : phases) p[key] = value;
    j["phases_seconds"] = p;
  }
  return j.dump(2) + "\n";
}

std::string closestFlag(const std::string& flag, const std::vector<std::string>& known) {
  std::string name = flag.substr(0, flag.find('='));
  name.erase(0, name.find_first_not_of('-'));
  if (name.empty()) return "";
  auto has = [&](const std::string& f) { return std::find(known.begin(), known.end(), f) != known.end(); };
  // Names other renderers use for our flags: no edit distance links --samples to --spp.
  static const std::pair<const char*, const char*> synonyms[] = {
      {"samples", "spp"},     {"sample", "spp"},     {"samples-per-pixel", "spp"},
      {"max-depth", "depth"}, {"maxdepth", "depth"}, {"bounces", "depth"},
      {"output", "out"},      {"epsilon", "bias"}};
  for (const auto& [alias, target] : synonyms)
    if (name == alias && has(std::string("--") + target)) return std::string("--") + target;
  std::string best;
  std::size_t bestDistance = 3;  // more than two edits is a different word, not a typo
  for (const std::string& k : known) {
    const std::string kn = k.substr(k.find_first_not_of('-'));
    std::vector<std::size_t> row(kn.size() + 1);  // Levenshtein distance, one row at a time
    for (std::size_t j = 0; j <= kn.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= name.size(); ++i) {
      std::size_t diagonal = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= kn.size(); ++j) {
        const std::size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (name[i - 1] == kn[j - 1] ? 0 : 1)});
        diagonal = up;
      }
    }
    // Half the name or more changed (--x for --out) is no longer a resemblance.
    if (row[kn.size()] < bestDistance && 2 * row[kn.size()] < std::max(name.size(), kn.size())) {
      bestDistance = row[kn.size()];
      best = k;
    }
  }
  return best;
}

std::pair<std::uint32_t, std::uint32_t> resolveResolution(std::uint32_t sceneWidth, std::uint32_t sceneHeight,
                                                          std::optional<std::uint32_t> width,
                                                          std::optional<std::uint32_t> height) {
  auto derive = [](std::uint32_t given, std::uint32_t along, std::uint32_t across) {
    // A side out of range is not scaled, so checkRenderSettings names it beside the scene's other side.
    if (given < 1 || given > 32768 || along == 0) return across;
    return std::max<std::uint32_t>(1, std::uint32_t(std::llround(double(given) * across / along)));
  };
  if (width && height) return {*width, *height};
  if (width) return {*width, derive(*width, sceneWidth, sceneHeight)};
  if (height) return {derive(*height, sceneHeight, sceneWidth), *height};
  return {sceneWidth, sceneHeight};
}

namespace {
// A malformed flag value found after parsing (--trace-pixel 1,2,): a command-line error, exit 2.
struct UsageError : Error {
  using Error::Error;
};

// Bounds the ray tree --trace-pixel may record by the memory allowed, and says beforehand when
// the scene's bound on its rays is above that (a glass scene at depth 64: 2^65 rays a sample).
void limitRayTrace(const CliSpec& spec, const MemoryBudget& budget, const SceneFeatures& f, std::size_t lights,
                   const RenderSettings& s, const PixelSample& p) {
  const std::uint64_t limit = std::max<std::uint64_t>(1, std::min(kMaxRayRecords, budget.limit() / kRayRecordBytes));
  setRayRecordLimit(limit);
  const double bound = maxRaysPerSample(f, lights, s.maxDepth) * (p.sample ? 1.0 : double(s.spp));
  if (bound > double(limit))
    std::fprintf(stderr,
                 "%s: warning: --trace-pixel: the scene allows up to %.3g rays for this pixel at depth %u; the "
                 "trace stops with an error past %llu rays (%s)\n",
                 spec.program.c_str(), bound, s.maxDepth, (unsigned long long)limit,
                 budget.bytes ? "--max-memory" : "the memory available");
}

// The command line's values; what it leaves out the scene's own settings fill.
struct CliArgs {
  std::string sceneSpec = "pen-glass", out, stats, offset, tracePixel, costImage, crop;
  std::optional<std::uint32_t> width, height, spp, depth, seed;
  std::optional<float> bias;
  bool listScenes = false, quiet = false, srgb = false, noEstimate = false, estimateOnly = false;
  std::optional<double> maxMemoryMiB;
  EngineOptions options;
};

// Wall time of each step of the process, for cold-start breakdowns (scripts/cold_start.py).
class PhaseTimes {
 public:
  void operator()(const char* name) {
    const auto now = std::chrono::steady_clock::now();
    m_phases.emplace_back(name, std::chrono::duration<double>(now - m_last).count());
    m_last = now;
  }
  const std::vector<std::pair<std::string, double>>& phases() const { return m_phases; }

 private:
  std::vector<std::pair<std::string, double>> m_phases{{"startup", secondsSinceProcessStart()}};
  std::chrono::steady_clock::time_point m_last = std::chrono::steady_clock::now();
};

void addSceneOptions(CLI::App& app, CliArgs& a) {
  app.add_option("--scene", a.sceneSpec, "Built-in scene (name[:tess=N]), .json scene or .geo/.obj mesh")
      ->capture_default_str();
  // The defaults are the scene's; built-in scenes (and JSON scenes without a "render" key) use these.
  const RenderSettings d;
  std::ostringstream biasText;
  biasText << d.bias;
  const std::string size = std::to_string(d.width) + "x" + std::to_string(d.height);
  app.add_option("--width", a.width,
                 "Image width in pixels (default: the scene's, " + size +
                     " for built-ins; alone, the height follows the scene's aspect)");
  app.add_option("--height", a.height,
                 "Image height in pixels (default: the scene's, " + size +
                     " for built-ins; alone, the width follows the scene's aspect)");
  app.add_option("--spp", a.spp,
                 "Samples per pixel (jittered; 1 = pixel centre; default: the scene's, " + std::to_string(d.spp) +
                     " for built-ins)");
  app.add_option("--depth", a.depth,
                 "Maximum recursion depth (0 = primary and shadow rays only; default: the scene's, " +
                     std::to_string(d.maxDepth) + " for built-ins)");
  app.add_option("--bias", a.bias,
                 "Offset distance for --offset bias (default: the scene's, " + biasText.str() + " for built-ins)");
  app.add_option("--offset", a.offset, "Ray-origin offset mode: bias or robust")
      ->check(CLI::IsMember({"bias", "robust"}));
  app.add_option("--seed", a.seed, "Sampling seed");
  app.add_option("--min-weight", a.options.minWeight,
                 "Skip secondary branches whose path weight is below this (0: never)")
      ->check(CLI::Range(0.0f, 1.0f));
  app.add_option("--crop", a.crop,
                 "Render only pixels [X0,X1) x [Y0,Y1) of the image (X0,X1,Y0,Y1), with the rays they get in the "
                 "whole render; the output is the window's size");
}

void addOutputOptions(CLI::App& app, CliArgs& a) {
  app.add_option("--out", a.out, "Output image (.pfm, .ppm; .exr, .png with OpenImageIO)");
  app.add_option("--stats", a.stats, "Write render statistics as JSON to this file");
  app.add_option("--trace-pixel", a.tracePixel,
                 "Print the ray tree of pixel X,Y (of sample SAMPLE, else of every sample) as JSON lines on "
                 "standard output, one ray per line, instead of rendering");
  app.add_option("--cost-image", a.costImage,
                 "Also write the render's cost per pixel as a float image (.pfm, .exr): R rays traced, "
                 "G microseconds (CPU engines; 0 on the GPU), B what R rounds away above 2^24 rays (R + B exact)");
  app.add_flag("--srgb", a.srgb, "Apply the sRGB curve to 8-bit outputs (for viewing; default: none, like the lesson)");
  app.add_option("--max-memory", a.maxMemoryMiB,
                 "Refuse a render whose estimated host memory exceeds this many MiB (default: what is available)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--list-scenes", a.listScenes, "List the built-in scenes and exit");
  app.add_flag("--quiet,-q", a.quiet, "No progress, estimate or summary (warnings still)");
  auto* noEstimateFlag = app.add_flag("--no-estimate", a.noEstimate,
                                      "Start rendering at once: no pilot renders, no estimate of rays and time");
  app.add_flag("--estimate-only", a.estimateOnly, "Print the estimate of rays and time, then exit without rendering")
      ->excludes(noEstimateFlag);
}

// Every output is checked before any work, so a bad path does not cost a render. Returns the
// pixel --trace-pixel asks for.
std::optional<PixelSample> checkOutputs(const CLI::App& app, CliArgs& a, const CliSpec& spec) {
  std::optional<PixelSample> tracing;
  if (app.count("--trace-pixel")) {
    try {
      tracing = parsePixelSample(a.tracePixel, "--trace-pixel");
    } catch (const Error& e) {
      throw UsageError(e.what());
    }
    if (app.count("--out") || app.count("--stats") || app.count("--cost-image"))
      throw UsageError(
          "--trace-pixel traces one pixel and renders no image: leave out --out, --stats and --cost-image");
  }
  if (app.count("--cost-image")) {
    checkOutputPath(a.costImage, "--cost-image " + a.costImage);
    const std::string ext = std::filesystem::path(a.costImage).extension().string();
    if (ext != ".pfm" && ext != ".exr")
      throw Error("--cost-image " + a.costImage + ": needs a float format, .pfm or .exr (counts exceed 8 bits)");
    if (!imageFormatSupported(a.costImage))
      throw Error("--cost-image " + a.costImage + ": unsupported image format in this build");
    a.options.costImage = true;
  }
  if (app.count("--out")) {
    checkOutputPath(a.out, "--out " + a.out);
    if (!imageFormatSupported(a.out)) throw Error("--out " + a.out + ": unsupported image format in this build");
    // Float formats store linear radiance; the sRGB curve is only for 8-bit viewing copies.
    if (a.srgb && imageFormatIsFloat(a.out))
      std::fprintf(stderr,
                   "%s: warning: --srgb has no effect on %s (a float format stores linear values); "
                   "write a .png or .ppm for an sRGB image\n",
                   spec.program.c_str(), a.out.c_str());
  }
  if (app.count("--stats")) checkOutputPath(a.stats, "--stats " + a.stats);
  checkDistinctOutputs({{"--out", a.out}, {"--stats", a.stats}, {"--cost-image", a.costImage}});
  return tracing;
}

// The scene's settings with the command line's over them.
RenderSettings settingsFor(const Scene& scene, const CliArgs& a, const CLI::App& app) {
  RenderSettings s = scene.settings;
  std::tie(s.width, s.height) = resolveResolution(s.width, s.height, a.width, a.height);
  if (a.spp) s.spp = *a.spp;
  if (a.depth) s.maxDepth = *a.depth;
  if (a.bias) s.bias = *a.bias;
  if (a.seed) s.seed = *a.seed;
  if (!a.offset.empty()) s.offset = a.offset == "robust" ? OffsetMode::Robust : OffsetMode::Bias;
  checkRenderSettings(s);
  if (app.count("--crop")) {
    // A bad window is a bad command line (exit 2), found before the scene's engine is built.
    try {
      s.crop = parseCrop(a.crop);
      checkCrop(s.crop, s.width, s.height);
    } catch (const Error& e) {
      throw UsageError(e.what());
    }
  }
  return s;
}

int printRayTree(const CliSpec& spec, Engine& engine, const RenderSettings& s, const PixelSample& p, bool quiet) {
  const std::vector<RayRecord> rays = engine.tracePixel(s, p.x, p.y, p.sample);
  const std::string text = rayTreeJsonLines(rays, engine.name().find("double") == std::string::npos);
  if (std::fwrite(text.data(), 1, text.size(), stdout) != text.size() || std::fflush(stdout) != 0)
    throw Error("--trace-pixel: cannot write to standard output");
  if (!quiet)
    std::fprintf(stderr, "%s: pixel (%u, %u)%s: %zu rays\n", spec.program.c_str(), p.x, p.y,
                 p.sample ? (" sample " + std::to_string(*p.sample)).c_str() : " every sample", rays.size());
  return 0;
}

// The pilot renders' estimate (unless --no-estimate). Returns an exit code where the command
// ends here: --estimate-only, or a signal during the pilots.
std::optional<int> runEstimate(const CliSpec& spec, const CliArgs& a, Engine& engine, const RenderSettings& s,
                               const SceneFeatures& features, std::size_t lights, RenderEstimate& estimate) {
  if (a.noEstimate) return std::nullopt;
  estimate = estimateRender(engine, s, features, lights, a.options.minWeight, engineBinaryIsGpu(spec.program));
  if ((estimate.ran && !a.quiet) || a.estimateOnly)
    std::fprintf(stderr, "%s: %s\n", spec.program.c_str(), estimate.line.c_str());
  if (!estimate.warning.empty()) std::fprintf(stderr, "%s: %s\n", spec.program.c_str(), estimate.warning.c_str());
  if (a.estimateOnly) return 0;
  // A signal during the pilots: the user saw enough; do not start the render's first pass.
  if (const int sig = InterruptGuard::received()) {
    std::fprintf(stderr, "%s: %s during the estimate: nothing rendered, nothing written\n", spec.program.c_str(),
                 sig == SIGINT ? "SIGINT" : "SIGTERM");
    return 128 + sig;
  }
  return std::nullopt;
}

// The render with its progress line; a signal stops it after the pass in flight.
RenderResult renderWithProgress(const CliSpec& spec, Engine& engine, const RenderSettings& s, bool quiet) {
  ProgressReport report(spec.program, s.spp, ::isatty(2), [](const std::string& text) {
    std::fputs(text.c_str(), stderr);
    std::fflush(stderr);
  });
  const auto t0 = std::chrono::steady_clock::now();
  RenderResult r = engine.render(s, [&](const RenderProgress& p) {
    if (!quiet) report.update(p, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return InterruptGuard::received() == 0;
  });
  report.finish();
  return r;
}

// Outputs are staged and committed together: a failure in any leaves every one untouched, and a
// signal meanwhile waits (the caller's HoldInterrupts) until all are in place. Returns what it wrote.
std::string commitOutputs(const CliArgs& a, const RenderSettings& s, const SceneFeatures& features,
                          const RenderResult& r, PhaseTimes& phase, const std::string& program) {
  const std::function<void()> testSignal = signalAtCommitStep();
  auto step = [&] {
    if (testSignal) testSignal();
  };
  std::vector<StagedFile> outputs;
  const std::vector<ImageAttribute> provenance = outputProvenance(program, a.sceneSpec, s, r, a.options.minWeight);
  if (!a.out.empty()) {
    step();
    outputs.emplace_back(a.out, encodeImage(r.image, a.out, WriteOptions{a.srgb, provenance}));
  }
  if (!a.costImage.empty()) {
    if (r.cost.empty()) throw Error("--cost-image: the " + r.engine + " engine returned no cost image");
    WriteOptions co{false, provenance};
    co.attributes.push_back({"rtb:content", std::string("cost per pixel: R rays traced, G microseconds")});
    step();
    outputs.emplace_back(a.costImage, encodeImage(costImageToImage(r.cost), a.costImage, co));
  }
  phase("image_write");  // the encoding; the bytes reach the disk with the stats, below
  if (!a.stats.empty()) {
    step();
    outputs.emplace_back(a.stats, statsJson(a.sceneSpec, s, features, r, phase.phases(), a.options.minWeight));
  }
  // commitAll's order (direct targets, then the renames), one step at a time for the test hook.
  for (StagedFile& f : outputs)
    if (f.direct()) step(), f.commit();
  for (StagedFile& f : outputs) step(), f.commit();
  std::string wrote;
  for (const StagedFile& f : outputs) wrote += (wrote.empty() ? "" : " and ") + f.path();
  return wrote;
}

void printSummary(const CliSpec& spec, const CliArgs& a, const Scene& scene, const RenderSettings& s,
                  const SceneFeatures& features, const RenderResult& r) {
  char rays[96] = "rays not counted (--no-count-rays)";
  if (a.options.countRays)
    std::snprintf(rays, sizeof rays, "%llu rays (%.2f Mrays/s)", (unsigned long long)r.rays.total(),
                  r.renderSeconds > 0 ? double(r.rays.total()) / r.renderSeconds / 1e6 : 0.0);
  std::fprintf(stderr, "%s: %s %ux%u%s spp %u depth %u: %zu triangles, %.3f s build, %.3f s render, %s%s%s\n",
               spec.program.c_str(), scene.name.c_str(), s.width, s.height,
               s.crop.whole() ? "" : (" crop " + a.crop).c_str(), s.spp, s.maxDepth, features.triangles, r.buildSeconds,
               r.renderSeconds, rays, a.out.empty() ? "" : " -> ", a.out.c_str());
}

// The render after its estimate, and its outputs; the exit code.
int renderAndWrite(const CliSpec& spec, const CliArgs& a, Engine& engine, const Scene& scene, const RenderSettings& s,
                   const SceneFeatures& features, PhaseTimes& phase) {
  // From here a signal stops the render after its pass in flight and keeps what is done.
  InterruptGuard interrupts(spec.program);
  RenderEstimate estimate;
  if (const std::optional<int> done = runEstimate(spec, a, engine, s, features, scene.lights.size(), estimate))
    return *done;
  if (!a.noEstimate) phase("estimate");
  RenderResult r = renderWithProgress(spec, engine, s, a.quiet);
  phase("render");
  // What the estimate said, beside what the render did (the estimate's back-test reads them).
  if (estimate.ran) {
    r.extra.emplace_back("estimate_seconds", estimate.cost.seconds);
    r.extra.emplace_back("estimate_rays", estimate.cost.rays);
    r.extra.emplace_back("estimate_pilot_seconds", estimate.pilotSeconds);
  }
  const std::size_t bad = r.image.nonFiniteCount();
  if (bad) throw Error("the image has " + std::to_string(bad) + " non-finite values; no output written");
  const HoldInterrupts hold;
  const std::string wrote = commitOutputs(a, s, features, r, phase, spec.program);
  if (const int sig = InterruptGuard::received() ? InterruptGuard::received() : HoldInterrupts::held()) {
    std::fprintf(stderr, "%s: %s: stopped at %u of %u spp%s%s\n", spec.program.c_str(),
                 sig == SIGINT ? "SIGINT" : "SIGTERM", r.samplesDone, s.spp,
                 r.samplesDone < s.spp ? " (a partial render)" : "",
                 wrote.empty() ? ", nothing to write (no --out or --stats)" : ("; wrote " + wrote).c_str());
    return 128 + sig;
  }
  if (!a.quiet) printSummary(spec, a, scene, s, features, r);
  return 0;
}

// Everything after parsing: the scene, the engine, then the ray tree or the render.
int runParsed(const CLI::App& app, CliArgs& a, const CliSpec& spec, PhaseTimes& phase) {
  if (a.listScenes) {
    for (const auto& b : builtinScenes()) std::printf("%-12s %s\n", b.name.c_str(), b.description.c_str());
    return 0;
  }
  if (spec.preRun && spec.preRun()) return 0;
  const std::optional<PixelSample> tracing = checkOutputs(app, a, spec);
  // Rounded up, so that a tiny --max-memory is a tiny limit rather than none (0 means "available").
  const MemoryBudget budget{
      a.maxMemoryMiB ? std::uint64_t(std::clamp(std::ceil(*a.maxMemoryMiB * 1048576.0), 1.0, 9e18)) : 0};
  phase("parse");
  Scene scene = loadScene(a.sceneSpec, budget);
  for (const std::string& w : scene.warnings)
    std::fprintf(stderr, "%s: warning: %s\n", spec.program.c_str(), w.c_str());
  const RenderSettings s = settingsFor(scene, a, app);
  if (tracing) checkPixelSample(*tracing, s, "--trace-pixel");
  const SceneFeatures features = analyzeScene(scene);
  phase("scene");
  auto engine = spec.factory(a.options);
  phase("engine_create");
  checkMemory(estimateSceneBytes(features.triangles, s) + engine->estimateHostBytes(features.triangles, s),
              budget.bytes,
              "scene '" + a.sceneSpec + "' (" + std::to_string(features.triangles) + " triangles) at " +
                  std::to_string(s.width) + "x" + std::to_string(s.height));
  const FlatScene flat = flatten(scene);
  phase("flatten");
  engine->build(flat);
  phase("build");
  if (tracing) {
    limitRayTrace(spec, budget, features, scene.lights.size(), s, *tracing);
    return printRayTree(spec, *engine, s, *tracing, a.quiet);
  }
  return renderAndWrite(spec, a, *engine, scene, s, features, phase);
}
}  // namespace

int runCli(int argc, char** argv, const CliSpec& spec) {
  PhaseTimes phase;
  CLI::App app(spec.description, spec.program);
  app.set_version_flag("--version", "rtbench 0.1.0");
  CliArgs a;
  addSceneOptions(app, a);
  addOutputOptions(app, a);
  if (spec.addOptions) spec.addOptions(app, a.options);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::string message = e.what();
    if (dynamic_cast<const CLI::ExtrasError*>(&e)) message = explainExtras(app, spec, message);
    std::fprintf(stderr, "%s: error: %s (see --help)\n", spec.program.c_str(), message.c_str());
    return 2;
  }
  // A file-size limit (ulimit -f) or a full disk must fail the write with an error, not kill us.
  ::signal(SIGXFSZ, SIG_IGN);
  try {
    return runParsed(app, a, spec, phase);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: error: %s (see --help)\n", spec.program.c_str(), e.what());
    return 2;
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", spec.program.c_str(), e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: error: out of memory\n", spec.program.c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", spec.program.c_str(), e.what());
    return 1;
  }
}

}  // namespace rtb
