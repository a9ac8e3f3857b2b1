#include "rtb/image.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "rtb/error.h"
#include "rtb/files.h"

#ifdef RTB_WITH_OIIO
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#endif

namespace rtb {
namespace {

std::string extensionOf(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

#ifdef RTB_WITH_OIIO
// For writers that cannot encode to memory: a private file in the temp folder, never the target's.
std::string tempNameForEncoding(const std::string& ext) {
  std::random_device rd;
  return (std::filesystem::temp_directory_path() / ("rtb-encode-" + std::to_string(::getpid()) + "-" +
                                                    std::to_string(rd()) + ext)).string();
}
#endif

float toByteValue(float v, bool srgb) {
  if (!(v > 0)) return 0;  // also maps NaN to 0
  v = std::min(v, 1.0f);
  if (srgb) v = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1 / 2.4f) - 0.055f;
  return v;
}

std::string encodePfm(const Image& img) {
  std::ostringstream o;
  o << "PF\n" << img.width << " " << img.height << "\n-1\n";  // negative scale: little endian
  std::string s = o.str();
  const std::size_t row = std::size_t(img.width) * 3;
  for (std::uint32_t j = img.height; j-- > 0;)  // PFM stores the bottom row first
    s.append(reinterpret_cast<const char*>(&img.rgb[j * row]), row * sizeof(float));
  return s;
}

std::string encodePpm(const Image& img, bool srgb) {
  std::ostringstream o;
  o << "P6\n" << img.width << " " << img.height << "\n255\n";
  std::string s = o.str();
  for (float v : img.rgb) s.push_back(char(std::uint8_t(toByteValue(v, srgb) * 255.0f + 0.5f)));
  return s;
}

// A PNM/PFM header: whitespace-separated tokens (with '#' comments for PNM), then exactly one
// whitespace byte before the raster. Bounds-checked by hand: a header that runs to the end of the
// file must not leave an offset past it.
class HeaderReader {
 public:
  HeaderReader(const std::string& bytes, const std::string& path, bool comments)
      : m_b(bytes), m_path(path), m_comments(comments) {}
  std::string token(const char* what) {
    while (m_at < m_b.size()) {
      const unsigned char c = static_cast<unsigned char>(m_b[m_at]);
      if (std::isspace(c)) {
        ++m_at;
      } else if (m_comments && c == '#') {
        while (m_at < m_b.size() && m_b[m_at] != '\n') ++m_at;
      } else {
        break;
      }
    }
    const std::size_t begin = m_at;
    while (m_at < m_b.size() && !std::isspace(static_cast<unsigned char>(m_b[m_at])) && m_at - begin < 64) ++m_at;
    if (m_at == begin) throw Error(m_path + ": header ends before its " + what);
    return m_b.substr(begin, m_at - begin);
  }
  long long integer(const char* what, long long lo, long long hi) {
    const std::string t = token(what);
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(t.c_str(), &end, 10);
    if (end != t.c_str() + t.size() || errno == ERANGE || v < lo || v > hi)
      throw Error(m_path + ": " + what + " '" + t + "' out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return v;
  }
  double real(const char* what) {
    const std::string t = token(what);
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end != t.c_str() + t.size() || !std::isfinite(v) || v == 0) throw Error(m_path + ": bad " + what + " '" + t + "'");
    return v;
  }
  // Offset of the raster: one whitespace byte after the last header token.
  std::size_t rasterStart() {
    if (m_at >= m_b.size() || !std::isspace(static_cast<unsigned char>(m_b[m_at])))
      throw Error(m_path + ": file truncated after its header");
    return m_at + 1;
  }

