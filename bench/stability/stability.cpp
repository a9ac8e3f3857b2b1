// rtbench-stability: where each engine's numbers stop being trustworthy (numerical stability at
// the extremes), and what modelling only what a scene requires buys. Studies, each one CSV:
//   offsets.csv      self-intersection: pen-glass scaled by 1e-4..1e4 and moved to +1e5, bias vs
//                    robust offsets, bad (acne/leak) pixels against the double-precision naive
//                    reference with the robust offset at the same scale
//   depth.csv        mirror-box at max_depth 0..128: rays against the analytic count, time
//   convergence.csv  RMSE vs spp on a diffuse-only scene against a high-spp reference; slope fit
//   min_weight.csv   the --min-weight cutoff as a speed-accuracy knob on pen-glass
//   specialize.csv   specialization on and off, per scene: Vulkan specialization constants, CPU
//                    integrator template variants
//   watertight.csv   Moeller-Trumbore vs the watertight test in the naive engine (cost, leaks)
//   geometry.csv     thin glass walls (pen-glass:wall=0.2..2e-6) and coincident surfaces (the
//                    glass's bottom on the floor, lift=0), bias vs robust, every engine: bad pixels
//                    against the double-precision robust reference and against naive (same offset)
// Usage: rtbench-stability --out DIR [--engines all|naive,embree,...] [--quick]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "rtb/error.h"
#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtb/scene_loaders.h"
#include "rtbench_engines.h"

