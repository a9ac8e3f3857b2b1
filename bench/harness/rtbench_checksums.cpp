#include "rtbench_checksums.h"

#include <cstdio>

#include "rtb/error.h"

namespace rtb::bench {

namespace {

struct Fnv1a {
  std::uint64_t h = 14695981039346656037ull;
  void add(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  }
  template <class T>
  void addVector(const std::vector<T>& v) {
    const std::uint64_t n = v.size();
    add(&n, sizeof n);
    add(v.data(), v.size() * sizeof(T));
  }
  std::string hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
  }
};

}  // namespace

std::string fnv1aHex(const std::string& bytes) {
  Fnv1a f;
  f.add(bytes.data(), bytes.size());
  return f.hex();
}

std::string imageChecksum(const Image& image) {
  Fnv1a f;
  const std::uint32_t size[2] = {image.width, image.height};
  f.add(size, sizeof size);
  f.addVector(image.rgb);
  return f.hex();
}

std::string fileChecksum(const std::string& path) {
  try {
    return imageChecksum(readImage(path));
  } catch (const Error&) {
    return "";
  }
}

std::string sceneContentHash(const FlatScene& s) {
  // Field by field (never a struct's bytes: padding is not content).
  static_assert(sizeof(glm::vec3) == 12 && sizeof(glm::vec2) == 8);
  Fnv1a f;
  f.addVector(s.p), f.addVector(s.n), f.addVector(s.uv);
  f.addVector(s.triMesh), f.addVector(s.meshFirstTri), f.addVector(s.meshMaterial);
  for (const Material& m : s.materials) {
    const std::uint32_t type = std::uint32_t(m.type), pattern = std::uint32_t(m.pattern), shadow = m.castsShadow;
    f.add(&type, 4), f.add(&m.albedo, 12), f.add(&pattern, 4), f.add(&m.stripeAngleDeg, 4);
    f.add(&m.stripeScale, 4), f.add(&m.ior, 4), f.add(&shadow, 4);
    // A parameter at its default adds nothing, so a new one keeps every older scene's checksum.
#define RTB_HASH_MATERIAL_PARAM(type, name, def) \
  if (m.name != decltype(m.name){def}) f.add(&m.name, sizeof(m.name));
    RTB_MATERIAL_PARAMS(RTB_HASH_MATERIAL_PARAM)
#undef RTB_HASH_MATERIAL_PARAM
  }
  for (const Light& l : s.lights) {
    const std::uint32_t type = std::uint32_t(l.type);
    f.add(&type, 4), f.add(&l.direction, 12), f.add(&l.position, 12), f.add(&l.color, 12), f.add(&l.intensity, 4);
  }
  f.add(&s.camPos, 12), f.add(&s.camRight, 12), f.add(&s.camUp, 12), f.add(&s.camBack, 12);
  f.add(&s.fovDeg, 4), f.add(&s.background, 12);
  return f.hex();
}

}  // namespace rtb::bench
