// The Embree engine's packet paths: a wavefront over one tile and sample, for each sample of a
// pass [k0, k1) (sample_passes.h). Depth 0 is the tile's
// primary rays, one W-wide packet per block of W pixels (4x4 for 16, 4x2 for 8, 2x2 for 4). With
// `wavefront`, each later depth is the secondary rays the previous one spawned, refractions then
// reflections, in pixel order, so that neighbouring pixels' rays share a packet (a packet with
// fewer than minLanes rays goes as single rays); without, a mirror or glass hit of a primary ray
// continues depth first through the integrator's recursion with single rays (faster on pen-glass:
// results/cpu-2core/ceiling). The shadow queries of every diffuse hit go out last, W at a time,
// grouped by light. The radiance is then combined from the deepest rays up
// exactly as the integrator's trace() does, from the integrator's own pieces (surface,
// diffuseQueries, scatter, combine) in the same order, so the image and the ray counts are bit for
// bit those of the single-ray path (EmbreePackets tests). Each sample's radiance is added into the
// pass's per-pixel sums in sample order, as WhittedIntegrator::accumulatePixel adds it.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "embree/embree_packets.h"
#include "integrator.h"

namespace rtb {

template <class Integrator>
struct PacketScratch {
  struct Node {
    glm::vec3 o, d;
    float weight;
    std::uint32_t depth;
    RayKind kind;
    bool found = false, diffuse = false, shaded = false;  // shaded: value is its radiance
    glm::vec3 value;
    Hit<float> hit;
    std::uint32_t qBegin = 0, qEnd = 0;  // diffuse: its shadow queries
    int child[2] = {-1, -1};             // specular: its children's nodes, -1 past max depth
    typename Integrator::Scatter sp;
  };
  std::vector<Node> nodes;
  std::vector<std::uint32_t> level, refr, refl, blockEnd, pixelNode;
  std::vector<typename Integrator::ShadowQuery> queries;
  std::vector<unsigned char> occluded;
  std::vector<glm::vec3> radiance;
};

// One tile's wavefront for one sample: the pieces of renderTilePackets, in the order it calls them.
template <int W, class Integrator>
class PacketWavefront {
 public:
  using Node = typename PacketScratch<Integrator>::Node;
  static constexpr std::uint32_t kBw = W == 4 ? 2 : 4, kBh = W / kBw;

  PacketWavefront(const Integrator& integ, const EmbreeIntersector& isect, PacketScratch<Integrator>& sc,
                  RayCounts& rays, bool wavefront, int minLanes)
      : m_integ(integ), m_isect(isect), m_sc(sc), m_rays(rays), m_wavefront(wavefront), m_minLanes(minLanes) {}

  // Depth 0: the tile's primary rays of this sample, W-pixel blocks in order.
  void primaryLevel(std::uint32_t colBegin, std::uint32_t colEnd, std::uint32_t rowBegin, std::uint32_t rowEnd,
                    std::uint32_t sample) {
    PacketScratch<Integrator>& sc = m_sc;
    sc.nodes.clear(), sc.level.clear(), sc.blockEnd.clear(), sc.queries.clear();
    const std::uint32_t tileW = colEnd - colBegin;
    for (std::uint32_t by = rowBegin; by < rowEnd; by += kBh) {
      for (std::uint32_t bx = colBegin; bx < colEnd; bx += kBw) {
        for (std::uint32_t l = 0; l < std::uint32_t(W); ++l) {
          const std::uint32_t i = bx + l % kBw, j = by + l / kBw;
          if (i >= colEnd || j >= rowEnd) continue;
          Node n;
          m_integ.primaryRay(i, j, sample, n.o, n.d);
          n.weight = 1.0f, n.depth = 0, n.kind = RayKind::Primary;
          sc.pixelNode[(j - rowBegin) * tileW + (i - colBegin)] = std::uint32_t(sc.nodes.size());
          sc.level.push_back(std::uint32_t(sc.nodes.size()));
          sc.nodes.push_back(n);
        }
        sc.blockEnd.push_back(std::uint32_t(sc.level.size()));
      }
    }
  }