namespace rtb {
namespace {

struct Csv {
  std::string path;
  std::ostringstream rows;
  explicit Csv(std::string p, const std::string& header) : path(std::move(p)) { rows << header << "\n"; }
  template <class... T>
  void row(const T&... v) {
    std::string sep;
    ((rows << sep << field(v), sep = ","), ...);
    rows << "\n";
  }
  // RFC 4180: a field holding a comma or a quote is quoted (scene specs such as "a:scale=1,shift=0").
  template <class T>
  static std::string field(const T& v) {
    std::ostringstream o;
    o << v;
    std::string f = o.str();
    if (f.find_first_of(",\"\n") == std::string::npos) return f;
    std::string q = "\"";
    for (char c : f) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  }
  void save() const {
    writeFileAtomic(path, rows.str());
    std::printf("wrote %s\n", path.c_str());
  }
};

struct Rendered {
  RenderResult r;
  bool ok = false;
  std::string error;
};

// Renders `timed` times (the fastest is kept: timings here are noisy) after any GPU warm-up.
Rendered renderWith(const std::string& engine, EngineOptions opts, const std::string& scene, const RenderSettings& st,
                    int timed = 1) {
  Rendered out;
  try {
    auto e = bench::createEngine(engine, opts);
    const FlatScene flat = flatten(loadScene(scene));
    e->build(flat);
    // GPU engines compile pipelines and warm caches on their first render: time the second.
    if (engine.rfind("vulkan", 0) == 0) e->render(st, {});
    out.r = e->render(st, {});
    for (int k = 1; k < timed; ++k) {
      RenderResult again = e->render(st, {});
      if (again.renderSeconds < out.r.renderSeconds) out.r = std::move(again);
    }
    out.ok = true;
  } catch (const Error& err) {
    out.error = err.what();
  }
  return out;
}

// The reference of the self-intersection and geometry studies: the naive engine in double precision
// with robust offsets (ULP-scaled, so far below any float engine's offset) at the same settings.
Rendered doubleRobustReference(const std::string& scene, RenderSettings st) {
  st.offset = OffsetMode::Robust;
  EngineOptions dbl;
  dbl.doublePrecision = true;
  Rendered ref = renderWith("naive-double", dbl, scene, st);
  if (!ref.ok) throw Error("reference render failed: " + ref.error);
  return ref;
}

// Pixels whose largest channel differs from the reference by more than 0.1: acne (self-shadowing
// or self-hits) and leaks (rays escaping through a wall they should have hit) both show so.
std::uint64_t badPixels(const Image& a, const Image& ref) { return compareImages(a, ref, 0.1).pixelsOver; }

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

void offsetsStudy(const std::vector<std::string>& engines, const std::string& dir, bool quick) {
  Csv csv(dir + "/offsets.csv",
          "scene,scale,shift,engine,offset,bad_pixels,bad_fraction,rmse,rays,reference_rays,render_seconds");
  RenderSettings st;
  st.width = quick ? 64 : 120, st.height = quick ? 47 : 88, st.spp = 1, st.maxDepth = 10;
  struct Place {
    double scale, shift;
  };
  std::vector<Place> places = {{1e-4, 0}, {1e-2, 0}, {1, 0}, {1e2, 0}, {1e4, 0}, {1, 1e5}};
  if (quick) places = {{1e-4, 0}, {1, 0}, {1e4, 0}};
  std::printf("%-28s %-16s %-7s %10s\n", "scene", "engine", "offset", "bad px");
  for (const Place& p : places) {
    const std::string scene = "pen-glass:scale=" + fmt(p.scale) + ",shift=" + fmt(p.shift);
    const Rendered ref = doubleRobustReference(scene, st);
    for (const std::string& e : engines) {
      for (OffsetMode mode : {OffsetMode::Bias, OffsetMode::Robust}) {
        RenderSettings s = st;
        s.offset = mode;
        const Rendered r = renderWith(e, EngineOptions{}, scene, s);
        const char* m = mode == OffsetMode::Bias ? "bias" : "robust";
        if (!r.ok) {
          std::printf("%-28s %-16s %-7s skipped: %s\n", scene.c_str(), e.c_str(), m, r.error.c_str());
          continue;
        }
        const std::uint64_t bad = badPixels(r.r.image, ref.r.image);
        const ImageDiff d = compareImages(r.r.image, ref.r.image);
        csv.row(scene, fmt(p.scale), fmt(p.shift), e, m, bad, fmt(double(bad) / double(r.r.image.pixelCount())),
                fmt(d.rmse), r.r.rays.total(), ref.r.rays.total(), fmt(r.r.renderSeconds));
        std::printf("%-28s %-16s %-7s %10llu\n", scene.c_str(), e.c_str(), m, (unsigned long long)bad);
      }
    }
  }
  csv.save();
}

void depthStudy(const std::vector<std::string>& engines, const std::string& dir, bool quick) {
  Csv csv(dir + "/depth.csv", "engine,max_depth,primary,reflection,analytic_reflection,render_seconds");
  RenderSettings st;
  st.width = quick ? 32 : 64, st.height = quick ? 24 : 48;
  for (const std::string& e : engines) {
    for (std::uint32_t depth : {0u, 1u, 31u, 32u, 64u, 128u}) {
      st.maxDepth = depth;
      const Rendered r = renderWith(e, EngineOptions{}, "mirror-box", st);
      if (!r.ok) continue;
      const std::uint64_t analytic = std::uint64_t(st.width) * st.height * depth;
      csv.row(e, depth, r.r.rays.primary, r.r.rays.reflection, analytic, fmt(r.r.renderSeconds));
      std::printf("mirror-box %-16s depth %3u: reflection rays %llu (analytic %llu), %.3f s\n", e.c_str(), depth,
                  (unsigned long long)r.r.rays.reflection, (unsigned long long)analytic, r.r.renderSeconds);
    }
  }
  csv.save();
}

void convergenceStudy(const std::vector<std::string>& engines, const std::string& dir, bool quick) {
  Csv csv(dir + "/convergence.csv", "engine,spp,rmse,reference_spp");
  RenderSettings st;
  st.width = quick ? 32 : 64, st.height = quick ? 24 : 48, st.maxDepth = 0;
  // The reference comes from the fastest engine present; every engine is measured against it.
  const std::string fastest =
      std::find(engines.begin(), engines.end(), "embree") != engines.end() ? "embree" : engines.back();
  st.spp = quick ? 1024 : 4096;
  const Rendered ref = renderWith(fastest, EngineOptions{}, "still-life", st);
  if (!ref.ok) throw Error("convergence reference failed: " + ref.error);
  for (const std::string& e : engines) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int n = 0;
    for (std::uint32_t spp : {4u, 16u, 64u, 256u}) {
      if (quick && spp > 64) break;
      st.spp = spp;
      st.seed = 12345;  // independent of the reference's samples
      const Rendered r = renderWith(e, EngineOptions{}, "still-life", st);
      if (!r.ok) break;
      const double rmse = compareImages(r.r.image, ref.r.image).rmse;
      csv.row(e, spp, fmt(rmse), quick ? 1024 : 4096);
      const double x = std::log(double(spp)), y = std::log(rmse);
      sx += x, sy += y, sxx += x * x, sxy += x * y, ++n;
    }
    if (n >= 2) {
      const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
      std::printf("still-life %-16s RMSE ~ spp^%.3f (1/sqrt(spp) is -0.5)\n", e.c_str(), slope);
      csv.row(e, "slope", fmt(slope), "");
    }
  }
  csv.save();
}

void minWeightStudy(const std::vector<std::string>& engines, const std::string& dir, bool quick) {
  Csv csv(dir + "/min_weight.csv", "engine,min_weight,rays,render_seconds,rmse,psnr");
  RenderSettings st;
  st.width = quick ? 64 : 160, st.height = quick ? 47 : 117, st.maxDepth = 10;
  for (const std::string& e : engines) {
    Image full;
    for (float w : {0.0f, 1e-4f, 1e-3f, 1e-2f, 0.05f, 0.1f, 0.2f, 0.5f}) {
      EngineOptions o;
      o.minWeight = w;
      const Rendered r = renderWith(e, o, "pen-glass", st);
      if (!r.ok) break;
      if (w == 0) full = r.r.image;
      const ImageDiff d = compareImages(r.r.image, full);
      csv.row(e, fmt(w), r.r.rays.total(), fmt(r.r.renderSeconds), fmt(d.rmse), fmt(std::min(d.psnr, 999.0)));
      std::printf("pen-glass %-16s min-weight %-6g: %9llu rays, %.3f s, RMSE %.4g\n", e.c_str(), w,
                  (unsigned long long)r.r.rays.total(), r.r.renderSeconds, d.rmse);
    }
  }
  csv.save();
}

void specializeStudy(const std::vector<std::string>& engines, const std::string& dir, bool quick) {
  Csv csv(dir + "/specialize.csv", "engine,scene,width,height,spp,specialize,render_seconds,rays,same_image");
  for (const std::string& e : engines) {
    if (e == "naive-double") continue;
    // The naive engine is ~100x slower than the others: a smaller image, the same ratio question.
    const bool slow = bench::findEngine(e) && bench::findEngine(e)->variant->byCrops;  // single-threaded
    RenderSettings st;
    st.width = quick ? 64 : slow ? 96 : 320, st.height = quick ? 47 : slow ? 70 : 234;
    st.spp = quick || slow ? 1 : 4, st.maxDepth = 10;
    for (const char* scene : {"still-life", "mirror-box", "pen-glass"}) {
      Image specialized;
      for (bool spec : {true, false}) {
        EngineOptions o;
        o.specialize = spec;
        o.countRays = false;
        const Rendered r = renderWith(e, o, scene, st, quick ? 1 : 3);
        if (!r.ok) break;
        if (spec) specialized = r.r.image;
        const bool same = compareImages(r.r.image, specialized).maxAbs == 0;
        csv.row(e, scene, st.width, st.height, st.spp, spec ? 1 : 0, fmt(r.r.renderSeconds), r.r.rays.total(),
                same ? 1 : 0);
        std::printf("%-12s %-16s specialize %d: %.4f s%s\n", scene, e.c_str(), spec, r.r.renderSeconds,
                    same ? "" : "  (image differs!)");
      }
    }
  }
  csv.save();
}

void watertightStudy(const std::string& dir, bool quick) {
  Csv csv(dir + "/watertight.csv", "scene,test,rays,reflection,analytic_reflection,render_seconds");
  RenderSettings st;
  st.width = quick ? 48 : 120, st.height = quick ? 36 : 90, st.maxDepth = 10;
  for (bool wt : {false, true}) {
    EngineOptions o;
    o.watertight = wt;
    const Rendered r = renderWith("naive", o, "mirror-box", st);
    const std::uint64_t analytic = std::uint64_t(st.width) * st.height * st.maxDepth;
    csv.row("mirror-box", wt ? "watertight" : "moeller-trumbore", r.r.rays.total(), r.r.rays.reflection, analytic,
            fmt(r.r.renderSeconds));
    std::printf("mirror-box naive %-17s reflection rays %llu of %llu analytic, %.3f s\n",
                wt ? "watertight" : "moeller-trumbore", (unsigned long long)r.r.rays.reflection,
                (unsigned long long)analytic, r.r.renderSeconds);
  }
  for (bool wt : {false, true}) {
    EngineOptions o;
    o.watertight = wt;
    RenderSettings s = st;
    s.width = quick ? 48 : 100, s.height = quick ? 35 : 73;
    const Rendered r = renderWith("naive", o, "pen-glass", s);
    csv.row("pen-glass", wt ? "watertight" : "moeller-trumbore", r.r.rays.total(), r.r.rays.reflection, "",
            fmt(r.r.renderSeconds));
  }
  csv.save();
}

void geometryStudy(const std::vector<std::string>& engines, const std::string& dir, bool quick) {
  Csv csv(dir + "/geometry.csv",
          "scene,wall,lift,engine,offset,bad_pixels,bad_fraction,bad_vs_naive,rays,reference_rays,naive_rays");
  RenderSettings st;
  st.width = quick ? 64 : 120, st.height = quick ? 47 : 88, st.spp = 1, st.maxDepth = 10;
  struct Shape {
    double wall, lift;
  };
  std::vector<Shape> shapes = {{0.2, 0.01},  {0.02, 0.01}, {2e-3, 0.01}, {2e-4, 0.01}, {2e-5, 0.01},
                               {2e-6, 0.01}, {0.2, 1e-3},  {0.2, 1e-4},  {0.2, 0}};
  if (quick) shapes = {{0.2, 0.01}, {2e-4, 0.01}, {0.2, 0}};
  for (const Shape& g : shapes) {
    const std::string scene = "pen-glass:wall=" + fmt(g.wall) + ",lift=" + fmt(g.lift);
    const Rendered ref = doubleRobustReference(scene, st);
    for (OffsetMode mode : {OffsetMode::Bias, OffsetMode::Robust}) {
      RenderSettings s = st;
      s.offset = mode;
      const char* m = mode == OffsetMode::Bias ? "bias" : "robust";
      const Rendered naive = renderWith("naive", EngineOptions{}, scene, s);
      for (const std::string& e : engines) {
        const Rendered r = e == "naive" ? naive : renderWith(e, EngineOptions{}, scene, s);
        if (!r.ok || !naive.ok) {
          std::printf("%-36s %-16s %-7s skipped: %s\n", scene.c_str(), e.c_str(), m, (r.ok ? naive : r).error.c_str());
          continue;
        }
        const std::uint64_t bad = badPixels(r.r.image, ref.r.image), vsNaive = badPixels(r.r.image, naive.r.image);
        csv.row(scene, fmt(g.wall), fmt(g.lift), e, m, bad, fmt(double(bad) / double(r.r.image.pixelCount())), vsNaive,
                r.r.rays.total(), ref.r.rays.total(), naive.r.rays.total());
        std::printf("%-36s %-16s %-7s %8llu bad px, %6llu vs naive\n", scene.c_str(), e.c_str(), m,
                    (unsigned long long)bad, (unsigned long long)vsNaive);
      }
    }
  }
  csv.save();
}

}  // namespace
}  // namespace rtb

