// Linear float RGB images and their files. PFM is written and read without any library; EXR and
// PNG go through OpenImageIO when the build has it (RTB_WITH_OIIO), loaded on first use from the
// module librtb_oiio.so (so PFM/PPM-only runs never load it). Writes are atomic: the file appears
// complete under its name or not at all.
#pragma once

#include <charconv>
#include <cstdint>
#include <string>
#include <variant>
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

// One metadata entry of an image file (its provenance): EXR header attributes with their type,
// PNG text chunks as text. PFM and PPM have no place for them and drop them.
struct ImageAttribute {
  std::string name;  // e.g. "rtb:engine"; OpenImageIO's standard names ("Software") keep their meaning
  std::variant<std::string, std::int64_t, double> value;
  // The value as text (numbers in their shortest round-trip form). Inline: the plugin uses it too.
  std::string text() const {
    if (const auto* s = std::get_if<std::string>(&value)) return *s;
    char buf[32];
    const auto r = std::holds_alternative<std::int64_t>(value)
                       ? std::to_chars(buf, buf + sizeof buf, std::get<std::int64_t>(value))
                       : std::to_chars(buf, buf + sizeof buf, std::get<double>(value));
    return std::string(buf, r.ptr);
  }
};

struct WriteOptions {
  bool srgb = false;  // 8-bit outputs: apply the sRGB transfer curve (for viewing) instead of none
  std::vector<ImageAttribute> attributes;
};

// Format from the extension: .pfm always; .exr, .png, .jpg, .tif, .hdr with OpenImageIO; .ppm always
// (8-bit, like PNG: clamp(0,1)*255, no gamma unless srgb). Throws rtb::Error on failure, leaving no
// partial file behind.
void writeImage(const Image& image, const std::string& path, const WriteOptions& options = {});
Image readImage(const std::string& path);                  // a regular file only (never a FIFO or device)
bool imageFormatSupported(const std::string& path);        // can this build write that extension?
bool imageFormatKeepsAttributes(const std::string& path);  // .exr, .png, .tif: metadata survives
bool imageFormatIsFloat(const std::string& path);          // .pfm, .exr, .hdr, .tif: --srgb does not apply
// The metadata of an image file (empty for PFM/PPM). Throws rtb::Error when it cannot be read.
std::vector<ImageAttribute> readImageAttributes(const std::string& path);
// The OpenImageIO plugin's version ("" when it cannot be loaded or the build has none); loads it.
std::string oiioPluginVersion();
// Whether this process has loaded OpenImageIO (for tests of lazy loading).
bool oiioPluginLoaded();

// The bytes writeImage would write (format from the extension), for outputs staged with others.
std::string encodeImage(const Image& image, const std::string& path, const WriteOptions& options = {});
// Decodes an image file's bytes, format from the extension of `path` (which names it in errors):
// .pfm and .ppm/.pgm by our own readers, the rest through OpenImageIO from memory. Sizes come from
// the header and are checked (2^28 pixels, the raster the file holds, the memory available) before
// anything is allocated. Grey and grey+alpha images read as grey.
Image decodeImage(const std::string& bytes, const std::string& path);

}  // namespace rtb
