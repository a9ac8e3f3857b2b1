// rt-compare: the error measures between two images of the same size (RMSE, PSNR, max abs error
// and its pixel, mean abs error, FLIP, pixels over a threshold), a verdict with idiff's thresholds
// and exit codes, optionally a difference heatmap with its colour bar, and the commands that trace
// the worst pixel in both engines; or, with --rays, the first ray where two --trace-pixel trees part.
// usage: rt-compare A B [-fail A] [-warn A] [--heatmap FILE] [--scale S] [--json FILE] [--stats A.json B.json]
//        rt-compare --rays A.jsonl B.jsonl [--tolerance REL]     (0 same, 2 they differ, 4 an error)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rtb/flip.h"
#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtb/output_paths.h"
#include "rtb/provenance.h"
#include "rtb/ray_record.h"

namespace {

// idiff's process return codes (OpenImageIO documentation, "idiff: Process return codes").
enum Exit { kPass = 0, kWarn = 1, kFail = 2, kSizeMismatch = 3, kFileError = 4 };

struct Limit {
  double threshold, percent, hard;  // pixel over `threshold`; more than `percent` % of them, or any over `hard`
};

// Pixels whose largest channel difference exceeds t (a non-finite difference exceeds every t; the
// same Inf or NaN in both is no difference).
std::uint64_t pixelsOver(const rtb::Image& a, const rtb::Image& b, double t) {
  std::uint64_t n = 0;
  for (std::size_t p = 0; p < a.pixelCount(); ++p) {
    double m = 0;
    for (int c = 0; c < 3; ++c) m = std::max(m, rtb::channelDifference(a.rgb[3 * p + c], b.rgb[3 * p + c]));
    n += m > t;
  }
  return n;
}

bool exceeds(const rtb::Image& a, const rtb::Image& b, const rtb::ImageDiff& d, const Limit& l, std::uint64_t& over) {
  over = pixelsOver(a, b, l.threshold);
  return 100.0 * double(over) / double(a.pixelCount()) > l.percent || d.maxAbs > l.hard;
}

// idiff spells its options with one dash (-fail); CLI11 takes one-letter short options only.
std::vector<std::string> idiffSpellings(int argc, char** argv) {
  static const char* kNames[] = {"-fail", "-failpercent", "-hardfail", "-warn", "-warnpercent", "-hardwarn", "-scale"};
  std::vector<std::string> out;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    for (const char* n : kNames)
      if (a == n || a.rfind(std::string(n) + "=", 0) == 0) a = "-" + a;
    out.push_back(a);
  }
  return out;
}

// The render command of a --stats file, as the --trace-pixel command of pixel (x, y).
std::string traceCommandFromStats(const std::string& path, std::uint32_t x, std::uint32_t y, const std::string& out) {
  const std::string text = rtb::readTextFile(path, 1 << 20);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  try {
    if (j.is_discarded()) throw rtb::Error("not JSON");
    const nlohmann::json& st = j.at("settings");
    rtb::RenderSettings s;
    s.width = st.at("width").get<std::uint32_t>(), s.height = st.at("height").get<std::uint32_t>();
    s.spp = st.at("spp").get<std::uint32_t>(), s.maxDepth = st.at("max_depth").get<std::uint32_t>();
    s.bias = st.at("bias").get<float>(), s.seed = st.at("seed").get<std::uint32_t>();
    s.offset = st.at("offset").get<std::string>() == "robust" ? rtb::OffsetMode::Robust : rtb::OffsetMode::Bias;
    // The pruning changes the rays traced: a trace without the render's --min-weight is another tree.
    const float minWeight = st.value("min_weight", 0.0f);
    return rtb::tracePixelCommand(j.at("engine").get<std::string>(), j.at("scene").get<std::string>(), s, x, y, out,
                                  minWeight);
  } catch (const nlohmann::json::exception& e) {
    throw rtb::Error("--stats " + path + ": not an engine's --stats file (" + e.what() + ")");
  } catch (const rtb::Error& e) {
    throw rtb::Error("--stats " + path + ": not an engine's --stats file (" + e.what() + ")");
  }
}