int main(int argc, char** argv) {
  CLI::App app("rtbench-stability: numerical stability at the extremes, and what specialization buys");
  std::string out, engineList = "all";
  bool quick = false;
  std::vector<std::string> only;
  app.add_option("--out", out, "Output folder for the CSVs")->required();
  app.add_option("--engines", engineList, "Comma-separated engines, or all");
  app.add_option("--only", only,
                 "Run only these studies: offsets depth convergence min_weight specialize watertight geometry");
  app.add_flag("--quick", quick, "Small sizes (for tests)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "rtbench-stability: error: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    std::vector<std::string> engines;
    std::stringstream ss(engineList);
    for (std::string e; std::getline(ss, e, ',');)
      for (const std::string& x : rtb::bench::expandEngineSpec(e)) engines.push_back(x);
    // A Vulkan engine without a usable device is skipped here, with the reason, once.
    std::vector<std::string> usable;
    for (const std::string& e : engines) {
      try {
        rtb::RenderSettings tiny;
        tiny.width = tiny.height = 2, tiny.maxDepth = 0;
        auto eng = rtb::bench::createEngine(e, rtb::EngineOptions{});
        const rtb::FlatScene flat = rtb::flatten(rtb::loadScene("still-life"));  // outlives the render
        eng->build(flat);
        eng->render(tiny, {});
        usable.push_back(e);
      } catch (const rtb::Error& err) {
        std::printf("engine %s skipped: %s\n", e.c_str(), err.what());
      }
    }
    std::filesystem::create_directories(out);
    auto want = [&](const char* s) { return only.empty() || std::find(only.begin(), only.end(), s) != only.end(); };
    if (want("offsets")) rtb::offsetsStudy(usable, out, quick);
    if (want("depth")) rtb::depthStudy(usable, out, quick);
    if (want("convergence")) rtb::convergenceStudy(usable, out, quick);
    if (want("min_weight")) rtb::minWeightStudy(usable, out, quick);
    if (want("specialize")) rtb::specializeStudy(usable, out, quick);
    if (want("watertight")) rtb::watertightStudy(out, quick);
    if (want("geometry")) rtb::geometryStudy(usable, out, quick);
    return 0;
  } catch (const rtb::Error& e) {
    std::fprintf(stderr, "rtbench-stability: error: %s\n", e.what());
    return 1;
  }
}
