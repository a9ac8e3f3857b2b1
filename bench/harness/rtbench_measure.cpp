// One point's measurement: its scene and engines, the reference and naive images it is compared
// with, its budget and warm-up, the timed renders and what is computed from their image.
#include <cstdlib>
#include <iostream>
#include <string>

#include "rtb/error.h"
#include "rtbench_harness.h"
#include "rtbench_row.h"
#include "rtbench_sweep.h"

namespace rtb::bench {

namespace fs = std::filesystem;
using nlohmann::json;

void Harness::useScene(const std::string& spec) {
  if (m_scene.holds(spec)) return;
  m_references.forget();
  m_naiveImages.clear();
  m_scene.load(spec);
  const SceneFeatures& f = m_scene.features();
  m_manifest["scenes"][spec] = {{"triangles", f.triangles}, {"features", f.describe()}};
}

// One engine per configuration: timed renders and the one that counts a GPU's rays differ only in
// this setting.
Engine& Harness::engineFor(const std::string& spec, std::uint32_t threads, bool countRays, float minWeight) {
  Engine& e = m_scene.engine(spec, threads, minWeight);
  e.setCountRays(countRays);
  return e;
}

double Harness::predictSeconds(const std::string& engine, std::uint32_t threads, const RenderSettings& s,
                               float minWeight, std::string& how) {
  return m_pilots[m_scene.spec()].predict(
      engine, threads, isGpu(engine), m_scene.features().dielectric, s, minWeight, m_opt.maxSecondsPerPoint,
      [&]() -> Engine& { return engineFor(engine, threads, !isGpu(engine), minWeight); }, how);
}

// The reference of a point: from memory, from the cache folder, or rendered now.
const Image* Harness::referenceFor(std::size_t index) {
  const SweepPoint& p = m_points[index];
  PointState& st = m_state[index];
  if (!p.reference) return nullptr;
  st.referenceHash = referenceHash(p.scene, m_sceneHashes[p.scene], m_codeVersion, *p.reference, p.referenceMinWeight);
  st.referenceSettings = *p.reference;
  if (const Image* cached = m_references.find(st.referenceHash, p.scene, st.referenceEngine)) return cached;
  return renderReference(p, st);
}

// Rendered by the point's reference engine, or by the fastest engine of this build (chosen by pilot
// renders at the reference settings).
const Image* Harness::renderReference(const SweepPoint& p, PointState& st) {
  const RenderSettings& rs = *p.reference;
  std::string engine = p.referenceEngine;
  json candidates = json::object();
  if (engine == "auto") {
    double best = 0;
    engine.clear();
    for (const std::string& e : defaultEngineSet()) {
      if (!findEngine(e)->built) continue;
      try {
        std::string how;
        const double t = predictSeconds(e, 0, rs, p.referenceMinWeight, how);
        candidates[e] = t;
        if (engine.empty() || t < best) engine = e, best = t;
      } catch (const Error& err) {
        candidates[e] = std::string("unavailable: ") + err.what();
      }
    }
    if (engine.empty()) throw Error("no engine could render the reference for " + p.scene);
  }
  std::cerr << "rtbench: rendering the reference for " << p.scene << " (" << rs.width << "x" << rs.height << ", spp "
            << rs.spp << ", depth " << rs.maxDepth << ", min weight " << p.referenceMinWeight << ") with " << engine
            << "\n";
  const RenderResult r = engineFor(engine, 0, !isGpu(engine), p.referenceMinWeight).render(rs, {});
  json record = referenceRecord(p, r, m_sceneHashes[p.scene], m_codeVersion, m_commit);
  if (!candidates.empty()) record["pilot_predicted_seconds"] = candidates;
  const Image& image = m_references.store(st.referenceHash, r.image, std::move(record), m_images->haveOiio());
  saveManifest();
  st.referenceEngine = r.engine;
  return &image;
}

// The naive engine's image at p's settings: from memory, or the naive row's file when it matches
// the checksum recorded with it; a missing or altered file is rendered again (and rewritten), and
// p's row says so.
const Image* Harness::naiveImageFor(const SweepPoint& p, PointState& st) {
  const SweepPoint n = naiveCounterpart(p);
  const std::string key = n.key();
  if (auto it = m_naiveImages.find(key); it != m_naiveImages.end()) return &it->second;
  const Row* row = m_table.find(key);
  if (!row || row->at("status") != "ok") return nullptr;
  const std::string rel = row->at("image");
  // The CSV is untrusted: a path leading out of the folder is not read.
  fs::path file;
  std::error_code ec;
  std::string problem =
      rel.empty() ? "was not written (--no-images)" : pathInsideProblem(fs::canonical(m_out, ec), rel, file);
  Image stored;
  if (problem.empty() && !fs::exists(file))
    problem = "is missing";
  else if (problem.empty() && !readImageMatching(file, row->at("image_checksum"), stored))
    problem = "does not match its recorded checksum (changed since it was recorded)";
  if (problem.empty()) return &(m_naiveImages[key] = std::move(stored));

  std::cerr << "rtbench: naive image " << (rel.empty() ? key : rel) << " " << problem << "; rendering it again\n";
  st.naiveNote = "naive image rendered again: it " + problem;
  RenderResult r = engineFor(n.engine, n.threads, true).render(n.settings(), {});
  if (!rel.empty() && m_opt.writeImages) {
    Row fixed = *row;
    fixed["image"] = m_images->writeRender(r.image, n, r);
    fixed["image_checksum"] = fileChecksum((m_out / fixed["image"]).string());
    m_table.upsert(fixed);
  }
  return &(m_naiveImages[key] = std::move(r.image));
}

// The one budget rule of prepare, stillSkipped and predictSweep: an engine the registry times by
// crops (single-threaded) may fit the budget as concurrent crops where whole renders do not.
CropPlan Harness::planBudget(const std::string& engine, double predicted, const std::string& how) const {
  const EngineInfo* e = findEngine(engine);
  const bool byCrops = e && e->variant && e->variant->byCrops;
  return planCrops(checkBudget(predicted, how, m_opt.repetitions, isGpu(engine), m_opt.maxSecondsPerPoint), predicted,
                   how, m_opt.repetitions, byCrops, cropCount(m_opt.crops), m_opt.forceCrops, m_opt.maxSecondsPerPoint);
}

void Harness::prepare(std::size_t index) {
  const SweepPoint& p = m_points[index];
  PointState& st = m_state[index];
  st.prepared = true;
  st.settings = p.settings();
  useScene(p.scene);
  st.triangles = m_scene.features().triangles;
  const bool gpu = isGpu(p.engine);
  engineFor(p.engine, p.threads, !gpu);  // built before the reference's engines, as the sweep orders them
  referenceFor(index);

  // Without a budget there is nothing to predict: every point runs, with a full warm-up.
  bool fullWarmUp = true;
  if (m_opt.maxSecondsPerPoint > 0) {
    std::string how;
    st.predictedSeconds = predictSeconds(p.engine, p.threads, st.settings, 0.0f, how);
    const CropPlan plan = planBudget(p.engine, st.predictedSeconds, how);
    fullWarmUp = plan.budget.fullWarmUp;
    st.crops = plan.crops;
    if (!plan.budget.skipped.empty()) {
      st.skipped = true;
      st.failure = plan.budget.skipped;
      return;
    }
  } else if (m_opt.forceCrops && findEngine(p.engine)->variant->byCrops) {
    st.crops = cropCount(m_opt.crops);
  }
  // Warmed once per engine configuration (the search's batches), by a 1-spp render: its threads,
  // caches and pages stay warm for the points after the first; the timed renders count the rays.
  if (m_opt.warmUpOnce && !gpu) {
    if (m_warmed.insert(p.engine + "|" + std::to_string(p.threads)).second) {
      RenderSettings one = st.settings;
      one.spp = 1;
      engineFor(p.engine, p.threads, true).render(one, {});
    }
    fullWarmUp = false;
  }
  // Warm-up outside the timed loop (caches, pages, GPU pipelines). A render predicted to be long is
  // warm enough after its pilot.
  if (fullWarmUp) {
    const RenderResult r = engineFor(p.engine, p.threads, !gpu).render(st.settings, {});
    if (!gpu) st.rays = r.rays, st.raysKnown = true;
  }
  if (gpu) {
    // Timed GPU renders run without ray counters; one counted render of the same engine gives the
    // (deterministic) counts.
    const RenderResult r = engineFor(p.engine, p.threads, true).render(st.settings, {});
    st.rays = r.rays, st.raysKnown = true;
  }
}

void Harness::measure(std::size_t index) {
  const SweepPoint& p = m_points[index];
  PointState& st = m_state[index];
  st.measured = true;
  st.nonFinite = st.image.nonFiniteCount();
  const std::string stem = p.fileStem();
  if (m_opt.writeImages) {
    RenderResult run;
    run.engine = st.engineName, run.device = st.device, run.threads = st.threadsUsed;
    st.imagePath = m_images->writeRender(st.image, p, run);
    st.imageChecksum = fileChecksum((m_out / st.imagePath).string());
  }
  if (const Image* ref = referenceFor(index)) {
    st.vsReference = measureError(*ref, st.image);
    if (m_opt.writeImages) st.heatmapRefPath = m_images->writeHeatmap(*ref, st.image, stem + "_vs_ref");
  }
  if (p.engine == "naive") {
    m_naiveImages[p.key()] = st.image;
  } else if (const Image* naive = naiveImageFor(p, st)) {
    st.vsNaive = measureError(*naive, st.image);
    if (m_opt.writeImages) st.heatmapNaivePath = m_images->writeHeatmap(*naive, st.image, stem + "_vs_naive");
    const Row* row = m_table.find(naiveCounterpart(p).key());
    if (row && st.raysKnown) st.naiveRaysMatch = sameRays(*row, st.rays) ? "yes" : "no";
  }
}

void Harness::benchmarkPoint(benchmark::State& state, std::size_t index) {
  const SweepPoint& p = m_points[index];
  PointState& st = m_state[index];
  if (!st.prepared) {
    try {
      prepare(index);
    } catch (const Error& e) {
      st.failure = e.what();
    } catch (const std::bad_alloc&) {
      st.failure = "out of memory";
    }
  }
  if (!st.failure.empty()) {
    state.SkipWithError(st.failure.c_str());
    return;
  }
  const bool gpu = isGpu(p.engine);
  Engine& engine = engineFor(p.engine, p.threads, !gpu);
  const TimedRenders sums = timeRenders(state, engine, gpu, st);
  if (state.error_occurred()) return;
  if (!st.measured) {
    try {
      measure(index);
    } catch (const Error& e) {
      st.failure = e.what();
      state.SkipWithError(st.failure.c_str());
      return;
    }
  }
  publishCounters(state, st, sums);
}

void Harness::remeasureBusy(RtbenchReporter& reporter, bool gbenchOut) {
  if (m_busy.empty()) return;
  if (!m_opt.remeasureBusy || gbenchOut) {
    std::cerr << "rtbench: " << m_busy.size()
              << " point(s) measured while the machine was busy (column busy); not measured again ("
              << (gbenchOut ? "--benchmark_out would keep only the second pass" : "--no-busy-remeasure") << ")\n";
    return;
  }
  std::vector<std::size_t> again;
  std::string over;
  for (std::size_t index : m_busy) {
    const Row* row = m_table.find(m_points[index].key());
    const double seconds = m_opt.repetitions * std::atof(row->at("time_ms_mean").c_str()) / 1000;
    if (m_opt.maxSecondsPerPoint > 0 && seconds > m_opt.maxSecondsPerPoint)
      over += (over.empty() ? "" : ", ") + m_points[index].key();
    else
      again.push_back(index);
  }
  std::cerr << "rtbench: " << m_busy.size() << " point(s) measured while the machine was busy; " << again.size()
            << " measured once more, their new rows replacing the old"
            << (over.empty() ? std::string() : "; not again (over the per-point budget): " + over) << "\n";
  if (again.empty()) return;
  benchmark::ClearRegisteredBenchmarks();
  for (std::size_t index : again) {
    // From the start (scene, warm-up, errors): the sweep has moved on to other scenes and engines.
    // The row keeps what its first measurement found about the files (the naive image rendered again).
    const BusyVerdict was = busyVerdict(m_state[index], isGpu(m_points[index].engine));
    std::cerr << "rtbench: measuring " << m_points[index].benchmarkName() << " again"
              << (was.why.empty() ? std::string() : " (" + was.why + ")") << "\n";
    const std::string naiveNote = m_state[index].naiveNote;
    m_state[index] = PointState{};
    m_state[index].naiveNote = naiveNote;
    registerPoint(m_points[index].benchmarkName(), m_opt.repetitions, m_opt.minTime,
                  [this, index](benchmark::State& s) { benchmarkPoint(s, index); });
  }
  m_remeasuring = true;
  benchmark::RunSpecifiedBenchmarks(&reporter, gbenchFilter());
  m_remeasuring = false;
}

}  // namespace rtb::bench
