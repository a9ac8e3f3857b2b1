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
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "flip.h"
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app(
      "rt-compare: error measures between two images (.pfm, .ppm; .exr/.png with OpenImageIO), and a "
      "verdict with idiff's thresholds and exit codes: 0 pass, 1 warning, 2 failure, 3 sizes differ, "
      "4 file or other error",
      "rt-compare");
  app.set_version_flag("--version", "rt-compare (rtbench 0.1.0, commit " + rtb::builtFromCommit() + ")");
  std::string a, b, heatmap, json, scaleText = "0.05", peak = "1";
  double threshold = 1.0 / 255.0;
  Limit fail{1e-6, 0, std::numeric_limits<double>::infinity()}, warn{1e-6, 0, std::numeric_limits<double>::infinity()};
  bool quiet = false, noFlip = false;
  app.add_option("A", a, "First image (the test)")->required();
  app.add_option("B", b, "Second image (the reference)")->required();
  app.add_option("--fail", fail.threshold,
                 "FAILURE when more than --failpercent % of pixels differ by more than this (idiff -fail)")
      ->capture_default_str();
  app.add_option("--failpercent", fail.percent, "Percentage of pixels allowed over --fail")->capture_default_str();
  app.add_option("--hardfail", fail.hard, "FAILURE when any pixel differs by more than this")->capture_default_str();
  app.add_option("--warn", warn.threshold,
                 "WARNING when more than --warnpercent % of pixels differ by more than this (idiff -warn)")
      ->capture_default_str();
  app.add_option("--warnpercent", warn.percent, "Percentage of pixels allowed over --warn")->capture_default_str();
  app.add_option("--hardwarn", warn.hard, "WARNING when any pixel differs by more than this")->capture_default_str();
  app.add_option("--threshold", threshold, "Report how many pixels differ by more than this (no effect on the verdict)")
      ->capture_default_str();
  app.add_option("--psnr-peak", peak,
                 "PSNR peak: 1 (rtbench's convention, for images in [0, 1]) or max (idiff's: the "
                 "largest value in either image, at least 1)")
      ->check(CLI::IsMember({"1", "max"}))
      ->capture_default_str();
  app.add_flag("--no-flip", noFlip, "Skip FLIP (the slowest measure on large images)");
  app.add_option("--heatmap", heatmap,
                 "Write a false-colour heatmap of the largest channel difference, with a colour bar");
  app.add_option("--scale", scaleText,
                 "Difference at the top (red) of the heatmap's colour bar, or 'auto' for the pair's "
                 "own largest difference")
      ->capture_default_str();
  app.add_option("--json", json, "Write the measures and the verdict as JSON");
  app.add_flag("--quiet,-q", quiet, "Print only the verdict");
  std::vector<std::string> statsFiles;
  bool rays = false;
  double tolerance = 0;
  app.add_option("--stats", statsFiles, "The two renders' --stats files: print the commands that trace the worst pixel")
      ->expected(2);
  app.add_flag("--rays", rays, "A and B are --trace-pixel JSON lines: name the first ray that differs (exit 2)");
  app.add_option("--tolerance", tolerance,
                 "--rays: relative float tolerance, |a-b| <= T*max(1,|a|,|b|) (default 0: exact)")
      ->check(CLI::NonNegativeNumber);
  std::vector<std::string> args = idiffSpellings(argc, argv);
  std::reverse(args.begin(), args.end());  // CLI11 takes a reversed vector
  try {
    app.parse(args);
    for (const auto& [name, v] : {std::pair{"--fail", fail.threshold},
                                  {"--warn", warn.threshold},
                                  {"--failpercent", fail.percent},
                                  {"--warnpercent", warn.percent},
                                  {"--hardfail", fail.hard},
                                  {"--hardwarn", warn.hard},
                                  {"--tolerance", tolerance}})
      if (!(v >= 0)) throw CLI::ValidationError(name, "must be a number >= 0");
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "rt-compare: error: %s (see --help)\n", e.what());
    return kFileError;
  }
  double scale = 0;  // 0: auto
  if (scaleText != "auto") {
    char* end = nullptr;
    scale = std::strtod(scaleText.c_str(), &end);
    if (end != scaleText.c_str() + scaleText.size() || !(scale > 0) || !std::isfinite(scale)) {
      std::fprintf(stderr, "rt-compare: error: --scale %s: expected a number > 0 or 'auto' (see --help)\n",
                   scaleText.c_str());
      return kFileError;
    }
  }
  try {
    if (rays) {
      for (const char* o : {"--heatmap", "--json", "--stats", "--threshold", "--scale", "--fail", "--warn"})
        if (app.count(o)) throw rtb::Error(std::string("--rays compares ray trees: ") + o + " is for images");
      return compareRays(a, b, tolerance);
    }
    if (app.count("--tolerance")) throw rtb::Error("--tolerance is for --rays; images use --fail and --warn");
    // Outputs are checked before reading and written together at the end (rtb/files.h).
    if (app.count("--heatmap")) rtb::checkOutputPath(heatmap, "--heatmap " + heatmap);
    if (app.count("--json")) rtb::checkOutputPath(json, "--json " + json);
    // Neither output may overwrite the other or an input.
    for (const std::string& input : {a, b})
      rtb::checkDistinctOutputs({{"input", input}, {"--heatmap", heatmap}, {"--json", json}});
    const rtb::Image ia = rtb::readImage(a), ib = rtb::readImage(b);
    if (ia.width != ib.width || ia.height != ib.height) {
      std::fprintf(stderr, "rt-compare: %s is %ux%u but %s is %ux%u: not compared\n", a.c_str(), ia.width, ia.height,
                   b.c_str(), ib.width, ib.height);
      std::printf("FAILURE (sizes differ)\n");
      return kSizeMismatch;
    }
    const rtb::ImageDiff d = rtb::compareImages(ia, ib, threshold);
    const double peakValue =
        peak == "max" ? std::max({1.0, rtb::largestChannelValue(ia), rtb::largestChannelValue(ib)}) : 1.0;
    const double psnr = rtb::psnrWithPeak(d, peakValue);
    const double flip = noFlip ? std::nan("") : rtb::flipMean(ib, ia);
    std::uint64_t failOver = 0, warnOver = 0;
    const bool failed = exceeds(ia, ib, d, fail, failOver), warned = exceeds(ia, ib, d, warn, warnOver);
    const int code = failed ? kFail : warned ? kWarn : kPass;
    const char* verdict = failed ? "FAILURE" : warned ? "WARNING" : "PASS";
    if (!quiet) {
      std::printf("%s vs %s: %ux%u, RMSE %.6g, PSNR %.2f dB (peak %.6g%s), max abs %.6g at (%u, %u), mean abs %.6g",
                  a.c_str(), b.c_str(), ia.width, ia.height, d.rmse, psnr, peakValue,
                  peak == "max" ? ", idiff's convention" : "; --psnr-peak max for idiff's", d.maxAbs, d.maxI, d.maxJ,
                  d.meanAbs);
      if (!noFlip) std::printf(", FLIP %.6g", flip);
      std::printf(", %llu pixels over %.4g (%.4f%%)\n", (unsigned long long)d.pixelsOver, threshold,
                  100.0 * double(d.pixelsOver) / double(ia.pixelCount()));
      std::printf("  %llu pixels (%.4f%%) over --fail %.4g, %llu pixels (%.4f%%) over --warn %.4g\n",
                  (unsigned long long)failOver, 100.0 * double(failOver) / double(ia.pixelCount()), fail.threshold,
                  (unsigned long long)warnOver, 100.0 * double(warnOver) / double(ia.pixelCount()), warn.threshold);
    }
    // Where to look next, as pbrt prints how to restart at a failing pixel.
    if (d.maxAbs > 0 && !quiet) {
      std::printf("worst pixel (%u, %u); trace it in both engines:\n", d.maxI, d.maxJ);
      if (statsFiles.size() == 2) {
        std::printf("  %s\n  %s\n", traceCommandFromStats(statsFiles[0], d.maxI, d.maxJ, "a.jsonl").c_str(),
                    traceCommandFromStats(statsFiles[1], d.maxI, d.maxJ, "b.jsonl").c_str());
      } else {
        std::printf(
            "  (each render command with --trace-pixel %u,%u > a.jsonl / b.jsonl; --stats A.json B.json prints them)\n",
            d.maxI, d.maxJ);
      }
      std::printf("  rt-compare --rays a.jsonl b.jsonl\n");
    }
    std::vector<rtb::StagedFile> outputs;
    const double shown = scale > 0 ? scale : (d.maxAbs > 0 && std::isfinite(d.maxAbs) ? d.maxAbs : 1.0);
    if (!heatmap.empty()) {
      rtb::WriteOptions wo;
      wo.attributes = {{"rtb:heatmap_scale", shown}, {"rtb:heatmap_of", a + " vs " + b}};
      outputs.emplace_back(heatmap, rtb::encodeImage(rtb::withColourBar(rtb::diffHeatmap(ia, ib, shown)), heatmap, wo));
      if (!quiet)
        std::printf(
            "  heatmap %s: colour bar at the bottom from 0 (black, left) to %.4g (red, right)%s, ticks every %.4g\n",
            heatmap.c_str(), shown, scale > 0 ? "" : " (auto: this pair's largest difference)", shown / 4);
    }
    if (!json.empty()) {
      auto finite = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(); };
      nlohmann::ordered_json j = {
          {"a", a},
          {"b", b},
          {"width", ia.width},
          {"height", ia.height},
          {"rmse", finite(d.rmse)},
          {"psnr", finite(psnr)},
          {"psnr_peak", peakValue},
          {"max_abs", finite(d.maxAbs)},
          {"max_pixel", {d.maxI, d.maxJ}},
          {"mean_abs", finite(d.meanAbs)},
          {"flip", finite(flip)},
          {"threshold", threshold},
          {"pixels_over", d.pixelsOver},
          {"fail", {{"threshold", fail.threshold}, {"percent", fail.percent}, {"pixels_over", failOver}}},
          {"warn", {{"threshold", warn.threshold}, {"percent", warn.percent}, {"pixels_over", warnOver}}},
          {"verdict", verdict},
          {"exit_code", code}};
      if (!heatmap.empty()) j["heatmap_scale"] = shown;
      outputs.emplace_back(json, j.dump(2) + "\n");
    }
    rtb::commitAll(outputs);
    std::printf("%s\n", verdict);
    return code;
  } catch (const rtb::Error& e) {
    std::fprintf(stderr, "rt-compare: error: %s\n", e.what());
    return kFileError;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "rt-compare: error: out of memory reading %s or %s\n", a.c_str(), b.c_str());
    return kFileError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rt-compare: error: %s\n", e.what());
    return kFileError;
  }
}
