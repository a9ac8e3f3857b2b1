// The Embree engine's packet path: a tile is traced in blocks of W pixels (4x4 for 16, 4x2 for 8,
// 2x2 for 4), one W-wide packet of primary rays per block and sample; the shadow queries of the
// block's diffuse hits go out together, W at a time, grouped by light (parallel or converging rays,
// as coherent as the primaries); mirror and dielectric hits continue through the integrator's own
// recursion with single rays. Every value comes from the same integrator code as the single path
// (integrator.h), summed in the same order, so image and ray counts are bit for bit the same.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "embree/embree_packets.h"
#include "integrator.h"

namespace rtb {

template <class Integrator>
struct PacketScratch {
  std::vector<typename Integrator::ShadowQuery> queries;
  std::vector<unsigned char> occluded;
};

template <int W, class Integrator>
void renderTilePackets(const Integrator& integ, const EmbreeIntersector& isect, std::uint32_t colBegin,
                       std::uint32_t colEnd, std::uint32_t rowBegin, std::uint32_t rowEnd, Image& image,
                       RayCounts& rays, PacketScratch<Integrator>& scratch) {
  constexpr std::uint32_t kBw = W == 4 ? 2 : 4, kBh = W / kBw;
  using vec3r = glm::vec3;
  const RenderSettings& st = integ.settings();
  const std::uint32_t lights = std::uint32_t(integ.lightCount());
  auto& queries = scratch.queries;
  auto& occluded = scratch.occluded;
  vec3r o[W], d[W], radiance[W], acc[W];
  std::uint32_t qBegin[W], qEnd[W];
  bool diffuse[W];
  EmbreePacket<W> primary, shadow;

  for (std::uint32_t by = rowBegin; by < rowEnd; by += kBh)
    for (std::uint32_t bx = colBegin; bx < colEnd; bx += kBw) {
      for (int l = 0; l < W; ++l) acc[l] = vec3r(0);
      for (std::uint32_t k = 0; k < st.spp; ++k) {
        primary.clear();
        for (std::uint32_t l = 0; l < std::uint32_t(W); ++l) {
          const std::uint32_t i = bx + l % kBw, j = by + l / kBw;
          if (i >= colEnd || j >= rowEnd) continue;
          integ.primaryRay(i, j, k, o[l], d[l]);
          primary.set(int(l), o[l], d[l], std::numeric_limits<float>::infinity());
          ++rays.primary;
        }
        primary.intersect(isect, true);

        queries.clear();
        for (int l = 0; l < W; ++l) {
          qBegin[l] = qEnd[l] = 0;
          diffuse[l] = false;
          if (!primary.active(l)) continue;
          Hit<float> h;
          if (!primary.hit(l, isect, h)) {
            radiance[l] = integ.background();
            continue;
          }
          qBegin[l] = std::uint32_t(queries.size());
          diffuse[l] = integ.shadePrimaryHit(o[l], d[l], h, queries, radiance[l], rays);
          qEnd[l] = std::uint32_t(queries.size());
        }
        rays.shadow += queries.size();

        // Shadow packets, one light at a time: the queries of one light are the coherent ones.
        occluded.assign(queries.size(), 0);
        std::uint32_t slot[W];
        int n = 0;
        auto flush = [&] {
          shadow.occlude(isect, true);
          for (int m = 0; m < n; ++m) occluded[slot[m]] = shadow.occluded(m);
          shadow.clear();
          n = 0;
        };
        for (std::uint32_t light = 0; light < lights; ++light) {
          for (std::uint32_t q = 0; q < queries.size(); ++q) {
            if (queries[q].light != light) continue;
            shadow.set(n, queries[q].o, queries[q].d, queries[q].tMax);
            slot[n++] = q;
            if (n == W) flush();
          }
          if (n) flush();
        }

        for (int l = 0; l < W; ++l) {
          if (!primary.active(l)) continue;
          if (diffuse[l]) {
            vec3r sum(0);
            for (std::uint32_t q = qBegin[l]; q < qEnd[l]; ++q)
              if (!occluded[q]) sum += queries[q].contrib;
            radiance[l] = sum;
          }
          acc[l] += radiance[l];
        }
      }
      for (std::uint32_t l = 0; l < std::uint32_t(W); ++l) {
        const std::uint32_t i = bx + l % kBw, j = by + l / kBw;
        if (i < colEnd && j < rowEnd) image.set(i, j, integ.pixelValue(acc[l]));
      }
    }
}

}  // namespace rtb
