// rt-compare: the error measures between two images of the same size (RMSE, PSNR, max abs error
// and its pixel, mean abs error, pixels over a threshold), optionally a difference heatmap, and the
// commands that trace the worst pixel in both engines; or, with --rays, the first ray where two
// --trace-pixel ray trees part.
// usage: rt-compare A B [--threshold T] [--heatmap FILE] [--json FILE] [--stats A.json B.json]
//        rt-compare --rays A.jsonl B.jsonl [--tolerance REL]
// Exit status: 0 same (images: always), 1 an error, 2 a bad command line, 3 the ray trees differ.
#include <cstdio>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtb/ray_record.h"

namespace {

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
    return rtb::tracePixelCommand(j.at("engine").get<std::string>(), j.at("scene").get<std::string>(), s, x, y, out);
  } catch (const nlohmann::json::exception& e) {
    throw rtb::Error("--stats " + path + ": not an engine's --stats file (" + e.what() + ")");
  } catch (const rtb::Error& e) {
    throw rtb::Error("--stats " + path + ": not an engine's --stats file (" + e.what() + ")");
  }
}

int compareRays(const std::string& a, const std::string& b, double tolerance) {
  const std::vector<rtb::RayRecord> ra = rtb::parseRayTree(rtb::readTextFile(a, std::uint64_t(1) << 32), a);
  const std::vector<rtb::RayRecord> rb = rtb::parseRayTree(rtb::readTextFile(b, std::uint64_t(1) << 32), b);
  const rtb::RayTreeDiff d = rtb::compareRayTrees(ra, rb, tolerance);
  std::printf("%s vs %s: %s\n", a.c_str(), b.c_str(), rtb::describeRayTreeDiff(d, ra).c_str());
  if (!d.same && d.ray < ra.size()) std::printf("A: %s\n", rtb::rayRecordJson(ra[d.ray], false).c_str());
  if (!d.same && d.ray < rb.size()) std::printf("B: %s\n", rtb::rayRecordJson(rb[d.ray], false).c_str());
  return d.same ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("rt-compare: error measures between two images (.pfm; .exr/.png with OpenImageIO)", "rt-compare");
  std::string a, b, heatmap, json;
  double threshold = 1.0 / 255.0, tolerance = 0;
  bool rays = false;
  std::vector<std::string> statsFiles;
  app.add_option("A", a, "First image")->required();
  app.add_option("B", b, "Second image (the reference)")->required();
  app.add_option("--threshold", threshold, "Pixels whose largest channel difference exceeds this are counted");
  app.add_option("--heatmap", heatmap, "Write a false-colour heatmap of the difference");
  app.add_option("--json", json, "Write the measures as JSON");
  app.add_option("--stats", statsFiles, "The two renders' --stats files: print the commands that trace the worst pixel")
      ->expected(2);
  app.add_flag("--rays", rays, "A and B are --trace-pixel JSON lines: name the first ray that differs (exit 3)");
  app.add_option("--tolerance", tolerance, "--rays: relative float tolerance, |a-b| <= T*max(1,|a|,|b|) (default 0: exact)")
      ->check(CLI::NonNegativeNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "rt-compare: error: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    if (rays) {
      if (app.count("--heatmap") || app.count("--json") || app.count("--stats") || app.count("--threshold"))
        throw rtb::Error("--rays compares ray trees: --heatmap, --json, --stats and --threshold are for images");
      return compareRays(a, b, tolerance);
    }
    if (app.count("--tolerance")) throw rtb::Error("--tolerance is for --rays; images use --threshold");
    // Outputs are checked before reading and written together at the end (rtb/files.h).
    if (app.count("--heatmap")) rtb::checkOutputPath(heatmap, "--heatmap " + heatmap);
    if (app.count("--json")) rtb::checkOutputPath(json, "--json " + json);
    const rtb::Image ia = rtb::readImage(a), ib = rtb::readImage(b);
    const rtb::ImageDiff d = rtb::compareImages(ia, ib, threshold);
    std::printf("%s vs %s: %ux%u, RMSE %.6g, PSNR %.2f dB, max abs %.6g at (%u, %u), mean abs %.6g, %llu pixels over %.4g (%.4f%%)\n",
                a.c_str(), b.c_str(), ia.width, ia.height, d.rmse, d.psnr, d.maxAbs, d.maxI, d.maxJ, d.meanAbs,
                (unsigned long long)d.pixelsOver, threshold, 100.0 * double(d.pixelsOver) / double(ia.pixelCount()));
    // Where to look next, as pbrt prints how to restart at a failing pixel.
    if (d.maxAbs > 0) {
      std::printf("worst pixel (%u, %u); trace it in both engines:\n", d.maxI, d.maxJ);
      if (statsFiles.size() == 2) {
        std::printf("  %s\n  %s\n", traceCommandFromStats(statsFiles[0], d.maxI, d.maxJ, "a.jsonl").c_str(),
                    traceCommandFromStats(statsFiles[1], d.maxI, d.maxJ, "b.jsonl").c_str());
      } else {
        std::printf("  (each render command with --trace-pixel %u,%u > a.jsonl / b.jsonl; --stats A.json B.json prints them)\n",
                    d.maxI, d.maxJ);
      }
      std::printf("  rt-compare --rays a.jsonl b.jsonl\n");
    }
    std::vector<rtb::StagedFile> outputs;
    if (!heatmap.empty()) outputs.emplace_back(heatmap, rtb::encodeImage(rtb::diffHeatmap(ia, ib), heatmap));
    if (!json.empty()) {
      nlohmann::ordered_json j = {{"a", a}, {"b", b}, {"width", ia.width}, {"height", ia.height}, {"rmse", d.rmse},
                                  {"psnr", d.psnr}, {"max_abs", d.maxAbs}, {"max_pixel", {d.maxI, d.maxJ}},
                                  {"mean_abs", d.meanAbs}, {"threshold", threshold}, {"pixels_over", d.pixelsOver}};
      outputs.emplace_back(json, j.dump(2) + "\n");
    }
    rtb::commitAll(outputs);
    return 0;
  } catch (const rtb::Error& e) {
    std::fprintf(stderr, "rt-compare: error: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "rt-compare: error: out of memory reading %s or %s\n", a.c_str(), b.c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rt-compare: error: %s\n", e.what());
    return 1;
  }
}
