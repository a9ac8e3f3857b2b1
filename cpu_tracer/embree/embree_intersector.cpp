#include "embree/embree_intersector.h"

#include <chrono>
#include <cstring>

#include "rtb/error.h"
#include "rtb/host.h"

namespace rtb {
namespace {

// Measured with the memory monitor on pen-glass:tess=1..32 (3k to 3M triangles; single BVH with
// masks): buffers 48 B/tri; the finished high-quality BVH 62-65 B/tri (111 with a second,
// shadow-caster BVH); Embree's peak during the build 154 B/tri including the buffers (spatial-split
// references and builder arrays). Rounded up by about a third so the estimate errs on the side of
// refusing.
constexpr std::uint64_t kBufferBytes = 48;
constexpr std::uint64_t kBuildPeakBytes = 160;  // on top of the buffers
constexpr std::uint64_t kBvhBytes = 96;

}  // namespace

std::uint64_t EmbreeIntersector::estimatePeakBytes(const FlatScene& scene, bool twoScenes) {
  std::uint64_t casters = 0;
  for (std::uint32_t m = 0; m + 1 < scene.meshFirstTri.size(); ++m)
    if (scene.materials[scene.meshMaterial[m]].castsShadow)
      casters += scene.meshFirstTri[m + 1] - scene.meshFirstTri[m];
  const std::uint64_t tris = scene.triangleCount();
  // Embree builds the scenes one after the other: the second build's temporaries come on top of
  // the first scene's finished BVH.
  std::uint64_t peak = tris * (kBufferBytes + kBuildPeakBytes);
  if (twoScenes) peak = std::max(peak, tris * (kBufferBytes + kBvhBytes) + casters * kBuildPeakBytes);
  return peak + (std::uint64_t(1) << 20);
}

EmbreeIntersector::EmbreeIntersector(EmbreeDevice& device, const FlatScene& scene, const EmbreeBuildOptions& options) {
  try {
    build(device, scene, options);
  } catch (...) {
    release();
    throw;
  }
}

void EmbreeIntersector::build(EmbreeDevice& device, const FlatScene& scene, const EmbreeBuildOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  RTCDevice dev = device.handle();
  device.throwIfError("setup");
  const std::int64_t bytesBefore = device.bytesInUse();
  device.resetPeak();

  bool masks = false;
  switch (options.shadows) {
    case EmbreeShadowMode::Masks:
      if (!device.rayMaskSupported())
        throw Error("this Embree library was built without ray masks (EMBREE_RAY_MASK); use shadow mode 'scene'");
      masks = true;
      break;
    case EmbreeShadowMode::Scene:
      masks = false;
      break;
    case EmbreeShadowMode::Auto:
      masks = device.rayMaskSupported();
      break;
  }
  m_stats.masks = masks;

  const RTCSceneFlags flags = options.robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE;
  auto newScene = [&] {
    RTCScene s = rtcNewScene(dev);
    rtcSetSceneFlags(s, flags);
    rtcSetSceneBuildQuality(s, options.quality);
    return s;
  };
  m_scene = newScene();
  m_shadowScene = masks ? m_scene : newScene();
  RTCScene shadowScene = m_shadowScene;
  bool anyCaster = false;

  const std::size_t meshes = scene.meshFirstTri.empty() ? 0 : scene.meshFirstTri.size() - 1;
  m_firstTri.assign(scene.meshFirstTri.begin(), scene.meshFirstTri.end());
  for (std::uint32_t m = 0; m < meshes; ++m) {
    const std::uint32_t first = scene.meshFirstTri[m], count = scene.meshFirstTri[m + 1] - first;
    if (count == 0) continue;
    const bool caster = scene.materials[scene.meshMaterial[m]].castsShadow;
    m_stats.triangles += count;
    if (caster) m_stats.casterTriangles += count;

    // Our reference, dropped on every way out (a failed upload throws; attached scenes keep their own).
    struct GeometryRef {
      RTCGeometry g;
      ~GeometryRef() {
        if (g) rtcReleaseGeometry(g);
      }
    } ref{rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE)};
    device.throwIfError("geometry creation");
    RTCGeometry g = ref.g;
    // Embree-allocated buffers are padded for its 16-byte vertex loads, which a std::vector of
    // vec3 is not; FlatScene is a triangle soup, hence 3 vertices and identity indices per triangle.
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), 3 * std::size_t(count)));
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), count));
    device.throwIfError("geometry upload");
    std::memcpy(v, &scene.p[3 * std::size_t(first)], 3 * std::size_t(count) * sizeof(glm::vec3));
    for (unsigned k = 0; k < 3 * count; ++k) idx[k] = k;
    rtcSetGeometryBuildQuality(g, options.quality);
    if (masks) rtcSetGeometryMask(g, caster ? kVisibleMask | kCasterMask : kVisibleMask);
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(m_scene, g, m);
    if (caster && !masks) rtcAttachGeometryByID(shadowScene, g, m);
    anyCaster |= caster;
  }
  device.throwIfError("geometry upload");
  m_stats.bufferBytes = std::uint64_t(device.bytesInUse() - bytesBefore);

  rtcCommitScene(m_scene);
  device.throwIfError("the BVH build");
  if (!masks) {
    if (anyCaster) {
      rtcCommitScene(shadowScene);
      device.throwIfError("the shadow-caster BVH build");
    } else {
      rtcReleaseScene(shadowScene);
      m_shadowScene = nullptr;
    }
  }
  if (masks && !anyCaster) m_shadowScene = nullptr;
  m_shadowMask = masks ? kCasterMask : 0xffffffffu;
  m_stats.bvhBytes = std::uint64_t(device.bytesInUse() - bytesBefore) - m_stats.bufferBytes;
  m_stats.peakBytes = std::uint64_t(device.peakBytes() - bytesBefore);
  m_stats.seconds = secondsSince(t0);
}

EmbreeIntersector::~EmbreeIntersector() { release(); }

void EmbreeIntersector::release() {
  if (m_shadowScene && m_shadowScene != m_scene) rtcReleaseScene(m_shadowScene);
  if (m_scene) rtcReleaseScene(m_scene);
  m_shadowScene = m_scene = nullptr;
}

}  // namespace rtb