int compareRays(const std::string& a, const std::string& b, double tolerance) {
  const std::vector<rtb::RayRecord> ra = rtb::parseRayTree(rtb::readTextFile(a, std::uint64_t(1) << 32), a);
  const std::vector<rtb::RayRecord> rb = rtb::parseRayTree(rtb::readTextFile(b, std::uint64_t(1) << 32), b);
  // Every sample traces at least its primary ray: an empty file is a trace that failed, and two of
  // them are not "the same ray tree".
  for (const auto& [name, rays] : {std::pair{&a, &ra}, {&b, &rb}})
    if (rays->empty()) throw rtb::Error(*name + ": no rays (an empty trace: did its --trace-pixel command fail?)");
  const rtb::RayTreeDiff d = rtb::compareRayTrees(ra, rb, tolerance);
  std::printf("%s vs %s: %s\n", a.c_str(), b.c_str(), rtb::describeRayTreeDiff(d, ra).c_str());
  if (!d.same && d.ray < ra.size()) std::printf("A: %s\n", rtb::rayRecordJson(ra[d.ray], false).c_str());
  if (!d.same && d.ray < rb.size()) std::printf("B: %s\n", rtb::rayRecordJson(rb[d.ray], false).c_str());
  return d.same ? kPass : kFail;
}

// The command line.
struct Args {
  std::string a, b, heatmap, json, scaleText = "0.05", peak = "1";
  double threshold = 1.0 / 255.0, tolerance = 0, scale = 0;  // scale 0: auto
  Limit fail{1e-6, 0, std::numeric_limits<double>::infinity()}, warn{1e-6, 0, std::numeric_limits<double>::infinity()};
  bool quiet = false, noFlip = false, rays = false;
  std::vector<std::string> statsFiles;
};

void addImageOptions(CLI::App& app, Args& o) {
  app.add_option("A", o.a, "First image (the test)")->required();
  app.add_option("B", o.b, "Second image (the reference)")->required();
  app.add_option("--fail", o.fail.threshold,
                 "FAILURE when more than --failpercent % of pixels differ by more than this (idiff -fail)")
      ->capture_default_str();
  app.add_option("--failpercent", o.fail.percent, "Percentage of pixels allowed over --fail")->capture_default_str();
  app.add_option("--hardfail", o.fail.hard, "FAILURE when any pixel differs by more than this")->capture_default_str();
  app.add_option("--warn", o.warn.threshold,
                 "WARNING when more than --warnpercent % of pixels differ by more than this (idiff -warn)")
      ->capture_default_str();
  app.add_option("--warnpercent", o.warn.percent, "Percentage of pixels allowed over --warn")->capture_default_str();
  app.add_option("--hardwarn", o.warn.hard, "WARNING when any pixel differs by more than this")->capture_default_str();
  app.add_option("--threshold", o.threshold,
                 "Report how many pixels differ by more than this (no effect on the verdict)")
      ->capture_default_str();
  app.add_option("--psnr-peak", o.peak,
                 "PSNR peak: 1 (rtbench's convention, for images in [0, 1]) or max (idiff's: the "
                 "largest value in either image, at least 1)")
      ->check(CLI::IsMember({"1", "max"}))
      ->capture_default_str();
  app.add_flag("--no-flip", o.noFlip, "Skip FLIP (the slowest measure on large images)");
}

void addOutputOptions(CLI::App& app, Args& o) {
  app.add_option("--heatmap", o.heatmap,
                 "Write a false-colour heatmap of the largest channel difference, with a colour bar");
  app.add_option("--scale", o.scaleText,
                 "Difference at the top (red) of the heatmap's colour bar, or 'auto' for the pair's "
                 "own largest difference")
      ->capture_default_str();
  app.add_option("--json", o.json, "Write the measures and the verdict as JSON");
  app.add_flag("--quiet,-q", o.quiet, "Print only the verdict");
  app.add_option("--stats", o.statsFiles,
                 "The two renders' --stats files: print the commands that trace the worst pixel")
      ->expected(2);
  app.add_flag("--rays", o.rays, "A and B are --trace-pixel JSON lines: name the first ray that differs (exit 2)");
  app.add_option("--tolerance", o.tolerance,
                 "--rays: relative float tolerance, |a-b| <= T*max(1,|a|,|b|) (default 0: exact)")
      ->check(CLI::NonNegativeNumber);
}