 private:
  const std::string& m_b;
  const std::string& m_path;
  bool m_comments;
  std::size_t m_at = 0;
};

// Pixel limit of every reader, the same as a render's (rtb/cli.h): 2^28 pixels.
void checkImageSize(long long w, long long h, const std::string& path) {
  if (w <= 0 || h <= 0 || w > 65536 || h > 65536 || std::uint64_t(w) * std::uint64_t(h) > (std::uint64_t(1) << 28))
    throw Error(path + ": image size " + std::to_string(w) + "x" + std::to_string(h) +
                " out of range (at most 65536 on a side and 2^28 pixels)");
}

// Refuses a decode whose buffers would not fit in memory, before allocating them.
void checkDecodeMemory(std::uint64_t bytes, const std::string& path) {
  const std::uint64_t avail = availableMemoryBytes();
  if (bytes > avail)
    throw Error(path + ": decoding needs about " + std::to_string((bytes + (1 << 20) - 1) >> 20) + " MiB, more than the " +
                std::to_string(avail >> 20) + " MiB available");
}

Image decodePfm(const std::string& bytes, const std::string& path) {
  HeaderReader in(bytes, path, false);
  const std::string magic = in.token("magic");
  if (magic != "PF" && magic != "Pf") throw Error(path + ": not a PFM file");
  const long long w = in.integer("width", 1, 65536), h = in.integer("height", 1, 65536);
  checkImageSize(w, h, path);
  const double scale = in.real("scale");
  const std::size_t at = in.rasterStart();
  const int channels = magic == "PF" ? 3 : 1;
  const std::uint64_t need = std::uint64_t(w) * std::uint64_t(h) * channels * sizeof(float);
  if (at > bytes.size() || bytes.size() - at < need)
    throw Error(path + ": PFM file truncated: " + std::to_string(w) + "x" + std::to_string(h) + " needs " +
                std::to_string(need) + " raster bytes, " + std::to_string(at > bytes.size() ? 0 : bytes.size() - at) + " present");
  checkDecodeMemory(std::uint64_t(w) * std::uint64_t(h) * 3 * sizeof(float), path);
  Image img(static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h));
  const bool swap = scale > 0;  // positive scale: big endian
  for (std::uint32_t j = 0; j < img.height; ++j) {
    for (std::uint32_t i = 0; i < img.width; ++i) {
      for (int c = 0; c < 3; ++c) {
        std::size_t src = at + ((std::size_t(img.height - 1 - j) * img.width + i) * channels + (channels == 3 ? c : 0)) * 4;
        unsigned char b[4];
        std::memcpy(b, &bytes[src], 4);
        if (swap) std::swap(b[0], b[3]), std::swap(b[1], b[2]);
        float v;
        std::memcpy(&v, b, 4);
        img.rgb[(std::size_t(j) * img.width + i) * 3 + c] = v;
      }
    }
  }
  return img;
}

// Binary PNM: P6 (RGB) or P5 (grey), 8 or 16 bits (maxval up to 65535, big endian), linear v/maxval.
Image decodePpm(const std::string& bytes, const std::string& path) {
  HeaderReader in(bytes, path, true);
  const std::string magic = in.token("magic");
  if (magic != "P6" && magic != "P5") throw Error(path + ": not a binary PPM/PGM file (P6 or P5)");
  const long long w = in.integer("width", 1, 65536), h = in.integer("height", 1, 65536);
  checkImageSize(w, h, path);
  const long long maxval = in.integer("maxval", 1, 65535);
  const std::size_t at = in.rasterStart();
  const int channels = magic == "P6" ? 3 : 1, bytesPer = maxval > 255 ? 2 : 1;
  const std::uint64_t need = std::uint64_t(w) * std::uint64_t(h) * channels * bytesPer;
  if (at > bytes.size() || bytes.size() - at < need)
    throw Error(path + ": PPM file truncated: " + std::to_string(w) + "x" + std::to_string(h) + " needs " +
                std::to_string(need) + " raster bytes, " + std::to_string(at > bytes.size() ? 0 : bytes.size() - at) + " present");
  checkDecodeMemory(std::uint64_t(w) * std::uint64_t(h) * 3 * sizeof(float), path);
  Image img(static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h));
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + at);
  for (std::size_t k = 0; k < img.pixelCount(); ++k) {
    for (int c = 0; c < 3; ++c) {
      const std::size_t s = (k * channels + (channels == 3 ? c : 0)) * bytesPer;
      const unsigned v = bytesPer == 2 ? (unsigned(p[s]) << 8 | p[s + 1]) : p[s];
      img.rgb[k * 3 + c] = std::min(float(v), float(maxval)) / float(maxval);
    }
  }
  return img;
}

}  // namespace

std::size_t Image::nonFiniteCount() const {
  return std::size_t(std::count_if(rgb.begin(), rgb.end(), [](float v) { return !std::isfinite(v); }));
}

bool imageFormatSupported(const std::string& path) {
  const std::string e = extensionOf(path);
  if (e == ".pfm" || e == ".ppm") return true;
#ifdef RTB_WITH_OIIO
  return e == ".exr" || e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".tif" || e == ".tiff" || e == ".hdr";
#else
  return false;
#endif
}