  // Traces every level, depth by depth, until no ray spawns another.
  void traceLevels() {
    PacketScratch<Integrator>& sc = m_sc;
    for (std::uint32_t depth = 0; !sc.level.empty(); ++depth) {
      if (depth == 0) {
        std::size_t b = 0;
        for (std::uint32_t e : sc.blockEnd) traceChunk(b, e, true), b = e;
      } else {
        for (std::size_t b = 0; b < sc.level.size(); b += W) traceChunk(b, std::min(sc.level.size(), b + W), false);
      }
      sc.refr.clear(), sc.refl.clear();
      for (std::uint32_t idx : sc.level) shadeNode(idx);
      sc.level.assign(sc.refr.begin(), sc.refr.end());
      sc.level.insert(sc.level.end(), sc.refl.begin(), sc.refl.end());
    }
  }

  // Shadow packets, one light at a time: the queries of one light are the coherent ones.
  void traceShadows() {
    PacketScratch<Integrator>& sc = m_sc;
    m_rays.shadow += sc.queries.size();
    sc.occluded.assign(sc.queries.size(), 0);
    std::uint32_t slot[W];
    int lanes = 0;
    auto flush = [&] {
      m_packet.occlude(m_isect, true);
      for (int m = 0; m < lanes; ++m) sc.occluded[slot[m]] = m_packet.occluded(m);
      m_packet.clear();
      lanes = 0;
    };
    m_packet.clear();
    for (std::uint32_t light = 0; light < m_integ.lightCount(); ++light) {
      for (std::uint32_t q = 0; q < sc.queries.size(); ++q) {
        if (sc.queries[q].light != light) continue;
        m_packet.set(lanes, sc.queries[q].o, sc.queries[q].d, sc.queries[q].tMax);
        slot[lanes++] = q;
        if (lanes == W) flush();
      }
      if (lanes) flush();
    }
  }

  // Children are made after their parents: walking the nodes backwards combines each one's
  // children before it, as trace()'s recursion returns them.
  void combineNodes() {
    PacketScratch<Integrator>& sc = m_sc;
    sc.radiance.resize(sc.nodes.size());
    for (std::size_t k = sc.nodes.size(); k-- > 0;) {
      const Node& n = sc.nodes[k];
      glm::vec3 value = m_integ.background();
      if (n.shaded) {
        value = n.value;
      } else if (n.found && n.diffuse) {
        value = glm::vec3(0);
        for (std::uint32_t q = n.qBegin; q < n.qEnd; ++q)
          if (!sc.occluded[q]) value += sc.queries[q].contrib;
      } else if (n.found) {
        glm::vec3 r[2] = {glm::vec3(0), glm::vec3(0)};
        for (std::uint32_t c = n.sp.first; c < n.sp.end; ++c)
          r[c] = n.child[c] >= 0 ? sc.radiance[std::size_t(n.child[c])] : m_integ.background();
        value = m_integ.combine(n.sp, r);
      }
      sc.radiance[k] = value;
    }
  }

 private:
  // Traces nodes level[b, e) (at most W) as one packet, or as single rays when few.
  void traceChunk(std::size_t b, std::size_t e, bool coherent) {
    PacketScratch<Integrator>& sc = m_sc;
    if (!coherent && int(e - b) < m_minLanes) {
      for (std::size_t k = b; k < e; ++k) {
        Node& n = sc.nodes[sc.level[k]];
        n.hit.t = std::numeric_limits<float>::infinity();
        n.found = m_isect.intersect(n.o, n.d, n.hit);
      }
      return;
    }
    m_packet.clear();
    for (std::size_t k = b; k < e; ++k) {
      const Node& n = sc.nodes[sc.level[k]];
      m_packet.set(int(k - b), n.o, n.d, std::numeric_limits<float>::infinity());
    }
    m_packet.intersect(m_isect, coherent);
    for (std::size_t k = b; k < e; ++k) {
      Node& n = sc.nodes[sc.level[k]];
      n.found = m_packet.hit(int(k - b), m_isect, n.hit);
    }
  }

