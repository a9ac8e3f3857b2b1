#include "rtbench_run.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtb/render.h"
#include "rtb/scene_loaders.h"
#include "rtbench_engines.h"
#include "rtbench_gbench.h"
#include "rtbench_manifest.h"
#include "rtbench_output.h"
#include "rtbench_pilot.h"
#include "rtbench_point.h"
#include "rtbench_reference.h"
#include "rtbench_row.h"
#include "rtbench_table.h"

namespace rtb::bench {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The naive engine's point at the same settings: the agreement baseline of `p`.
SweepPoint naiveCounterpart(const SweepPoint& p) {
  SweepPoint n = p;
  n.engine = "naive";
  n.threads = normalizeThreads("naive", p.threads);
  return n;
}

class Harness {
 public:
  explicit Harness(const RunOptions& o) : m_opt(o), m_out(o.outDir) {}
  int run();
  void finishPoint(const std::string& benchmarkName, const std::vector<benchmark::BenchmarkReporter::Run>& runs);

 private:
  void resolvePoints();
  void hashScenes();
  void checkResume();
  void listPoints() const;
  void findTodo();
  void loadManifest();
  void saveManifest();
  void benchmarkPoint(benchmark::State& state, std::size_t index);
  void prepare(std::size_t index);
  void measure(std::size_t index);
  void useScene(const std::string& spec);
  Engine& engineFor(const std::string& spec, std::uint32_t threads, bool countRays, float minWeight = 0.0f);
  double predictSeconds(const std::string& engine, std::uint32_t threads, const RenderSettings& s,
                        float minWeight, std::string& how);
  const Image* referenceFor(std::size_t index);
  const Image* renderReference(const SweepPoint& p, PointState& st);
  const Image* naiveImageFor(const SweepPoint& p, PointState& st);
  bool isGpu(const std::string& engine) const { return findEngine(engine) && findEngine(engine)->gpu; }

  RunOptions m_opt;
  fs::path m_out;
  int m_lockFd = -1;  // held until the process exits
  std::string m_machine, m_commit, m_codeVersion;
  ResultTable m_table;
  json m_manifest;
  std::size_t m_runIndex = 0;
  std::vector<SweepPoint> m_points;
  std::vector<PointState> m_state;
  std::vector<std::size_t> m_todo;
  std::map<std::string, std::size_t> m_byName;
  std::vector<std::pair<std::string, std::string>> m_notes;  // (engine spec, note)
  std::map<std::string, std::string> m_sceneHashes;  // scene spec -> sceneContentHash; empty: did not load
  int m_ran = 0, m_skipped = 0, m_errors = 0;
  bool m_vulkanRecorded = false;
  std::optional<ImageWriter> m_images;
  std::string m_cpuModel;

