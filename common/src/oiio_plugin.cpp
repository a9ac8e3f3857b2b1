// librtb_oiio.so: OpenImageIO's readers and writers behind the small interface of oiio_plugin.h,
// loaded by rtb_common on first use (image.cpp). The only code that includes OpenImageIO.
#include "oiio_plugin.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

namespace rtb::oiio_plugin {
namespace {

std::string oneLine(std::string s) {
  for (char& c : s)
    if (c == '\n') c = ' ';
  return s.substr(0, 200);
}

// For writers that cannot encode to memory: a private file in the temp folder, never the target's.
std::string tempNameForEncoding(const std::string& ext) {
  std::random_device rd;
  return (std::filesystem::temp_directory_path() /
          ("rtb-encode-" + std::to_string(::getpid()) + "-" + std::to_string(rd()) + ext))
      .string();
}

// EXR and TIFF keep typed attributes; PNG text chunks hold text only, so numbers go as text there.
void putAttributes(OIIO::ImageSpec& spec, const std::vector<ImageAttribute>& attributes, bool typed) {
  for (const ImageAttribute& a : attributes) {
    if (!typed || std::holds_alternative<std::string>(a.value)) {
      spec.attribute(a.name, a.text());
    } else if (const auto* i = std::get_if<std::int64_t>(&a.value)) {
      if (*i >= std::numeric_limits<int>::min() && *i <= std::numeric_limits<int>::max())
        spec.attribute(a.name, int(*i));
      else
        spec.attribute(a.name, a.text());  // EXR has no 64-bit integer attribute
    } else {
      spec.attribute(a.name, OIIO::TypeDesc::DOUBLE, &std::get<double>(a.value));
    }
  }
}

std::vector<ImageAttribute> getAttributes(const OIIO::ImageSpec& spec) {
  std::vector<ImageAttribute> out;
  for (const OIIO::ParamValue& p : spec.extra_attribs) {
    ImageAttribute a{p.name().string(), std::string()};
    const OIIO::TypeDesc t = p.type();
    if (t == OIIO::TypeDesc::STRING)
      a.value = std::string(p.get_string());
    else if (t == OIIO::TypeDesc::INT || t == OIIO::TypeDesc::UINT)
      a.value = std::int64_t(p.get_int());
    else if (t == OIIO::TypeDesc::DOUBLE)
      a.value = *static_cast<const double*>(p.data());
    else if (t == OIIO::TypeDesc::FLOAT)
      a.value = double(p.get_float());
    else
      a.value = std::string(p.get_string());
    out.push_back(std::move(a));
  }
  return out;
}

std::string version() { return OIIO_VERSION_STRING; }

bool encode(const EncodeRequest& r, std::string& bytes, std::string& error) {
  const std::string ext = std::filesystem::path(r.path).extension().string();
  auto out = OIIO::ImageOutput::create(r.path);
  if (!out) return error = "no writer for '" + ext + "'", false;
  // Encoded in memory where the writer can (so staging and special targets work like PFM's);
  // otherwise through a private temporary file read back.
  std::vector<unsigned char> buffer;
  OIIO::Filesystem::IOVecOutput vec(buffer);
  const bool inMemory = out->supports("ioproxy") && out->set_ioproxy(&vec);
  const std::string target = inMemory ? r.path : tempNameForEncoding(ext);
  const OIIO::TypeDesc type = r.isFloat ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8;
  OIIO::ImageSpec spec(r.width, r.height, 3, type);
  if (r.attributes) putAttributes(spec, *r.attributes, std::string(out->format_name()) != "png");
  bool ok = out->open(target, spec) && out->write_image(type, r.pixels);
  ok = out->close() && ok;
  if (!ok) {
    error = "write failed: " + oneLine(out->geterror());
    if (!inMemory) std::filesystem::remove(target);
    return false;
  }
  if (inMemory) {
    bytes.assign(buffer.begin(), buffer.end());
    return true;
  }
  std::ifstream in(target, std::ios::binary);
  std::ostringstream all;
  all << in.rdbuf();
  std::filesystem::remove(target);
  if (!in) return error = "cannot read back the encoded temporary file", false;
  bytes = all.str();
  return true;
}

bool decode(const std::string& bytes, const std::string& path, DecodeCheck check, DecodeResult& result,
            std::string& error) {
  const std::string ext = std::filesystem::path(path).extension().string();
  auto in = OIIO::ImageInput::create(path);
  if (!in) return error = "cannot read image: no reader for '" + ext + "'", false;
  OIIO::Filesystem::IOMemReader mem(bytes.data(), bytes.size());
  if (!in->supports("ioproxy") || !in->set_ioproxy(&mem))
    return error = "cannot read '" + ext + "' images from memory in this build", false;
  OIIO::ImageSpec spec, config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // the stored colour, not colour x alpha
  if (!in->open(path, spec, config)) return error = "cannot read image: " + oneLine(in->geterror()), false;
  if (spec.nchannels < 1) return error = "image has no channels", false;
  const DecodeHeader header{std::uint64_t(std::max(spec.width, 0)), std::uint64_t(std::max(spec.height, 0)),
                            std::uint64_t(spec.nchannels), std::uint64_t(spec.format.size()), bytes.size()};
  if (!check(header, path, error)) return false;
  // Grey (1 channel) and grey+alpha (2) are grey; otherwise the first three channels are RGB.
  const int channels = spec.nchannels >= 3 ? 3 : 1;
  const std::size_t pixels = std::size_t(spec.width) * std::size_t(spec.height);
  std::vector<float> all(pixels * std::size_t(channels));
  if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, all.data()))
    return error = "read failed: " + oneLine(in->geterror()), false;
  result.width = spec.width, result.height = spec.height;
  result.rgb.resize(pixels * 3);
  for (std::size_t p = 0; p < pixels; ++p)
    for (std::size_t c = 0; c < 3; ++c)
      result.rgb[p * 3 + c] = all[p * std::size_t(channels) + (channels == 3 ? c : 0)];
  result.attributes = getAttributes(spec);
  return true;
}

const Api kApi{kAbiVersion, version, encode, decode};

}  // namespace
}  // namespace rtb::oiio_plugin

extern "C" __attribute__((visibility("default"))) const rtb::oiio_plugin::Api* rtb_oiio_plugin_api() {
  return &rtb::oiio_plugin::kApi;
}