  // A traced node's hit: its shadow queries (diffuse), its value (depth first, without
  // `wavefront`) or its children, queued for the next level.
  void shadeNode(std::uint32_t idx) {
    PacketScratch<Integrator>& sc = m_sc;
    Integrator::count(sc.nodes[idx].kind, m_rays);
    if (!sc.nodes[idx].found) return;
    const Node& n = sc.nodes[idx];
    const auto s = m_integ.surface(n.o, n.d, n.hit);
    const auto sp = m_integ.scatter(n.d, s, n.depth, n.weight);
    if (sp.type == Integrator::S::kScatterDiffuse) {
      const std::uint32_t qBegin = std::uint32_t(sc.queries.size());
      m_integ.diffuseQueries(s, n.hit, [&](const auto& q) { sc.queries.push_back(q); });
      Node& m = sc.nodes[idx];
      m.diffuse = true, m.qBegin = qBegin, m.qEnd = std::uint32_t(sc.queries.size());
      return;
    }
    if (!m_wavefront) {  // depth first from here, single rays, by the integrator's own recursion
      Node& m = sc.nodes[idx];
      m.value = m_integ.shadeChildren(sp, m.depth, m_rays);
      m.shaded = true;
      return;
    }
    sc.nodes[idx].sp = sp;
    if (sp.pastDepth) return;                      // each child answers the background without a query
    const std::uint32_t childDepth = n.depth + 1;  // n is not valid past the first push_back
    for (std::uint32_t c = sp.first; c < sp.end; ++c) {
      Node child;
      child.o = sp.child[c].o, child.d = sp.child[c].d, child.weight = sp.child[c].weight;
      child.depth = childDepth, child.kind = Integrator::childKind(sp, c);
      const std::uint32_t ci = std::uint32_t(sc.nodes.size());
      sc.nodes[idx].child[c] = int(ci);
      (child.kind == RayKind::Refraction ? sc.refr : sc.refl).push_back(ci);
      sc.nodes.push_back(child);
    }
  }

  const Integrator& m_integ;
  const EmbreeIntersector& m_isect;
  PacketScratch<Integrator>& m_sc;
  RayCounts& m_rays;
  bool m_wavefront;
  int m_minLanes;
  EmbreePacket<W> m_packet;
};

// Adds samples [k0, k1) of every pixel of the tile to sums (the render window's, windowIndex), as
// WhittedIntegrator::accumulateRect does.
template <int W, class Integrator>
void renderTilePackets(const Integrator& integ, const EmbreeIntersector& isect, std::uint32_t colBegin,
                       std::uint32_t colEnd, std::uint32_t rowBegin, std::uint32_t rowEnd, std::uint32_t k0,
                       std::uint32_t k1, typename Integrator::vec3r* sums, RayCounts& rays,
                       PacketScratch<Integrator>& sc, bool wavefront, int minLanes = 4) {
  const std::uint32_t tileW = colEnd - colBegin;
  sc.pixelNode.resize(tileW * (rowEnd - rowBegin));
  PacketWavefront<W, Integrator> wave(integ, isect, sc, rays, wavefront, minLanes);
  for (std::uint32_t sample = k0; sample < k1; ++sample) {
    wave.primaryLevel(colBegin, colEnd, rowBegin, rowEnd, sample);
    wave.traceLevels();
    wave.traceShadows();
    wave.combineNodes();
    for (std::uint32_t j = rowBegin; j < rowEnd; ++j)
      for (std::uint32_t i = colBegin; i < colEnd; ++i)
        sums[integ.windowIndex(i, j)] += sc.radiance[sc.pixelNode[(j - rowBegin) * tileW + (i - colBegin)]];
  }
}

}  // namespace rtb