// Parses the command line into `o`; an exit code where it is bad (or --help).
std::optional<int> parseArgs(CLI::App& app, Args& o, int argc, char** argv) {
  std::vector<std::string> args = idiffSpellings(argc, argv);
  std::reverse(args.begin(), args.end());  // CLI11 takes a reversed vector
  try {
    app.parse(args);
    for (const auto& [name, v] : {std::pair{"--fail", o.fail.threshold},
                                  {"--warn", o.warn.threshold},
                                  {"--failpercent", o.fail.percent},
                                  {"--warnpercent", o.warn.percent},
                                  {"--hardfail", o.fail.hard},
                                  {"--hardwarn", o.warn.hard},
                                  {"--tolerance", o.tolerance}})
      if (!(v >= 0)) throw CLI::ValidationError(name, "must be a number >= 0");
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "rt-compare: error: %s (see --help)\n", e.what());
    return kFileError;
  }
  if (o.scaleText != "auto") {
    char* end = nullptr;
    o.scale = std::strtod(o.scaleText.c_str(), &end);
    if (end != o.scaleText.c_str() + o.scaleText.size() || !(o.scale > 0) || !std::isfinite(o.scale)) {
      std::fprintf(stderr, "rt-compare: error: --scale %s: expected a number > 0 or 'auto' (see --help)\n",
                   o.scaleText.c_str());
      return kFileError;
    }
  }
  return std::nullopt;
}

// The measures of one pair of images, and the verdict they give.
struct Measures {
  rtb::ImageDiff d;
  double peakValue = 1, psnr = 0, flip = 0;
  std::uint64_t failOver = 0, warnOver = 0;
  int code = kPass;
  const char* verdict = "PASS";
};

Measures measure(const Args& o, const rtb::Image& ia, const rtb::Image& ib) {
  Measures m;
  m.d = rtb::compareImages(ia, ib, o.threshold);
  m.peakValue = o.peak == "max" ? std::max({1.0, rtb::largestChannelValue(ia), rtb::largestChannelValue(ib)}) : 1.0;
  m.psnr = rtb::psnrWithPeak(m.d, m.peakValue);
  m.flip = o.noFlip ? std::nan("") : rtb::flipMean(ib, ia);
  const bool failed = exceeds(ia, ib, m.d, o.fail, m.failOver), warned = exceeds(ia, ib, m.d, o.warn, m.warnOver);
  m.code = failed ? kFail : warned ? kWarn : kPass;
  m.verdict = failed ? "FAILURE" : warned ? "WARNING" : "PASS";
  return m;
}

void printMeasures(const Args& o, const rtb::Image& ia, const Measures& m) {
  const rtb::ImageDiff& d = m.d;
  const double pixels = double(ia.pixelCount());
  std::printf("%s vs %s: %ux%u, RMSE %.6g, PSNR %.2f dB (peak %.6g%s), max abs %.6g at (%u, %u), mean abs %.6g",
              o.a.c_str(), o.b.c_str(), ia.width, ia.height, d.rmse, m.psnr, m.peakValue,
              o.peak == "max" ? ", idiff's convention" : "; --psnr-peak max for idiff's", d.maxAbs, d.maxI, d.maxJ,
              d.meanAbs);
  if (!o.noFlip) std::printf(", FLIP %.6g", m.flip);
  std::printf(", %llu pixels over %.4g (%.4f%%)\n", (unsigned long long)d.pixelsOver, o.threshold,
              100.0 * double(d.pixelsOver) / pixels);
  std::printf("  %llu pixels (%.4f%%) over --fail %.4g, %llu pixels (%.4f%%) over --warn %.4g\n",
              (unsigned long long)m.failOver, 100.0 * double(m.failOver) / pixels, o.fail.threshold,
              (unsigned long long)m.warnOver, 100.0 * double(m.warnOver) / pixels, o.warn.threshold);
}

// Where to look next, as pbrt prints how to restart at a failing pixel.
void printWorstPixel(const Args& o, const rtb::ImageDiff& d) {
  std::printf("worst pixel (%u, %u); trace it in both engines:\n", d.maxI, d.maxJ);
  if (o.statsFiles.size() == 2) {
    std::printf("  %s\n  %s\n", traceCommandFromStats(o.statsFiles[0], d.maxI, d.maxJ, "a.jsonl").c_str(),
                traceCommandFromStats(o.statsFiles[1], d.maxI, d.maxJ, "b.jsonl").c_str());
  } else {
    std::printf(
        "  (each render command with --trace-pixel %u,%u > a.jsonl / b.jsonl; --stats A.json B.json prints them)\n",
        d.maxI, d.maxJ);
  }
  std::printf("  rt-compare --rays a.jsonl b.jsonl\n");
}

