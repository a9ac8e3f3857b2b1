// rt-compare: the error measures between two images of the same size (RMSE, PSNR, max abs error
// and its pixel, mean abs error, pixels over a threshold), optionally a difference heatmap.
// usage: rt-compare A B [--threshold T] [--heatmap FILE] [--json FILE]
#include <cstdio>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtb/metrics.h"

int main(int argc, char** argv) {
  CLI::App app("rt-compare: error measures between two images (.pfm; .exr/.png with OpenImageIO)", "rt-compare");
  std::string a, b, heatmap, json;
  double threshold = 1.0 / 255.0;
  app.add_option("A", a, "First image")->required();
  app.add_option("B", b, "Second image (the reference)")->required();
  app.add_option("--threshold", threshold, "Pixels whose largest channel difference exceeds this are counted");
  app.add_option("--heatmap", heatmap, "Write a false-colour heatmap of the difference");
  app.add_option("--json", json, "Write the measures as JSON");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "rt-compare: error: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    // Outputs are checked before reading and written together at the end (rtb/files.h).
    if (app.count("--heatmap")) rtb::checkOutputPath(heatmap, "--heatmap " + heatmap);
    if (app.count("--json")) rtb::checkOutputPath(json, "--json " + json);
    const rtb::Image ia = rtb::readImage(a), ib = rtb::readImage(b);
    const rtb::ImageDiff d = rtb::compareImages(ia, ib, threshold);
    std::printf("%s vs %s: %ux%u, RMSE %.6g, PSNR %.2f dB, max abs %.6g at (%u, %u), mean abs %.6g, %llu pixels over %.4g (%.4f%%)\n",
                a.c_str(), b.c_str(), ia.width, ia.height, d.rmse, d.psnr, d.maxAbs, d.maxI, d.maxJ, d.meanAbs,
                (unsigned long long)d.pixelsOver, threshold, 100.0 * double(d.pixelsOver) / double(ia.pixelCount()));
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
