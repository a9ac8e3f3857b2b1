// libFuzzer target: the image readers (our PFM and PPM decoders; PNG and EXR through OpenImageIO
// when the build has it) must reject bad input with rtb::Error, never crash, read out of bounds or
// allocate what the header claims without checking. The first byte picks the format.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rtb/error.h"
#include "rtb/image.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* const kNames[] = {"fuzz.pfm", "fuzz.ppm", "fuzz.png", "fuzz.exr"};
  const int formats = rtb::imageFormatSupported("x.png") ? 4 : 2;
  const char* name = kNames[data[0] % formats];
  try {
    const rtb::Image img = rtb::decodeImage(std::string(reinterpret_cast<const char*>(data + 1), size - 1), name);
    if (img.rgb.size() != img.pixelCount() * 3) __builtin_trap();
  } catch (const rtb::Error&) {
  }
  return 0;
}
