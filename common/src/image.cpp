#include "rtb/image.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "rtb/error.h"
#include "rtb/files.h"

#ifdef RTB_WITH_OIIO
#include <dlfcn.h>

#include <mutex>

#include "oiio_plugin.h"
#endif

namespace rtb {
namespace {

std::string extensionOf(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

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
      throw Error(m_path + ": " + what + " '" + t + "' out of range [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
    return v;
  }
  double real(const char* what) {
    const std::string t = token(what);
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end != t.c_str() + t.size() || !std::isfinite(v) || v == 0)
      throw Error(m_path + ": bad " + what + " '" + t + "'");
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
    throw Error(path + ": decoding needs about " + std::to_string((bytes + (1 << 20) - 1) >> 20) +
                " MiB, more than the " + std::to_string(avail >> 20) + " MiB available");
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
                std::to_string(need) + " raster bytes, " + std::to_string(at > bytes.size() ? 0 : bytes.size() - at) +
                " present");
  checkDecodeMemory(std::uint64_t(w) * std::uint64_t(h) * 3 * sizeof(float), path);
  Image img(static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h));
  const bool swap = scale > 0;  // positive scale: big endian
  for (std::uint32_t j = 0; j < img.height; ++j) {
    for (std::uint32_t i = 0; i < img.width; ++i) {
      for (int c = 0; c < 3; ++c) {
        std::size_t src =
            at + ((std::size_t(img.height - 1 - j) * img.width + i) * channels + (channels == 3 ? c : 0)) * 4;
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
                std::to_string(need) + " raster bytes, " + std::to_string(at > bytes.size() ? 0 : bytes.size() - at) +
                " present");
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

#ifdef RTB_WITH_OIIO
// The plugin, loaded once on first use. Looked for beside the executable, in ../lib/rtbench, then
// where this build put it; RTB_OIIO_PLUGIN names another file (tests, relocated installs).
std::mutex g_pluginMutex;
const oiio_plugin::Api* g_plugin = nullptr;
std::string g_pluginFailure;

std::string executableFolder() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

const oiio_plugin::Api* loadPlugin(std::string& failure) {
#ifdef RTB_OIIO_LINKED
  (void)failure;
  return rtb_oiio_plugin_api();  // sanitizer builds: linked in (common/CMakeLists.txt says why)
#endif
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("RTB_OIIO_PLUGIN"); env && *env) {
    candidates.push_back(env);
  } else {
    const std::string dir = executableFolder();
    if (!dir.empty())
      candidates.insert(candidates.end(), {dir + "/librtb_oiio.so", dir + "/../lib/rtbench/librtb_oiio.so"});
#ifdef RTB_OIIO_PLUGIN_PATH
    candidates.push_back(RTB_OIIO_PLUGIN_PATH);
#endif
  }
  std::string tried;
  for (const std::string& c : candidates) {
    std::error_code ec;  // a symlink loop or an unreadable folder: named like a missing file, not thrown
    if (!std::filesystem::exists(c, ec)) {
      tried += (tried.empty() ? "" : ", ") + c + " (" + (ec ? ec.message() : std::string("missing")) + ")";
      continue;
    }
    void* handle = ::dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = ::dlerror();
      tried += (tried.empty() ? "" : ", ") + c + " (" + (why ? why : "dlopen failed") + ")";
      continue;
    }
    using Entry = const oiio_plugin::Api* (*)();
    const auto entry = reinterpret_cast<Entry>(::dlsym(handle, "rtb_oiio_plugin_api"));
    const oiio_plugin::Api* api = entry ? entry() : nullptr;
    if (api && api->abiVersion == oiio_plugin::kAbiVersion) return api;
    tried += (tried.empty() ? "" : ", ") + c + " (not a plugin of this build)";
    ::dlclose(handle);
  }
  failure = "EXR/PNG/TIFF/JPEG go through OpenImageIO, whose plugin librtb_oiio.so did not load: tried " + tried +
            "; set RTB_OIIO_PLUGIN to its path, or use .pfm or .ppm";
  return nullptr;
}

const oiio_plugin::Api& oiioPlugin(const std::string& path) {
  std::lock_guard lock(g_pluginMutex);
  if (!g_plugin && g_pluginFailure.empty()) g_plugin = loadPlugin(g_pluginFailure);
  if (!g_plugin) throw Error(path + ": " + g_pluginFailure);
  return *g_plugin;
}

// The host's limits on what a plugin decode may allocate, checked between header and pixels.
bool checkDecodeHeader(const oiio_plugin::DecodeHeader& h, const std::string& path, std::string& error) {
  try {
    checkImageSize((long long)std::min<std::uint64_t>(h.width, 1u << 30),
                   (long long)std::min<std::uint64_t>(h.height, 1u << 30), path);
    const std::uint64_t pixels = h.width * h.height;
    if (extensionOf(path) == ".png") {
      // Deflate expands at most about 1032:1: a header claiming more pixels than the file can hold
      // is refused before its buffers are allocated.
      const std::uint64_t raw = pixels * h.channels * h.bytesPerChannel;
      if (raw > h.fileBytes * 1032 + (std::uint64_t(1) << 16))
        throw Error(path + ": header claims " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                    ", more than a " + std::to_string(h.fileBytes) + "-byte PNG can hold");
    }
    checkDecodeMemory(pixels * (3 + std::min<std::uint64_t>(h.channels, 3)) * sizeof(float), path);
    return true;
  } catch (const Error& e) {
    // The plugin prefixes the path itself: strip ours.
    error = e.what();
    if (error.rfind(path + ": ", 0) == 0) error.erase(0, path.size() + 2);
    return false;
  }
}
#endif

Image decodeWith(const std::string& bytes, const std::string& path, std::vector<ImageAttribute>* attributes) {
  const std::string e = extensionOf(path);
  if (e == ".pfm") return decodePfm(bytes, path);
  if (e == ".ppm" || e == ".pgm") return decodePpm(bytes, path);
#ifdef RTB_WITH_OIIO
  oiio_plugin::DecodeResult r;
  std::string error;
  if (!oiioPlugin(path).decode(bytes, path, checkDecodeHeader, r, error)) throw Error(path + ": " + error);
  Image img(static_cast<std::uint32_t>(r.width), static_cast<std::uint32_t>(r.height));
  img.rgb = std::move(r.rgb);
  if (attributes) *attributes = std::move(r.attributes);
  return img;
#else
  (void)attributes;
  throw Error(path + ": reading '" + e + "' needs OpenImageIO (this build has RTB_WITH_OIIO=OFF); use .pfm or .ppm");
#endif
}

std::string readWhole(const std::string& path) {
  // Bounded by memory: a file is held whole while decoding.
  return readRegularFile(path, std::min<std::uint64_t>(availableMemoryBytes(), std::uint64_t(16) << 30));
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
  oiio_plugin::EncodeRequest request;
  request.path = path;
  request.width = int(img.width), request.height = int(img.height);
  request.isFloat = imageFormatIsFloat(path);
  request.attributes = &options.attributes;
  std::vector<std::uint8_t> bytes;
  if (request.isFloat) {
    request.pixels = img.rgb.data();
  } else {
    bytes.resize(img.rgb.size());
    for (std::size_t k = 0; k < bytes.size(); ++k)
      bytes[k] = std::uint8_t(toByteValue(img.rgb[k], options.srgb) * 255.0f + 0.5f);
    request.pixels = bytes.data();
  }
  std::string encoded, error;
  if (!oiioPlugin(path).encode(request, encoded, error)) throw Error(path + ": " + error);
  return encoded;
#else
  throw Error(path + ": format '" + e + "' needs OpenImageIO (this build has RTB_WITH_OIIO=OFF); use .pfm or .ppm");
#endif
}

void writeImage(const Image& img, const std::string& path, const WriteOptions& options) {
  writeFileAtomic(path, encodeImage(img, path, options));
}

Image decodeImage(const std::string& bytes, const std::string& path) { return decodeWith(bytes, path, nullptr); }

Image readImage(const std::string& path) { return decodeWith(readWhole(path), path, nullptr); }

std::vector<ImageAttribute> readImageAttributes(const std::string& path) {
  std::vector<ImageAttribute> attributes;
  if (imageFormatKeepsAttributes(path)) decodeWith(readWhole(path), path, &attributes);
  return attributes;
}

bool imageFormatKeepsAttributes(const std::string& path) {
  const std::string e = extensionOf(path);
  return imageFormatSupported(path) && (e == ".exr" || e == ".png" || e == ".tif" || e == ".tiff");
}

bool imageFormatIsFloat(const std::string& path) {
  const std::string e = extensionOf(path);
  return e == ".pfm" || e == ".exr" || e == ".hdr" || e == ".tif" || e == ".tiff";
}

std::string oiioPluginVersion() {
#ifdef RTB_WITH_OIIO
  try {
    return oiioPlugin("OpenImageIO").version();
  } catch (const Error&) {
    return "";
  }
#else
  return "";
#endif
}

bool oiioPluginLoaded() {
#ifdef RTB_WITH_OIIO
  std::lock_guard lock(g_pluginMutex);
  return g_plugin != nullptr;
#else
  return false;
#endif
}

}  // namespace rtb
