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

#ifdef RTB_WITH_OIIO
#include <OpenImageIO/imageio.h>
#endif

namespace rtb {
namespace {

std::string extensionOf(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

std::string tempNameFor(const std::string& path) {
  std::random_device rd;
  std::filesystem::path p(path);
  return (p.parent_path() / ("." + p.filename().string() + ".tmp" + std::to_string(rd()))).string();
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

Image decodePfm(const std::string& bytes, const std::string& path) {
  std::istringstream in(bytes);
  std::string magic;
  long long w = 0, h = 0;
  double scale = 0;
  in >> magic >> w >> h >> scale;
  if (!in || (magic != "PF" && magic != "Pf")) throw Error(path + ": not a PFM file");
  if (w <= 0 || h <= 0 || w > 65536 || h > 65536) throw Error(path + ": PFM size out of range");
  in.get();
  const int channels = magic == "PF" ? 3 : 1;
  const std::size_t need = std::size_t(w) * std::size_t(h) * channels * sizeof(float);
  const std::size_t at = std::size_t(in.tellg());
  if (bytes.size() < at + need) throw Error(path + ": PFM file truncated");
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

}  // namespace

std::size_t Image::nonFiniteCount() const {
  return std::size_t(std::count_if(rgb.begin(), rgb.end(), [](float v) { return !std::isfinite(v); }));
}

void writeFileAtomic(const std::string& path, const std::string& bytes) {
  const std::string tmp = tempNameFor(path);
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0) throw Error(path + ": cannot create file: " + std::strerror(errno));
  std::size_t done = 0;
  while (done < bytes.size()) {
    ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw Error(path + ": write failed: " + std::strerror(e));
    }
    done += std::size_t(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    int e = errno;
    ::unlink(tmp.c_str());
    throw Error(path + ": write failed: " + std::strerror(e));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    int e = errno;
    ::unlink(tmp.c_str());
    throw Error(path + ": cannot rename into place: " + std::strerror(e));
  }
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

void writeImage(const Image& img, const std::string& path, const WriteOptions& options) {
  if (img.width == 0 || img.height == 0) throw Error(path + ": cannot write an empty image");
  const std::string e = extensionOf(path);
  if (e == ".pfm") return writeFileAtomic(path, encodePfm(img));
  if (e == ".ppm") return writeFileAtomic(path, encodePpm(img, options.srgb));
#ifdef RTB_WITH_OIIO
  if (!imageFormatSupported(path)) throw Error(path + ": unsupported image format '" + e + "'");
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir)) throw Error(path + ": folder '" + dir.string() + "' does not exist");
  const std::string tmp = tempNameFor(path) + e;  // keep the extension: OIIO picks the format by it
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw Error(path + ": no writer for '" + e + "'");
  const bool isFloat = e == ".exr" || e == ".hdr" || e == ".tif" || e == ".tiff";
  OIIO::ImageSpec spec(int(img.width), int(img.height), 3, isFloat ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
  bool ok = out->open(tmp, spec);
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
    std::filesystem::remove(tmp);
    throw Error(path + ": write failed: " + err.substr(0, err.find('\n')));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp);
    throw Error(path + ": cannot rename into place: " + ec.message());
  }
#else
  throw Error(path + ": format '" + e + "' needs OpenImageIO (this build has RTB_WITH_OIIO=OFF); use .pfm or .ppm");
#endif
}

Image readImage(const std::string& path) {
  const std::string e = extensionOf(path);
  if (e == ".pfm") {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw Error(path + ": cannot open file");
    std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    return decodePfm(bytes, path);
  }
#ifdef RTB_WITH_OIIO
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw Error(path + ": cannot read image: " + OIIO::geterror().substr(0, 200));
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.width > 65536 || spec.height > 65536)
    throw Error(path + ": image size out of range");
  Image img(static_cast<std::uint32_t>(spec.width), static_cast<std::uint32_t>(spec.height));
  std::vector<float> all(std::size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, all.data()))
    throw Error(path + ": read failed: " + in->geterror().substr(0, 200));
  for (std::size_t p = 0; p < img.pixelCount(); ++p)
    for (int c = 0; c < 3; ++c) img.rgb[p * 3 + c] = all[p * spec.nchannels + std::min(c, spec.nchannels - 1)];
  return img;
#else
  throw Error(path + ": reading '" + e + "' needs OpenImageIO (this build has RTB_WITH_OIIO=OFF); use .pfm");
#endif
}

}  // namespace rtb