  // The scene being measured, and what is built for it (released when the sweep moves on).
  std::string m_sceneSpec;
  std::optional<Scene> m_scene;
  FlatScene m_flat;
  SceneFeatures m_features;
  std::map<std::string, std::unique_ptr<Engine>> m_engines;
  ReferenceCache m_references{m_out, m_manifest};
  std::map<std::string, Image> m_naiveImages;  // by naive point key
  Pilots m_pilots;
};

void Harness::resolvePoints() {
  checkSceneSpecs(m_opt.sweeps);
  EngineResolver resolver;
  std::map<std::string, bool> vulkanUsable;
  resolver.expand = [&](const std::string& spec) {
    std::vector<std::string> out;
    for (const std::string& e : expandEngineSpec(spec)) {
      const EngineInfo* info = findEngine(e);
      if (!info->built) {
        const std::pair<std::string, std::string> note{e, "skipped, " + info->note};
        if (std::find(m_notes.begin(), m_notes.end(), note) == m_notes.end()) m_notes.push_back(note);
        continue;
      }
      if (info->gpu) {
        // A build with Vulkan on a machine without a ray-tracing device: skipped with the reason.
        if (!vulkanUsable.count(e)) {
          try {
            createEngine(e, 0, true);
            vulkanUsable[e] = true;
          } catch (const Error& err) {
            vulkanUsable[e] = false;
            m_notes.push_back({e, std::string("skipped, no usable device (") + err.what() + ")"});
          }
        }
        if (!vulkanUsable[e]) continue;
      }
      out.push_back(e);
    }
    return out;
  };
  resolver.normalizeThreads = normalizeThreads;
  m_points = expandSweeps(m_opt.sweeps, resolver);
  for (SweepPoint& p : m_points) {
    p.machine = m_machine;
    p.threadsMatter = findEngine(p.engine) && findEngine(p.engine)->usesThreads;
  }
  if (m_opt.shardKeys)
    std::erase_if(m_points, [&](const SweepPoint& p) { return !m_opt.shardKeys->count(p.settingsKey()); });
  m_state.assign(m_points.size(), PointState{});
  for (std::size_t i = 0; i < m_points.size(); ++i) m_byName[m_points[i].benchmarkName()] = i;
}

// Scenes by content: each scene of the sweep loaded once up front and hashed, so that rows of a
// scene file (or a mesh it names) since edited are told apart. One that does not load is left to
// its points, which record the error.
void Harness::hashScenes() {
  for (const SweepPoint& p : m_points) {
    if (m_sceneHashes.count(p.scene)) continue;
    try {
      const Scene scene = loadScene(p.scene);
      for (const std::string& w : scene.warnings) std::cerr << "rtbench: warning: " << w << "\n";
      m_sceneHashes[p.scene] = sceneContentHash(flatten(scene));
    } catch (const Error&) {
      m_sceneHashes[p.scene] = "";
    }
  }
}

// Nothing is silently reused: a row measured by another code version or on another machine, or
// a row of one of this sweep's points with other reference settings or scene content, refuses the
// run (one line naming what differs) unless --remeasure drops those rows to measure them again.
void Harness::checkResume() {
  std::map<std::string, std::size_t> bySettings;
  for (std::size_t i = 0; i < m_points.size(); ++i) bySettings[m_points[i].settingsKey()] = i;
  std::vector<std::string> stale, what;  // rows to refuse, and how they differ (each way once)
  for (const Row& row : m_table.rows()) {
    bool bad = false;
    auto mark = [&](const std::string& d) {
      if (std::find(what.begin(), what.end(), d) == what.end()) what.push_back(d);
      bad = true;
    };
    if (row.at("code_version") != m_codeVersion)
      mark("code version " + row.at("code_version") + " (this build: " + m_codeVersion + ")");
    if (row.at("machine") != m_machine) mark("machine " + row.at("machine") + " (this run: " + m_machine + ")");
    if (auto it = bySettings.find(settingsKeyOf(row.at("key"))); it != bySettings.end()) {
      const SweepPoint& p = m_points[it->second];
      if (referencePartOf(row.at("key")) != referencePartOf(p.key()))
        mark("reference settings " + referencePartOf(row.at("key")) + " (this run: " + referencePartOf(p.key()) + ")");
      const std::string& h = m_sceneHashes[p.scene];
      if (!h.empty() && row.at("scene_hash") != h)
        mark("scene content of " + p.scene + " " + row.at("scene_hash") + " (now: " + h + ")");
    }
    if (bad) stale.push_back(row.at("key"));
  }
  if (stale.empty()) return;
  std::string list;
  for (std::size_t i = 0; i < what.size() && i < 3; ++i) list += (i ? "; " : "") + what[i];
  if (what.size() > 3) list += "; and " + std::to_string(what.size() - 3) + " more";
  const std::string table = (m_out / kTableFile).string();
  if (!m_opt.remeasure)
    throw Error(table + ": " + std::to_string(stale.size()) + " row(s) measured with other settings: " + list +
                "; add --remeasure to measure them again (rows of points not in this sweep are dropped), or use "
                "another --out");
  for (const std::string& key : stale) m_table.erase(key);
  std::cerr << "rtbench: --remeasure: dropped " << stale.size() << " row(s) of " << list
            << "; this sweep's points among them are measured again\n";
}

void Harness::findTodo() {
  for (std::size_t i = 0; i < m_points.size(); ++i) {
    const Row* row = m_table.find(m_points[i].key());
    if (!row || row->at("status") != "ok") m_todo.push_back(i);
  }
}

void Harness::listPoints() const {
  for (const auto& [spec, n] : m_notes) std::cout << "note: " << spec << ": " << n << "\n";
  std::size_t done = 0;
  for (std::size_t i = 0; i < m_points.size(); ++i) {
    const Row* row = m_table.find(m_points[i].key());
    // A row of another code version is no result of this build: a run would refuse or re-measure it.
    const std::string status = !row ? "todo" : row->at("code_version") != m_codeVersion ? "stale" : row->at("status");
    done += status == "ok";
    std::cout << (status == "ok"        ? "done    "
                  : status == "skipped" ? "skipped "
                  : status == "error"   ? "error   "
                  : status == "stale"   ? "stale   "
                                        : "todo    ")
              << m_points[i].benchmarkName() << "\n";
  }
  std::cout << m_points.size() << " points, " << done << " done, " << m_points.size() - done << " to run\n";
}

void Harness::loadManifest() {
  const fs::path path = m_out / kManifestFile;
  std::error_code ec;
  if (fs::exists(path, ec)) {
    try {
      m_manifest = json::parse(readRegularFile(path.string(), std::uint64_t(1) << 30));
    } catch (const json::parse_error&) {
      throw Error(path.string() + ": not valid JSON; move it away to start a new manifest");
    }
    // Valid JSON of the wrong shape is refused up front (a wrongly typed field would otherwise
    // abort every later run on a JSON type error).
    const std::string away = "; move it away to start a new manifest";
    if (!m_manifest.is_object()) throw Error(path.string() + ": expected a JSON object, found " + m_manifest.type_name() + away);
    for (const auto& [field, array] : std::initializer_list<std::pair<const char*, bool>>{
             {"runs", true}, {"engines", false}, {"references", false}, {"scenes", false}, {"host", false},
             {"build", false}, {"libraries", false}, {"gpu", false}}) {
      if (!m_manifest.contains(field)) continue;
      const json& v = m_manifest[field];
      if (array ? !v.is_array() : !v.is_object())
        throw Error(path.string() + ": \"" + field + "\" should be " + (array ? "a list" : "an object") + ", is " +
                    v.type_name() + away);
      for (const auto& [k, e] : v.items())
        if (std::string(field) != "host" && std::string(field) != "build" && std::string(field) != "libraries" &&
            std::string(field) != "gpu" && !e.is_object())
          throw Error(path.string() + ": \"" + field + "\" entry " + k + " should be an object, is " + e.type_name() + away);
    }
  }
  if (!m_manifest.is_object()) m_manifest = json::object();
  const json hb = json::parse(hostAndBuildJson());
  for (const auto& [k, v] : hb.items()) m_manifest[k] = v;
  // The build of this run (code version as the harness keys on it); one commit per run, in "runs".
  m_manifest["build"]["commit"] = m_commit;
  m_manifest["build"]["code_version"] = m_codeVersion;
  m_manifest.erase("git_commit");
  m_manifest["machine"] = m_machine;
  m_manifest["generator"] = "rtbench";
  if (!m_manifest.contains("created")) m_manifest["created"] = utcNow();
  m_manifest["updated"] = utcNow();
  json engines = m_manifest.value("engines", json::object());
  for (const EngineInfo& e : knownEngines()) {
    json& j = engines[e.spec];
    j["built"] = e.built;
    if (!e.note.empty()) j["note"] = e.note;
  }
  for (const auto& [spec, n] : m_notes) engines[spec]["note"] = n;
  m_manifest["engines"] = engines;
  if (!m_manifest.contains("references")) m_manifest["references"] = json::object();
  if (!m_manifest.contains("scenes")) m_manifest["scenes"] = json::object();
  if (!m_manifest.contains("runs")) m_manifest["runs"] = json::array();
  json run = {{"started", utcNow()}, {"commit", m_commit}, {"code_version", m_codeVersion}, {"machine", m_machine},
              {"command", m_opt.commandLine}, {"points", m_points.size()},
              {"to_run", m_todo.size()}, {"repetitions", m_opt.repetitions}, {"min_time_s", m_opt.minTime},
              {"max_seconds_per_point", m_opt.maxSecondsPerPoint}, {"complete", false}};
  if (const char* checkout = std::getenv("RTB_GIT_COMMIT"); checkout && *checkout && checkout != m_commit)
    run["checkout_commit"] = checkout;  // scripts/reproduce.sh's view of the tree, when it is not the build's
  if (m_opt.remeasure) run["remeasure"] = true;
  m_manifest["runs"].push_back(run);
  m_runIndex = m_manifest["runs"].size() - 1;
  saveManifest();
}

void Harness::saveManifest() {
  m_manifest["updated"] = utcNow();
  writeFileAtomic((m_out / kManifestFile).string(), m_manifest.dump(2) + "\n");
}

void Harness::useScene(const std::string& spec) {
  if (m_scene && m_sceneSpec == spec) return;
  m_engines.clear();
  m_references.forget();
  m_naiveImages.clear();
  m_pilots.forget();
  m_scene.reset();
  m_scene = loadScene(spec);
  m_sceneSpec = spec;
  m_flat = flatten(*m_scene);
  m_features = analyzeScene(*m_scene);
  m_manifest["scenes"][spec] = {{"triangles", m_features.triangles}, {"features", m_features.describe()}};
}

Engine& Harness::engineFor(const std::string& spec, std::uint32_t threads, bool countRays, float minWeight) {
  const std::string key = spec + "|" + std::to_string(threads) + (countRays ? "|count" : "|timed") + "|" +
                          csvNumber(minWeight, 9);
  auto it = m_engines.find(key);
  if (it == m_engines.end()) {
    std::unique_ptr<Engine> e = createEngine(spec, threads, countRays, minWeight);
    e->build(m_flat);
    it = m_engines.emplace(key, std::move(e)).first;
  }
  return *it->second;
}

double Harness::predictSeconds(const std::string& engine, std::uint32_t threads, const RenderSettings& s,
                               float minWeight, std::string& how) {
  return m_pilots.predict(engine, threads, isGpu(engine), s, minWeight, m_opt.maxSecondsPerPoint,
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
    for (const char* e : {"vulkan", "embree", "naive"}) {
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
  std::cerr << "rtbench: rendering the reference for " << p.scene << " (" << rs.width << "x" << rs.height
            << ", spp " << rs.spp << ", depth " << rs.maxDepth << ", min weight " << p.referenceMinWeight
            << ") with " << engine << "\n";
  const RenderResult r = engineFor(engine, 0, !isGpu(engine), p.referenceMinWeight).render(rs, {});
  json record = {{"scene", p.scene}, {"scene_hash", m_sceneHashes[p.scene]}, {"code_version", m_codeVersion},
                 {"commit", m_commit}, {"engine", r.engine}, {"device", r.device}, {"width", rs.width},
                 {"height", rs.height}, {"spp", rs.spp}, {"max_depth", rs.maxDepth}, {"offset", offsetName(rs.offset)},
                 {"bias", rs.bias}, {"seed", rs.seed},
                 {"seed_from", "referenceSeed(" + std::to_string(p.seed) + "): an independent sample stream"},
                 {"min_weight", p.referenceMinWeight}, {"checksum", imageChecksum(r.image)},
                 {"render_seconds", r.renderSeconds},
                 {"rays_total", r.rays.total()}, {"nonfinite_pixels", r.image.nonFiniteCount()},
                 {"rendered", utcNow()}, {"last_used", utcNow()}};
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
  const fs::path file = m_out / rel;
  std::string problem;
  Image stored;
  if (rel.empty()) {
    problem = "was not written (--no-images)";
  } else if (!fs::exists(file)) {
    problem = "is missing";
  } else if (!readImageMatching(file, row->at("image_checksum"), stored)) {
    problem = "does not match its recorded checksum (changed since it was recorded)";
  }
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

void Harness::prepare(std::size_t index) {
  const SweepPoint& p = m_points[index];
  PointState& st = m_state[index];
  st.prepared = true;
  st.settings = p.settings();
  useScene(p.scene);
  st.triangles = m_features.triangles;
  const bool gpu = isGpu(p.engine);
  Engine& engine = engineFor(p.engine, p.threads, !gpu);
  referenceFor(index);

  // Without a budget there is nothing to predict: every point runs, with a full warm-up.
  bool fullWarmUp = true;
  if (m_opt.maxSecondsPerPoint > 0) {
    std::string how;
    st.predictedSeconds = predictSeconds(p.engine, p.threads, st.settings, 0.0f, how);
    const BudgetVerdict budget = checkBudget(st.predictedSeconds, how, m_opt.repetitions, gpu, m_opt.maxSecondsPerPoint);
    fullWarmUp = budget.fullWarmUp;
    if (!budget.skipped.empty()) {
      st.skipped = true;
      st.failure = budget.skipped;
      return;
    }
  }
  // Warm-up outside the timed loop (caches, pages, GPU pipelines). A render predicted to be long is
  // warm enough after its pilot.
  if (fullWarmUp) {
    const RenderResult r = engine.render(st.settings, {});
    if (!gpu) st.rays = r.rays, st.raysKnown = true;
  }
  if (gpu) {
    // Timed GPU renders run without ray counters; one counted render gives the (deterministic) counts.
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
    if (row && st.raysKnown) {
      const bool same = row->at("rays_primary") == std::to_string(st.rays.primary) &&
                        row->at("rays_reflection") == std::to_string(st.rays.reflection) &&
                        row->at("rays_refraction") == std::to_string(st.rays.refraction) &&
                        row->at("rays_shadow") == std::to_string(st.rays.shadow);
      st.naiveRaysMatch = same ? "yes" : "no";
    }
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

void Harness::finishPoint(const std::string& name, const std::vector<benchmark::BenchmarkReporter::Run>& runs) {
  const auto it = m_byName.find(name);
  RTB_CHECK(it != m_byName.end());
  const std::size_t index = it->second;
  const SweepPoint& p = m_points[index];
  const PointState& st = m_state[index];

  const RowContext context{m_machine, m_commit, m_codeVersion, m_sceneHashes[p.scene], m_cpuModel, isGpu(p.engine), utcNow()};
  const Row row = pointRow(p, st, context, runs);
  if (row.at("status") == "skipped") {
    ++m_skipped;
  } else if (row.at("status") == "error") {
    ++m_errors;
  } else {
    ++m_ran;
    if (isGpu(p.engine) && !m_vulkanRecorded) {
      m_vulkanRecorded = true;
      json gpu = json::parse(vulkaninfoSummaryJson());
      gpu["engine_device"] = st.device;
      gpu["engine"] = st.engineName;
      m_manifest["gpu"] = gpu;
    }
    if (!st.engineName.empty()) {
      m_manifest["engines"][p.engine]["device"] = st.device;
      m_manifest["engines"][p.engine]["engine_name"] = st.engineName;
    }
  }
  m_table.upsert(row);
  m_table.save((m_out / kTableFile).string());
  m_manifest["runs"][m_runIndex]["recorded"] = m_ran + m_skipped + m_errors;
  saveManifest();
  if (m_opt.pauseAfterPointMs > 0) std::this_thread::sleep_for(std::chrono::milliseconds(m_opt.pauseAfterPointMs));
}

int Harness::run() {
  if (m_out.empty()) throw Error("--out: empty folder name");
  const HostInfo host = hostInfo();
  m_machine = m_opt.machine.empty() ? host.hostname : m_opt.machine;
  m_commit = buildCommit();
  m_codeVersion = m_opt.codeVersion.empty() ? builtCodeVersion() : m_opt.codeVersion;
  m_cpuModel = host.cpuModel;
  m_images.emplace(m_out, imageFormatSupported("x.exr") && imageFormatSupported("x.png"), m_opt.heatmapMax);
  parseGbenchFlags(m_opt.benchmarkFlags);  // a bad --benchmark_format is refused before any work
  if (m_opt.list) {
    m_table.load((m_out / kTableFile).string());
    resolvePoints();
    listPoints();
    return 0;
  }
  createOutputFolders(m_out);
  if (!m_opt.waitBeforeLock.empty()) {
    writeFileAtomic(m_opt.waitBeforeLock + ".waiting", "");
    while (!fs::exists(m_opt.waitBeforeLock)) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // The lock comes before the table is read: a run that read it first could write a stale copy
  // over the rows of a run that held the lock meanwhile.
  m_lockFd = lockOutputFolder(m_out);
  m_table.load((m_out / kTableFile).string());
  resolvePoints();
  hashScenes();
  checkResume();
  findTodo();
  for (const auto& [spec, n] : m_notes) std::cerr << "rtbench: " << spec << ": " << n << "\n";
  if (const int stale = removeStaleTempFiles(m_out))
    std::cerr << "rtbench: removed " << stale << " temp file(s) of an interrupted run\n";
  installInterruptHandlers(m_out / kTableFile);
  loadManifest();
  std::cerr << "rtbench: " << m_points.size() << " points, " << m_points.size() - m_todo.size()
            << " already recorded in " << (m_out / kTableFile).string() << ", " << m_todo.size() << " to run\n";

  if (!m_todo.empty()) {
    const std::string stamp = [] {
      std::string s = utcNow();
      s.erase(std::remove(s.begin(), s.end(), ':'), s.end());
      return s;
    }();
    // One JSON per run, named by its start and its index in the manifest, never overwritten.
    const std::string rel = "gbench/benchmark-" + stamp + "-run" + std::to_string(m_runIndex) + ".json";
    const GbenchFlags flags = parseGbenchFlags(m_opt.benchmarkFlags);
    std::vector<std::string> args = {"rtbench"};
    for (const std::string& f : m_opt.benchmarkFlags) args.push_back(f);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    int argc = int(argv.size());
    argv.push_back(nullptr);
    benchmark::Initialize(&argc, argv.data());
    if (benchmark::ReportUnrecognizedArguments(argc, argv.data())) return 1;
    benchmark::AddCustomContext("machine", m_machine);
    benchmark::AddCustomContext("git_commit", m_commit);
    benchmark::AddCustomContext("code_version", m_codeVersion);
    for (std::size_t index : m_todo) {
      const SweepPoint& p = m_points[index];
      auto* b = benchmark::RegisterBenchmark(p.benchmarkName().c_str(),
                                             [this, index](benchmark::State& s) { benchmarkPoint(s, index); });
      // Microseconds: compare.py prints whole numbers of the unit, and renders of a few ms are common.
      b->Unit(benchmark::kMicrosecond)->Repetitions(m_opt.repetitions)->UseManualTime();
      if (m_opt.minTime > 0) b->MinTime(m_opt.minTime);
      else b->Iterations(1);
    }
    m_manifest["runs"][m_runIndex]["benchmark_json"] = rel;
    if (!flags.out.empty()) m_manifest["runs"][m_runIndex]["benchmark_out"] = fs::absolute(flags.out).lexically_normal().string();
    saveManifest();
    RtbenchReporter reporter(flags, (m_out / rel).string(), [this](const std::vector<benchmark::BenchmarkReporter::Run>& runs) {
      finishPoint(runs.front().run_name.function_name, runs);
    });
    benchmark::RunSpecifiedBenchmarks(&reporter);
    benchmark::Shutdown();
    std::error_code ec;
    if (!flags.out.empty() && !fs::is_regular_file(flags.out, ec)) m_manifest["runs"][m_runIndex].erase("benchmark_out");
  }
  m_manifest["runs"][m_runIndex]["finished"] = utcNow();
  m_manifest["runs"][m_runIndex]["ran"] = m_ran;
  m_manifest["runs"][m_runIndex]["skipped"] = m_skipped;
  m_manifest["runs"][m_runIndex]["errors"] = m_errors;
  m_manifest["runs"][m_runIndex]["complete"] = true;
  saveManifest();
  std::cerr << "rtbench: measured " << m_ran << ", skipped by budget " << m_skipped << ", failed " << m_errors
            << "; results in " << (m_out / kTableFile).string() << "\n";
  return m_errors ? 1 : 0;
}

}  // namespace

int runSweep(const RunOptions& options) {
  try {
    Harness h(options);
    return h.run();
  } catch (const Error& e) {
    std::cerr << "rtbench: " << e.what() << "\n";
    return 1;
  } catch (const json::exception& e) {
    std::cerr << "rtbench: " << kManifestFile << " or a reference record: " << e.what() << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "rtbench: out of memory\n";
    return 1;
  } catch (const std::exception& e) {  // e.g. std::filesystem::filesystem_error: still one line
    std::cerr << "rtbench: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace rtb::bench
