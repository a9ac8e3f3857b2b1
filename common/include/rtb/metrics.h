// Differences between two images of the same size: the error measures the harness records.
#pragma once

#include <cstdint>
#include <string>

#include "rtb/image.h"

namespace rtb {

struct ImageDiff {
  double rmse = 0;                   // over all channels
  double psnr = 0;                   // 10 log10(peak^2 / mse), peak 1; +inf when identical
  double maxAbs = 0;                 // largest channel difference ...
  std::uint32_t maxI = 0, maxJ = 0;  // ... and its pixel
  double meanAbs = 0;                // mean absolute channel difference
  std::uint64_t pixelsOver = 0;      // pixels whose largest channel difference exceeds the threshold
  double threshold = 0;
};

// One channel's absolute difference: 0 where the two values are the same (equal infinities and two
// NaNs included: an image compared with itself differs nowhere), infinity where either is
// non-finite otherwise.
double channelDifference(float a, float b);

// Throws rtb::Error when the sizes differ. Non-finite values count as the largest error.
ImageDiff compareImages(const Image& a, const Image& b, double threshold = 1.0 / 255.0);

// Per-pixel absolute difference (RGB) and a false-colour heatmap of the largest channel
// difference, scaled so `maxValue` maps to the top of the colour ramp (0: the image's own max).
Image absDifference(const Image& a, const Image& b);
Image diffHeatmap(const Image& a, const Image& b, double maxValue = 0);
// The heatmap's colour for t in [0, 1] (black, blue, cyan, yellow, red).
glm::vec3 heatmapColour(double t);
// The heatmap with a legend: a colour bar below it running from 0 (left) to maxValue (right),
// with white ticks at quarters, so that the scale is part of the picture.
Image withColourBar(const Image& heatmap);

// PSNR with another peak: 10 log10(peak^2 / mse). OpenImageIO's idiff takes the largest channel
// value of either image, at least 1 (measured against idiff 2.4); rtb's default is 1.
double psnrWithPeak(const ImageDiff& d, double peak);
double largestChannelValue(const Image& image);  // finite values only; 0 for an empty image

}  // namespace rtb