std::string encodeImage(const Image& img, const std::string& path, const WriteOptions& options) {
  if (img.width == 0 || img.height == 0) throw Error(path + ": cannot write an empty image");
  const std::string e = extensionOf(path);
  if (e == ".pfm") return encodePfm(img);
  if (e == ".ppm") return encodePpm(img, options.srgb);
#ifdef RTB_WITH_OIIO
  if (!imageFormatSupported(path)) throw Error(path + ": unsupported image format '" + e + "'");
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw Error(path + ": no writer for '" + e + "'");
  // Encoded in memory where the writer can (so staging and special targets work like PFM's);
  // otherwise through a private temporary file read back.
  std::vector<unsigned char> buffer;
  OIIO::Filesystem::IOVecOutput vec(buffer);
  const bool inMemory = out->supports("ioproxy") && out->set_ioproxy(&vec);
  const std::string target = inMemory ? path : tempNameForEncoding(e);
  const bool isFloat = e == ".exr" || e == ".hdr" || e == ".tif" || e == ".tiff";
  OIIO::ImageSpec spec(int(img.width), int(img.height), 3, isFloat ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
  bool ok = out->open(target, spec);
  if (ok && isFloat) {
    ok = out->write_image(OIIO::TypeDesc::FLOAT, img.rgb.data());
  } else if (ok) {
    std::vector<std::uint8_t> bytes(img.rgb.size());
    for (std::size_t k = 0; k < bytes.size(); ++k) bytes[k] = std::uint8_t(toByteValue(img.rgb[k], options.srgb) * 255.0f + 0.5f);
    ok = out->write_image(OIIO::TypeDesc::UINT8, bytes.data());
  }
  ok = out->close() && ok;
  if (!ok) {
    std::string err = out->geterror();
    if (!inMemory) std::filesystem::remove(target);
    throw Error(path + ": write failed: " + err.substr(0, err.find('\n')));
  }
  if (inMemory) return std::string(buffer.begin(), buffer.end());
  std::string bytes;
  try {
    bytes = readRegularFile(target, std::uint64_t(1) << 40);
  } catch (...) {
    std::filesystem::remove(target);
    throw;
  }
  std::filesystem::remove(target);
  return bytes;
#else
  throw Error(path + ": format '" + e + "' needs OpenImageIO (this build has RTB_WITH_OIIO=OFF); use .pfm or .ppm");
#endif
}

void writeImage(const Image& img, const std::string& path, const WriteOptions& options) {
  writeFileAtomic(path, encodeImage(img, path, options));
}

Image decodeImage(const std::string& bytes, const std::string& path) {
  const std::string e = extensionOf(path);
  if (e == ".pfm") return decodePfm(bytes, path);
  if (e == ".ppm" || e == ".pgm") return decodePpm(bytes, path);
#ifdef RTB_WITH_OIIO
  auto in = OIIO::ImageInput::create(path);
  if (!in) throw Error(path + ": cannot read image: no reader for '" + e + "'");
  OIIO::Filesystem::IOMemReader mem(bytes.data(), bytes.size());
  if (!in->supports("ioproxy") || !in->set_ioproxy(&mem))
    throw Error(path + ": cannot read '" + e + "' images from memory in this build");
  OIIO::ImageSpec spec, config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // the stored colour, not colour x alpha
  if (!in->open(path, spec, config)) {
    std::string err = in->geterror();
    for (char& c : err)
      if (c == '\n') c = ' ';
    throw Error(path + ": cannot read image: " + err.substr(0, 200));
  }
  checkImageSize(spec.width, spec.height, path);
  if (spec.nchannels < 1) throw Error(path + ": image has no channels");
  // Grey (1 channel) and grey+alpha (2) are grey; otherwise the first three channels are RGB.
  const int channels = spec.nchannels >= 3 ? 3 : 1;
  const std::uint64_t pixels = std::uint64_t(spec.width) * std::uint64_t(spec.height);
  if (e == ".png") {
    // Deflate expands at most about 1032:1: a header claiming more pixels than the file can hold
    // is refused before its buffers are allocated.
    const std::uint64_t raw = pixels * std::uint64_t(spec.nchannels) * std::uint64_t(spec.format.size());
    if (raw > std::uint64_t(bytes.size()) * 1032 + (std::uint64_t(1) << 16))
      throw Error(path + ": header claims " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                  ", more than a " + std::to_string(bytes.size()) + "-byte PNG can hold");
  }
  checkDecodeMemory(pixels * (3 + std::uint64_t(channels)) * sizeof(float), path);
  std::vector<float> all(pixels * std::uint64_t(channels));
  if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, all.data())) {
    std::string err = in->geterror();
    for (char& c : err)
      if (c == '\n') c = ' ';
    throw Error(path + ": read failed: " + err.substr(0, 200));
  }
  Image img(static_cast<std::uint32_t>(spec.width), static_cast<std::uint32_t>(spec.height));
  for (std::size_t p = 0; p < img.pixelCount(); ++p)
    for (int c = 0; c < 3; ++c) img.rgb[p * 3 + c] = all[p * std::size_t(channels) + (channels == 3 ? std::size_t(c) : 0)];
  return img;
#else
  throw Error(path + ": reading '" + e + "' needs OpenImageIO (this build has RTB_WITH_OIIO=OFF); use .pfm or .ppm");
#endif
}

Image readImage(const std::string& path) {
  // Bounded by memory: a file is held whole while decoding.
  return decodeImage(readRegularFile(path, std::min<std::uint64_t>(availableMemoryBytes(), std::uint64_t(16) << 30)), path);
}

}  // namespace rtb
