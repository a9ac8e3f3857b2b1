// The interface between rtb_common and its OpenImageIO plugin (librtb_oiio.so), a module loaded
// with dlopen only when an EXR/PNG/... is read or written: linking OpenImageIO into every binary
// cost each start ~0.3 s in the dynamic linker (263 libraries), even for PFM-only runs.
// Both sides are built from this tree by the same compiler, so C++ types cross the boundary;
// errors come back as text (never as exceptions, whose type identity a module need not share).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rtb/image.h"

namespace rtb::oiio_plugin {

constexpr int kAbiVersion = 1;  // bumped whenever Api or the structs below change

struct EncodeRequest {
  std::string path;  // names the format (extension) and the file in errors
  int width = 0, height = 0;
  bool isFloat = false;  // pixels: float RGB when true, else 8-bit RGB (already converted)
  const void* pixels = nullptr;
  const std::vector<ImageAttribute>* attributes = nullptr;
};

// What the header says, for the host's size and memory checks before pixels are allocated.
struct DecodeHeader {
  std::uint64_t width = 0, height = 0, channels = 0, bytesPerChannel = 0, fileBytes = 0;
};
using DecodeCheck = bool (*)(const DecodeHeader& header, const std::string& path, std::string& error);

struct DecodeResult {
  int width = 0, height = 0;
  std::vector<float> rgb;
  std::vector<ImageAttribute> attributes;
};

struct Api {
  int abiVersion;
  std::string (*version)();  // OpenImageIO's version string
  bool (*encode)(const EncodeRequest& request, std::string& bytes, std::string& error);
  bool (*decode)(const std::string& bytes, const std::string& path, DecodeCheck check, DecodeResult& out,
                 std::string& error);
};

}  // namespace rtb::oiio_plugin

// The one symbol the module exports.
extern "C" const rtb::oiio_plugin::Api* rtb_oiio_plugin_api();
