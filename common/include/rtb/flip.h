// LDR-FLIP: the perceptual difference evaluator of Andersson, Nilsson, Akenine-Moeller, Oskarsson,
// Astroem and Fairchild, "FLIP: A Difference Evaluator for Alternating Images", HPG 2020,
// implemented from the paper. Per pixel, an error in [0, 1] (0: indistinguishable when flipping
// between the two images; 1: the largest colour difference, green vs blue).
//
// Our renders are linear radiance; LDR-FLIP compares displayed sRGB images in [0, 1]. Each image is
// clamped to [0, 1] (what an 8-bit display shows) and used as linear RGB, which is exactly what
// encoding it to sRGB and letting FLIP decode it would give.
#pragma once

#include <vector>

#include "rtb/image.h"
#include "rtb/shading.h"

namespace rtb {

struct FlipOptions {
  // Observer: 0.7 m from a 0.7 m wide 3840-pixel monitor, the paper's default (~67 pixels/degree).
  double pixelsPerDegree = 0.7 * 3840.0 / 0.7 * kPi / 180.0;
};

struct FlipResult {
  std::vector<float> errorMap;  // width*height values in [0, 1], row-major, top row first
  double mean = 0;
};

// Throws rtb::Error when the two images differ in size or are empty.
FlipResult computeFlip(const Image& reference, const Image& test, const FlipOptions& options = {});
double flipMean(const Image& reference, const Image& test, const FlipOptions& options = {});

}  // namespace rtb
