// Linear float RGB images and their files. PFM is written and read without any library; EXR and
// PNG go through OpenImageIO when the build has it (RTB_WITH_OIIO). Writes are atomic: the file
// appears complete under its name or not at all.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "rtb/files.h"

namespace rtb {

struct Image {
  std::uint32_t width = 0, height = 0;
  std::vector<float> rgb;  // row-major, top row first, 3 floats per pixel
  Image() = default;
  Image(std::uint32_t w, std::uint32_t h) : width(w), height(h), rgb(std::size_t(w) * h * 3, 0.0f) {}
  glm::vec3 at(std::uint32_t i, std::uint32_t j) const {
    const float* p = &rgb[(std::size_t(j) * width + i) * 3];
    return {p[0], p[1], p[2]};
  }
  void set(std::uint32_t i, std::uint32_t j, glm::vec3 c) {
    float* p = &rgb[(std::size_t(j) * width + i) * 3];
    p[0] = c.x, p[1] = c.y, p[2] = c.z;
  }
  std::size_t pixelCount() const { return std::size_t(width) * height; }
  // Counts of non-finite channel values (NaN or Inf): a correct render has none.
  std::size_t nonFiniteCount() const;
};

struct WriteOptions {
  bool srgb = false;  // 8-bit outputs: apply the sRGB transfer curve (for viewing) instead of none
};

// Format from the extension: .pfm always; .exr, .png, .jpg, .tif, .hdr with OpenImageIO; .ppm always
// (8-bit, like PNG: clamp(0,1)*255, no gamma unless srgb). Throws rtb::Error on failure, leaving no
// partial file behind.
void writeImage(const Image& image, const std::string& path, const WriteOptions& options = {});
Image readImage(const std::string& path);  // a regular file only (never a FIFO or device)
bool imageFormatSupported(const std::string& path);  // can this build write that extension?

// The bytes writeImage would write (format from the extension), for outputs staged with others.
std::string encodeImage(const Image& image, const std::string& path, const WriteOptions& options = {});
// Decodes an image file's bytes, format from the extension of `path` (which names it in errors):
// .pfm and .ppm/.pgm by our own readers, the rest through OpenImageIO from memory. Sizes come from
// the header and are checked (2^28 pixels, the raster the file holds, the memory available) before
// anything is allocated. Grey and grey+alpha images read as grey.
Image decodeImage(const std::string& bytes, const std::string& path);

}  // namespace rtb
