#include "rtb/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rtb/error.h"

namespace rtb {

double channelDifference(float a, float b) {
  if (a == b || (std::isnan(a) && std::isnan(b))) return 0;
  const double e = std::abs(double(a) - double(b));
  return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
}

ImageDiff compareImages(const Image& a, const Image& b, double threshold) {
  if (a.width != b.width || a.height != b.height)
    throw Error("cannot compare images of different sizes (" + std::to_string(a.width) + "x" +
                std::to_string(a.height) + " vs " + std::to_string(b.width) + "x" + std::to_string(b.height) + ")");
  ImageDiff d;
  d.threshold = threshold;
  double sq = 0, abs = 0;
  for (std::uint32_t j = 0; j < a.height; ++j) {
    for (std::uint32_t i = 0; i < a.width; ++i) {
      double pixMax = 0;
      for (int c = 0; c < 3; ++c) {
        const std::size_t k = (std::size_t(j) * a.width + i) * 3 + c;
        const double e = channelDifference(a.rgb[k], b.rgb[k]);
        sq += e * e, abs += e;
        pixMax = std::max(pixMax, e);
      }
      if (pixMax > d.maxAbs || (i == 0 && j == 0)) d.maxAbs = std::max(d.maxAbs, pixMax), d.maxI = i, d.maxJ = j;
      if (pixMax > threshold) ++d.pixelsOver;
    }
  }
  const double n = double(a.rgb.size());
  const double mse = n > 0 ? sq / n : 0;
  d.rmse = std::sqrt(mse);
  d.meanAbs = n > 0 ? abs / n : 0;
  d.psnr = mse > 0 ? 10.0 * std::log10(1.0 / mse) : std::numeric_limits<double>::infinity();
  return d;
}

Image absDifference(const Image& a, const Image& b) {
  compareImages(a, b);  // size check
  Image d(a.width, a.height);
  for (std::size_t k = 0; k < d.rgb.size(); ++k) d.rgb[k] = std::abs(a.rgb[k] - b.rgb[k]);
  return d;
}

Image diffHeatmap(const Image& a, const Image& b, double maxValue) {
  Image d = absDifference(a, b);
  if (maxValue <= 0) {
    for (float v : d.rgb)
      if (std::isfinite(v)) maxValue = std::max(maxValue, double(v));
    if (maxValue <= 0) maxValue = 1;
  }
  Image h(a.width, a.height);
  for (std::size_t p = 0; p < d.pixelCount(); ++p) {
    float e = std::max({d.rgb[3 * p], d.rgb[3 * p + 1], d.rgb[3 * p + 2]});
    glm::vec3 c = heatmapColour(std::isfinite(e) ? std::min(1.0, e / maxValue) : 1.0);
    if (!std::isfinite(e)) c = glm::vec3(1, 0, 1);  // NaN/Inf: magenta
    h.rgb[3 * p] = c.x, h.rgb[3 * p + 1] = c.y, h.rgb[3 * p + 2] = c.z;
  }
  return h;
}

glm::vec3 heatmapColour(double td) {
  const float t = float(std::clamp(td, 0.0, 1.0));
  if (t < 0.25f) return glm::mix(glm::vec3(0), glm::vec3(0, 0, 1), t / 0.25f);
  if (t < 0.5f) return glm::mix(glm::vec3(0, 0, 1), glm::vec3(0, 1, 1), (t - 0.25f) / 0.25f);
  if (t < 0.75f) return glm::mix(glm::vec3(0, 1, 1), glm::vec3(1, 1, 0), (t - 0.5f) / 0.25f);
  return glm::mix(glm::vec3(1, 1, 0), glm::vec3(1, 0, 0), (t - 0.75f) / 0.25f);
}

Image withColourBar(const Image& h) {
  // A gap row, the bar, and a row of ticks: at least 4 bar rows, about 1/16 of the height.
  const std::uint32_t bar = std::max<std::uint32_t>(4, h.height / 16), gap = 1,
                      tick = std::max<std::uint32_t>(2, bar / 2);
  Image out(h.width, h.height + gap + bar + tick);
  std::copy(h.rgb.begin(), h.rgb.end(), out.rgb.begin());
  for (std::uint32_t i = 0; i < h.width; ++i) {
    const double t = h.width > 1 ? double(i) / double(h.width - 1) : 0.0;
    for (std::uint32_t j = 0; j < bar; ++j) out.set(i, h.height + gap + j, heatmapColour(t));
  }
  for (int q = 0; q <= 4; ++q) {
    const std::uint32_t i = std::min(h.width - 1, std::uint32_t(std::llround(q / 4.0 * double(h.width - 1))));
    for (std::uint32_t j = 0; j < tick; ++j) out.set(i, h.height + gap + bar + j, glm::vec3(1));
  }
  return out;
}

double psnrWithPeak(const ImageDiff& d, double peak) {
  const double mse = d.rmse * d.rmse;
  return mse > 0 ? 10.0 * std::log10(peak * peak / mse) : std::numeric_limits<double>::infinity();
}

double largestChannelValue(const Image& image) {
  double m = 0;
  for (float v : image.rgb)
    if (std::isfinite(v)) m = std::max(m, double(v));
  return m;
}

}  // namespace rtb