std::string jsonReport(const Args& o, const rtb::Image& ia, const Measures& m, double shown) {
  auto finite = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(); };
  const rtb::ImageDiff& d = m.d;
  nlohmann::ordered_json j = {
      {"a", o.a},
      {"b", o.b},
      {"width", ia.width},
      {"height", ia.height},
      {"rmse", finite(d.rmse)},
      {"psnr", finite(m.psnr)},
      {"psnr_peak", m.peakValue},
      {"max_abs", finite(d.maxAbs)},
      {"max_pixel", {d.maxI, d.maxJ}},
      {"mean_abs", finite(d.meanAbs)},
      {"flip", finite(m.flip)},
      {"threshold", o.threshold},
      {"pixels_over", d.pixelsOver},
      {"fail", {{"threshold", o.fail.threshold}, {"percent", o.fail.percent}, {"pixels_over", m.failOver}}},
      {"warn", {{"threshold", o.warn.threshold}, {"percent", o.warn.percent}, {"pixels_over", m.warnOver}}},
      {"verdict", m.verdict},
      {"exit_code", m.code}};
  if (!o.heatmap.empty()) j["heatmap_scale"] = shown;
  return j.dump(2) + "\n";
}

int compareImageFiles(const CLI::App& app, const Args& o) {
  if (app.count("--tolerance")) throw rtb::Error("--tolerance is for --rays; images use --fail and --warn");
  // Outputs are checked before reading and written together at the end (rtb/files.h).
  if (app.count("--heatmap")) rtb::checkOutputPath(o.heatmap, "--heatmap " + o.heatmap);
  if (app.count("--json")) rtb::checkOutputPath(o.json, "--json " + o.json);
  // Neither output may overwrite the other or an input.
  for (const std::string& input : {o.a, o.b})
    rtb::checkDistinctOutputs({{"input", input}, {"--heatmap", o.heatmap}, {"--json", o.json}});
  const rtb::Image ia = rtb::readImage(o.a), ib = rtb::readImage(o.b);
  if (ia.width != ib.width || ia.height != ib.height) {
    std::fprintf(stderr, "rt-compare: %s is %ux%u but %s is %ux%u: not compared\n", o.a.c_str(), ia.width, ia.height,
                 o.b.c_str(), ib.width, ib.height);
    std::printf("FAILURE (sizes differ)\n");
    return kSizeMismatch;
  }
  const Measures m = measure(o, ia, ib);
  if (!o.quiet) printMeasures(o, ia, m);
  if (m.d.maxAbs > 0 && !o.quiet) printWorstPixel(o, m.d);
  std::vector<rtb::StagedFile> outputs;
  const double shown = o.scale > 0 ? o.scale : (m.d.maxAbs > 0 && std::isfinite(m.d.maxAbs) ? m.d.maxAbs : 1.0);
  if (!o.heatmap.empty()) {
    rtb::WriteOptions wo;
    wo.attributes = {{"rtb:heatmap_scale", shown}, {"rtb:heatmap_of", o.a + " vs " + o.b}};
    outputs.emplace_back(o.heatmap,
                         rtb::encodeImage(rtb::withColourBar(rtb::diffHeatmap(ia, ib, shown)), o.heatmap, wo));
    if (!o.quiet)
      std::printf(
          "  heatmap %s: colour bar at the bottom from 0 (black, left) to %.4g (red, right)%s, ticks every %.4g\n",
          o.heatmap.c_str(), shown, o.scale > 0 ? "" : " (auto: this pair's largest difference)", shown / 4);
  }
  if (!o.json.empty()) outputs.emplace_back(o.json, jsonReport(o, ia, m, shown));
  rtb::commitAll(outputs);
  std::printf("%s\n", m.verdict);
  return m.code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app(
      "rt-compare: error measures between two images (.pfm, .ppm; .exr/.png with OpenImageIO), and a "
      "verdict with idiff's thresholds and exit codes: 0 pass, 1 warning, 2 failure, 3 sizes differ, "
      "4 file or other error",
      "rt-compare");
  app.set_version_flag("--version", "rt-compare (rtbench 0.1.0, commit " + rtb::builtFromCommit() + ")");
  Args o;
  addImageOptions(app, o);
  addOutputOptions(app, o);
  if (const std::optional<int> code = parseArgs(app, o, argc, argv)) return *code;
  try {
    if (o.rays) {
      for (const char* opt : {"--heatmap", "--json", "--stats", "--threshold", "--scale", "--fail", "--warn"})
        if (app.count(opt)) throw rtb::Error(std::string("--rays compares ray trees: ") + opt + " is for images");
      return compareRays(o.a, o.b, o.tolerance);
    }
    return compareImageFiles(app, o);
  } catch (const rtb::Error& e) {
    std::fprintf(stderr, "rt-compare: error: %s\n", e.what());
    return kFileError;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "rt-compare: error: out of memory reading %s or %s\n", o.a.c_str(), o.b.c_str());
    return kFileError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rt-compare: error: %s\n", e.what());
    return kFileError;
  }
}
