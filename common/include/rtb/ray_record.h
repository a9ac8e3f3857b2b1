// The ray tree of one pixel (--trace-pixel) in the one format every engine emits, and the per-pixel
// cost image (--cost-image): the tools that show where two engines part (DESIGN §7).
//
// Canonical order: the order the recursive CPU integrator traces, depth-first pre-order per sample:
// a ray, then its shadow rays in light order, then its refraction subtree, then its reflection
// subtree. The GPU loop traces the same order (its stack holds a dielectric's reflection while the
// refraction subtree runs, and pops it after), so no engine reorders; `parent` follows from the
// order alone (linkRayTree), which is why the GPU need not track it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "rtb/image.h"
#include "rtb/scene.h"

namespace rtb {

// In RayCounts order; the same values as the shaders' kRay* constants.
enum class RayKind { Primary = 0, Reflection = 1, Refraction = 2, Shadow = 3 };
const char* rayKindName(RayKind kind);

struct RayRecord {
  std::uint32_t sample = 0;
  std::uint32_t index = 0;              // position within its sample, canonical order
  std::optional<std::uint32_t> parent;  // index of the ray that spawned it; none for the primary
  RayKind kind = RayKind::Primary;
  std::uint32_t depth = 0;  // a shadow ray has the depth of the hit it leaves
  glm::dvec3 origin{0}, direction{0};
  // Closest-hit rays: the hit's t (none on a miss). Shadow rays: the query's bound (none: unbounded).
  std::optional<double> t;
  std::optional<std::uint32_t> triangle;  // flat triangle index of the hit; none on a miss and for shadow rays
  double b1 = 0, b2 = 0;                  // barycentric weights of vertices 1 and 2 (hits only)
  bool occluded = false;                  // shadow rays: the query found a caster
  glm::dvec3 weight{1};                   // path throughput: product of the tints and Fresnel weights above
  glm::dvec3 contribution{0};             // what this ray adds to the sample by itself (see below)
};
// Contribution: a miss adds weight * background; an unoccluded shadow ray weight * albedo * E * lambert;
// a mirror or dielectric hit the background of its children beyond max depth (never traced); the rest
// add 0. The sum over a sample's rays is the sample's radiance (up to the order of the float sums).

// The most records a --trace-pixel tree may hold: a Whitted tree through glass doubles with every
// depth level (pen-glass at depth 25: 405 MB), so the CLI sets this from --max-memory (or the memory
// available) and recording stops with an rtb::Error past it. Process-wide; 0 (the default): none.
inline constexpr std::uint64_t kRayRecordBytes = 640;                     // one record in memory plus its JSON line
inline constexpr std::uint64_t kMaxRayRecords = std::uint64_t(50) << 20;  // whatever the memory
void setRayRecordLimit(std::uint64_t records);
std::uint64_t rayRecordLimit();
// Throws rtb::Error naming the limit and what to change (one sample, --depth, --min-weight).
[[noreturn]] void rayRecordLimitExceeded(std::uint64_t limit);

// Fills index and parent of every record from the order and the depths: the parent of a ray at depth d
// is the last earlier non-shadow ray of its sample at depth d - 1 (a shadow ray: at depth d).
void linkRayTree(std::vector<RayRecord>& rays);

// One JSON object per line. Engines tracing in float write floats (`floatValues`): the shortest
// decimal that reads back as the same float, so identical trees give identical text.
std::string rayRecordJson(const RayRecord& r, bool floatValues);
std::string rayTreeJsonLines(const std::vector<RayRecord>& rays, bool floatValues);
// Parses what rayTreeJsonLines wrote; throws rtb::Error naming `name` and the line on anything else.
std::vector<RayRecord> parseRayTree(const std::string& text, const std::string& name);

// The first ray where two trees part. Floats match when |a - b| <= tolerance * max(1, |a|, |b|);
// integers, kinds, triangles, hit/miss and occlusion must be equal.
struct RayTreeDiff {
  bool same = true;
  std::size_t ray = 0;    // position in the files (0-based) of the first difference
  std::string field;      // "kind", "triangle", "t", "origin[1]", ..., or "count"
  std::string a, b;       // the two values as text
  double difference = 0;  // |a - b| for numbers (0 otherwise)
  double maxMatched = 0;  // largest relative float difference seen among the rays before it
  std::size_t countA = 0, countB = 0;
};
RayTreeDiff compareRayTrees(const std::vector<RayRecord>& a, const std::vector<RayRecord>& b, double tolerance);
std::string describeRayTreeDiff(const RayTreeDiff& d, const std::vector<RayRecord>& a);

// Where the rays and the time of a render go, per pixel (RenderResult::cost).
struct CostImage {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint64_t> rays;  // rays traced per pixel (every kind), row-major, top row first
  std::vector<float> seconds;       // CPU engines: time per pixel; empty where not measured (GPU)
  bool empty() const { return rays.empty(); }
  std::uint64_t totalRays() const;
};
// The cost image as a float RGB image: R rays per pixel (rounded to float), G microseconds per pixel
// (0 where not measured), B what R rounded away: R + B is the exact count up to 2^48 (B is 0 up to
// 2^24). Written as .pfm or .exr (32-bit float).
Image costImageToImage(const CostImage& cost);

// --trace-pixel X,Y[,SAMPLE]: throws rtb::Error naming the flag unless it is two or three unsigned
// integers separated by commas.
struct PixelSample {
  std::uint32_t x = 0, y = 0;
  std::optional<std::uint32_t> sample;
};
PixelSample parsePixelSample(const std::string& text, const std::string& flag);
// Throws rtb::Error unless the pixel lies in the image and the sample below spp.
void checkPixelSample(const PixelSample& p, const RenderSettings& s, const std::string& flag);

// The command line that traces pixel (x, y) in the engine named by a RenderResult::engine
// ("naive", "embree", "vulkan:query", ...) with these settings, writing its JSON lines to `out`.
// minWeight: the --min-weight of the render (0: none).
std::string tracePixelCommand(const std::string& engine, const std::string& sceneSpec, const RenderSettings& s,
                              std::uint32_t x, std::uint32_t y, const std::string& out, float minWeight = 0);

}  // namespace rtb
