// The one CPU pixel scheduler: sample passes (sample_passes.h) over the image cut into tiles, the
// tiles of each pass spread over threads. The naive engine (rows, one thread), the Embree engine
// (16x16 tiles, TBB) and the naive reference (rows, every core) differ only in the tile shape, the
// parallel loop and what renders a tile. Tiles cover disjoint pixels and ray counts are integer
// sums, so neither the thread count nor the tile order changes the image or the rays.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "rtb/host.h"
#include "rtb/render.h"
#include "sample_passes.h"

namespace rtb {

// Pixels [x0, x1) x [y0, y1) of the image.
struct Tile {
  std::uint32_t x0, x1, y0, y1;
  double pixels() const { return double(x1 - x0) * (y1 - y0); }
};

// The render's window (the whole image, or its --crop) in tiles of width x height pixels,
// row-major from the window's corner; the last column and row clipped. Tiles are in full-image
// pixel coordinates, so a cropped pixel is traced as in the whole render.
struct TileGrid {
  TileGrid(const RenderSettings& s, std::uint32_t tileWidth, std::uint32_t tileHeight)
      : window(renderWindow(s)),
        tileWidth(tileWidth),
        tileHeight(tileHeight),
        tilesX((window.width() + tileWidth - 1) / tileWidth),
        count(tilesX * ((window.height() + tileHeight - 1) / tileHeight)) {}
  // One tile per row of the window, as the naive engine and the reference schedule.
  static TileGrid rows(const RenderSettings& s) { return TileGrid(s, renderWindow(s).width(), 1); }

  Tile operator[](std::uint32_t t) const {
    const std::uint32_t x0 = window.x0 + (t % tilesX) * tileWidth, y0 = window.y0 + (t / tilesX) * tileHeight;
    return {x0, std::min(x0 + tileWidth, window.x1), y0, std::min(y0 + tileHeight, window.y1)};
  }

  PixelBounds window;
  std::uint32_t tileWidth, tileHeight, tilesX, count;
};

// A parallel loop over std::threads: body(t) for every t in [0, n), each thread taking the next
// tile not taken (rows vary widely in cost). The naive reference's loop; the Embree engine passes
// its own (TBB, in its task arena).
struct ThreadLoop {
  std::uint32_t threads;
  template <class Body>
  void operator()(std::uint32_t n, const Body& body) const {
    std::atomic<std::uint32_t> next{0};
    auto work = [&] {
      for (std::uint32_t t = next++; t < n; t = next++) body(t);
    };
    std::vector<std::thread> pool;
    for (std::uint32_t i = 1; i < std::min(threads, n); ++i) pool.emplace_back(work);
    work();
    for (std::thread& th : pool) th.join();
  }
};

// Renders settings.spp samples of every pixel of the window in sample passes, or the complete passes before
// `progress` asked to stop; fills r.image (the mean of the samples done), r.rays and
// r.renderSeconds (the tracing, from the first pass to the finished image) and returns the samples
// done. renderTile(tile, k0, k1, sums, rays) adds samples [k0, k1) of the tile's pixels to sums
// (per-pixel of the window, row-major, in precision Real) and counts its rays. With threads == 1 the tiles run
// in order on the calling thread; otherwise parallelFor(n, body) calls body(t) for every tile t
// of a pass, from any threads, and returns when all are done.
template <class Real, class RenderTile, class ParallelFor>
std::uint32_t renderTiles(const RenderSettings& s, const TileGrid& grid, std::uint32_t threads,
                          const ProgressFn& progress, RenderResult& r, const RenderTile& renderTile,
                          const ParallelFor& parallelFor) {
  using Vec3 = glm::vec<3, Real>;
  const auto t0 = std::chrono::steady_clock::now();
  // The window's sums (the integrator's windowIndex): a crop costs memory and time for its pixels only.
  std::vector<Vec3> sums(std::size_t(grid.window.width()) * grid.window.height(), Vec3(0));
  const std::uint32_t samples =
      runSamplePasses(s, progress, r.rays, [&](std::uint32_t k0, std::uint32_t k1, const PassPartFn& part) {
        RayCounts pass;
        if (threads <= 1) {
          for (std::uint32_t t = 0; t < grid.count; ++t) {
            const Tile tile = grid[t];
            renderTile(tile, k0, k1, sums.data(), pass);
            part(tile.pixels() * (k1 - k0));
          }
          return pass;
        }
        std::mutex mutex;  // part() is called one thread at a time
        parallelFor(grid.count, [&](std::uint32_t t) {
          const Tile tile = grid[t];
          RayCounts rays;
          renderTile(tile, k0, k1, sums.data(), rays);
          const std::lock_guard<std::mutex> lock(mutex);
          pass += rays;
          part(tile.pixels() * (k1 - k0));
        });
        return pass;
      });
  r.image = meanImage(sums, grid.window.width(), grid.window.height(), samples);
  r.renderSeconds = secondsSince(t0);
  return samples;
}

// The same over std::threads (ThreadLoop).
template <class Real, class RenderTile>
std::uint32_t renderTiles(const RenderSettings& s, const TileGrid& grid, std::uint32_t threads,
                          const ProgressFn& progress, RenderResult& r, const RenderTile& renderTile) {
  return renderTiles<Real>(s, grid, threads, progress, r, renderTile, ThreadLoop{threads});
}

// The single-ray tile renderer: the integrator's own accumulateRect, timing pixels when given a
// cost image (--cost-image).
template <class Integrator>
auto integratorTiles(const Integrator& integrator, CostImage* cost) {
  return [&integrator, cost](const Tile& t, std::uint32_t k0, std::uint32_t k1, typename Integrator::vec3r* sums,
                             RayCounts& rays) {
    integrator.accumulateRect(t.x0, t.x1, t.y0, t.y1, k0, k1, sums, rays, cost);
  };
}

}  // namespace rtb
