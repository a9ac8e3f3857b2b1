#include "rtbench_run.h"

#include <algorithm>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include "flip.h"
#include "rtb/cost_estimate.h"
#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtb/render.h"
#include "rtb/scene_loaders.h"
#include "rtbench_engines.h"
#include "rtbench_manifest.h"
#include "rtbench_table.h"

namespace rtb::bench {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// SIGINT and SIGTERM end the sweep at once, like SIGKILL would: every recorded point is already in
// the CSV (written by temp file and rename), so there is nothing to flush; the handler only says so.
char g_interruptMessage[512] = "rtbench: interrupted\n";
extern "C" void onInterrupt(int sig) {
  const ssize_t n = ::write(2, g_interruptMessage, std::strlen(g_interruptMessage));
  (void)n;
  ::_exit(128 + sig);
}

void installInterruptHandlers(const fs::path& table) {
  std::snprintf(g_interruptMessage, sizeof g_interruptMessage,
                "\nrtbench: interrupted; finished points are in %s; run the same command again to continue\n",
                table.c_str());
  struct sigaction sa {};
  sa.sa_handler = onInterrupt;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

// One rtbench per output folder: an advisory lock held for the process's life (the kernel drops it
// when the process dies, however it dies).
int lockOutputFolder(const fs::path& out) {
  const fs::path lock = out / ".rtbench.lock";
  const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(lock.string() + ": cannot create the lock file: " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    throw Error(out.string() + ": another rtbench is writing this folder; wait for it or choose another --out");
  }
  return fd;
}

// The output folder and its subfolders (created by run(), swept by removeStaleTempFiles).
constexpr const char* kOutputFolders[] = {"", "images", "heatmaps", "reference", "gbench"};

// Temp files of writes cut off by a kill (".NAME.tmpN" beside their target, Google Benchmark's
// ".partial" JSON): never results, removed before the sweep goes on. Safe under the folder lock.
int removeStaleTempFiles(const fs::path& out) {
  int removed = 0;
  for (const char* d : kOutputFolders) {
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(out / d, ec)) {
      const std::string name = e.path().filename().string();
      const bool temp = (name.size() > 1 && name[0] == '.' && name.find(".tmp") != std::string::npos) ||
                        (name.size() > 8 && name.ends_with(".partial"));
      if (temp && e.is_regular_file() && fs::remove(e.path(), ec)) ++removed;
    }
  }
  return removed;
}

std::string num(double v, int digits = 6) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// Errors of one image against another: the metrics module's statistics plus FLIP.
struct ErrorSet {
  bool valid = false;
  ImageDiff diff;
  double flip = 0;
};

ErrorSet measureError(const Image& reference, const Image& test) {
  ErrorSet e;
  e.diff = compareImages(reference, test);
  e.flip = flipMean(reference, test);
  e.valid = true;
  return e;
}

void putErrors(Row& row, const std::string& prefix, const ErrorSet& e) {
  if (!e.valid) return;
  row[prefix + "_rmse"] = num(e.diff.rmse, 8);
  row[prefix + "_psnr"] = num(e.diff.psnr, 8);
  row[prefix + "_max_abs"] = num(e.diff.maxAbs, 8);
  row[prefix + "_mean_abs"] = num(e.diff.meanAbs, 8);
  row[prefix + "_flip"] = num(e.flip, 8);
}

// Google Benchmark's JSON has no spelling for infinity: only finite counters are published there
// (the CSV keeps "inf").
void putCounter(benchmark::State& state, const std::string& name, double v,
                benchmark::Counter::Flags flags = benchmark::Counter::kDefaults) {
  if (std::isfinite(v)) state.counters[name] = benchmark::Counter(v, flags);
}

// Per-point state, kept across the calls Google Benchmark makes for one point (iteration-count
// probing and repetitions).
struct PointState {
  bool prepared = false;
  bool skipped = false;     // by the time budget
  std::string failure;      // skip or error message
  double predictedSeconds = -1;
  RenderSettings settings;
  std::size_t triangles = 0;
  double buildSeconds = 0;
  RayCounts rays;
  bool raysKnown = false;
  bool raysStable = true;   // every render traced the same rays
  std::string engineName, device;
  std::uint32_t threadsUsed = 0;
  Image image;              // the latest render
  bool measured = false;    // errors computed and images written
  ErrorSet vsReference, vsNaive;
  std::string referenceHash, referenceEngine;
  RenderSettings referenceSettings;
  std::string naiveRaysMatch;
  std::string naiveNote;    // why the naive image was rendered again, if it was
  std::size_t nonFinite = 0;
  std::string imagePath, imageChecksum, heatmapRefPath, heatmapNaivePath;
};

// The naive engine's point at the same settings: the agreement baseline of `p`.
SweepPoint naiveCounterpart(const SweepPoint& p) {
  SweepPoint n = p;
  n.engine = "naive";
  n.threads = normalizeThreads("naive", p.threads);
  return n;
}

class Harness;

// Forwards everything to the console and hands each finished point (all its repetitions, which
// Google Benchmark reports together) to the harness, which records it at once.
class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  explicit RecordingReporter(Harness& h) : m_harness(h) {}
  void ReportRuns(const std::vector<Run>& runs) override;

 private:
  Harness& m_harness;
};

class Harness {
 public:
  explicit Harness(const RunOptions& o) : m_opt(o) {}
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
  const Image* naiveImageFor(const SweepPoint& p, PointState& st);
  std::string writeRender(const Image& image, const std::string& stem);
  std::string writeHeatmap(const Image& a, const Image& b, const std::string& stem);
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
  bool m_haveOiio = false;
  std::string m_cpuModel;

  // The scene being measured, and what is built for it (released when the sweep moves on).
  std::string m_sceneSpec;
  std::optional<Scene> m_scene;
  FlatScene m_flat;
  SceneFeatures m_features;
  std::map<std::string, std::unique_ptr<Engine>> m_engines;
  std::map<std::string, Image> m_references;  // by hash
  std::map<std::string, Image> m_naiveImages;  // by naive point key
  std::map<std::string, PilotSeries> m_pilots;  // by engine configuration and pilot size
};

void RecordingReporter::ReportRuns(const std::vector<Run>& runs) {
  ConsoleReporter::ReportRuns(runs);
  std::vector<Run> iterations;
  for (const Run& r : runs)
    if (r.run_type == Run::RT_Iteration) iterations.push_back(r);
  if (!iterations.empty()) m_harness.finishPoint(iterations.front().run_name.function_name, iterations);
}

void Harness::resolvePoints() {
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
  for (SweepPoint& p : m_points) p.machine = m_machine;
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
      m_sceneHashes[p.scene] = sceneContentHash(flatten(loadScene(p.scene)));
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
  m_references.clear();
  m_naiveImages.clear();
  m_pilots.clear();
  m_scene.reset();
  m_scene = loadScene(spec);
  m_sceneSpec = spec;
  m_flat = flatten(*m_scene);
  m_features = analyzeScene(*m_scene);
  m_manifest["scenes"][spec] = {{"triangles", m_features.triangles}, {"features", m_features.describe()}};
}

Engine& Harness::engineFor(const std::string& spec, std::uint32_t threads, bool countRays, float minWeight) {
  const std::string key = spec + "|" + std::to_string(threads) + (countRays ? "|count" : "|timed") + "|" +
                          num(minWeight, 9);
  auto it = m_engines.find(key);
  if (it == m_engines.end()) {
    std::unique_ptr<Engine> e = createEngine(spec, threads, countRays, minWeight);
    e->build(m_flat);
    it = m_engines.emplace(key, std::move(e)).first;
  }
  return *it->second;
}

// One render's predicted time (rtb/cost_estimate.h: pilots at one sample per pixel, climbing through
// shallower depths, extrapolated past the pilot limit). CPU pilots are a quarter of the width and
// height; GPU pilots keep the full size (a quarter-size pilot predicted the H100 14x too slow and
// skipped points that fit: results/h100/node_runs.md).
double Harness::predictSeconds(const std::string& engine, std::uint32_t threads, const RenderSettings& s,
                               float minWeight, std::string& how) {
  const bool gpu = isGpu(engine);
  const RenderSettings pilot = pilotSettings(s, gpu);
  std::ostringstream key;
  key << engine << "|" << threads << "|" << pilot.width << "x" << pilot.height << "|" << int(s.offset) << "|"
      << s.bias << "|" << s.seed << "|" << minWeight;
  PilotPolicy policy{std::max(2.0, m_opt.maxSecondsPerPoint / 4.0), true};
  policy.fullSize = gpu;
  const CostEstimate e = predictCost(m_pilots[key.str()], s, policy, [&](const RenderSettings& ps) {
    Engine& eng = engineFor(engine, threads, !isGpu(engine), minWeight);
    // A GPU driver may compile the pipeline's shaders lazily, at their first dispatch (lavapipe does:
    // over a second on this machine, inside the timestamps); that render warms up, the second is timed.
    if (isGpu(engine)) eng.render(ps, {});
    const RenderResult r = eng.render(ps, {});
    return PilotRun{r.renderSeconds, r.rays.total()};
  });
  how = e.how;
  return e.seconds;
}

std::string Harness::writeRender(const Image& image, const std::string& stem) {
  const std::string rel = std::string("images/") + stem + (m_haveOiio ? ".exr" : ".pfm");
  writeImage(image, (m_out / rel).string());
  WriteOptions srgb;
  srgb.srgb = true;
  writeImage(image, (m_out / ("images/" + stem + (m_haveOiio ? ".png" : ".ppm"))).string(), srgb);
  return rel;
}

std::string Harness::writeHeatmap(const Image& a, const Image& b, const std::string& stem) {
  const std::string rel = "heatmaps/" + stem + (m_haveOiio ? ".png" : ".ppm");
  writeImage(diffHeatmap(a, b, m_opt.heatmapMax), (m_out / rel).string());
  return rel;
}

// The reference of a point: from memory, from the cache folder, or rendered now by the fastest
// engine of this build (chosen by pilot renders at the reference settings).
const Image* Harness::referenceFor(std::size_t index) {
  const SweepPoint& p = m_points[index];
  PointState& st = m_state[index];
  if (!p.reference) return nullptr;
  const RenderSettings& rs = *p.reference;
  const std::string hash = referenceHash(p.scene, m_sceneHashes[p.scene], m_codeVersion, rs, p.referenceMinWeight);
  st.referenceHash = hash;
  st.referenceSettings = rs;
  if (auto it = m_references.find(hash); it != m_references.end()) {
    st.referenceEngine = m_manifest["references"].value(hash, json::object()).value("engine", "");
    return &it->second;
  }
  const fs::path file = m_out / "reference" / (hash + ".pfm");
  // The sidecar <hash>.json holds the reference's record and is written after the image: it is the
  // commit marker of the cache, so a run killed between the image and the manifest still knows which
  // engine rendered it, and an image with no record is rendered again. Folders written before the
  // sidecar existed have the record in the manifest only (saved after the image): it is trusted too,
  // and copied into a sidecar. Either way the image must match the checksum its record holds.
  const fs::path sidecar = m_out / "reference" / (hash + ".json");
  json& entry = m_manifest["references"][hash];
  if (fs::exists(file)) {
    auto namesEngine = [](const json& r) {
      return r.is_object() && r.value("engine", "") != "" && r.value("checksum", "") != "";
    };
    json record;
    try {
      std::ifstream in(sidecar);
      if (in) record = json::parse(in);
    } catch (const json::exception&) {
      record = json();
    }
    if (!namesEngine(record) && namesEngine(entry)) {
      record = entry;
      writeFileAtomic(sidecar.string(), record.dump(2) + "\n");
    }
    Image cached;
    if (namesEngine(record)) {
      try {
        cached = readImage(file.string());
      } catch (const Error&) {
      }
      if (imageChecksum(cached) != record.value("checksum", "")) {
        std::cerr << "rtbench: " << fs::relative(file, m_out).string()
                  << " does not match its recorded checksum (changed since it was rendered); rendering it again\n";
        record = json();
      }
    }
    if (namesEngine(record)) {
      m_references[hash] = std::move(cached);
      entry = record;
      entry["last_used"] = utcNow();
      st.referenceEngine = entry.value("engine", "");
      std::cerr << "rtbench: reference " << hash << " for " << p.scene << " from the cache\n";
      return &m_references[hash];
    }
  }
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
  fs::create_directories(file.parent_path());
  writeImage(r.image, file.string());
  if (m_haveOiio) {
    WriteOptions srgb;
    srgb.srgb = true;
    writeImage(r.image, (m_out / "reference" / (hash + ".png")).string(), srgb);
  }
  entry = {{"scene", p.scene}, {"scene_hash", m_sceneHashes[p.scene]}, {"code_version", m_codeVersion},
           {"commit", m_commit}, {"engine", r.engine}, {"device", r.device}, {"width", rs.width},
           {"height", rs.height}, {"spp", rs.spp}, {"max_depth", rs.maxDepth}, {"offset", offsetName(rs.offset)},
           {"bias", rs.bias}, {"seed", rs.seed},
           {"seed_from", "referenceSeed(" + std::to_string(p.seed) + "): an independent sample stream"},
           {"min_weight", p.referenceMinWeight}, {"checksum", imageChecksum(r.image)},
           {"render_seconds", r.renderSeconds},
           {"rays_total", r.rays.total()}, {"nonfinite_pixels", r.image.nonFiniteCount()},
           {"file", "reference/" + hash + ".pfm"}, {"rendered", utcNow()}, {"last_used", utcNow()}};
  if (!candidates.empty()) entry["pilot_predicted_seconds"] = candidates;
  writeFileAtomic(sidecar.string(), entry.dump(2) + "\n");
  saveManifest();
  st.referenceEngine = r.engine;
  return &(m_references[hash] = r.image);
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
  } else {
    try {
      stored = readImage(file.string());
    } catch (const Error&) {
    }
    if (imageChecksum(stored) != row->at("image_checksum"))
      problem = "does not match its recorded checksum (changed since it was recorded)";
  }
  if (problem.empty()) return &(m_naiveImages[key] = std::move(stored));

  std::cerr << "rtbench: naive image " << (rel.empty() ? key : rel) << " " << problem << "; rendering it again\n";
  st.naiveNote = "naive image rendered again: it " + problem;
  RenderResult r = engineFor(n.engine, n.threads, true).render(n.settings(), {});
  if (!rel.empty() && m_opt.writeImages) {
    Row fixed = *row;
    fixed["image"] = writeRender(r.image, n.fileStem());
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
    fullWarmUp = st.predictedSeconds <= 1.0;
    const double cost = st.predictedSeconds * (m_opt.repetitions + (fullWarmUp ? 1 : 0) + (gpu ? 1 : 0));
    if (cost > m_opt.maxSecondsPerPoint) {
      st.skipped = true;
      st.failure = "skipped: predicted " + num(st.predictedSeconds, 3) + " s per render" +
                   (how.empty() ? "" : " (" + how + ")") + ", " + num(cost, 3) + " s for the point > budget " +
                   num(m_opt.maxSecondsPerPoint, 3) + " s";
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
    st.imagePath = writeRender(st.image, stem);
    st.imageChecksum = fileChecksum((m_out / st.imagePath).string());
  }
  if (const Image* ref = referenceFor(index)) {
    st.vsReference = measureError(*ref, st.image);
    if (m_opt.writeImages) st.heatmapRefPath = writeHeatmap(*ref, st.image, stem + "_vs_ref");
  }
  if (p.engine == "naive") {
    m_naiveImages[p.key()] = st.image;
  } else if (const Image* naive = naiveImageFor(p, st)) {
    st.vsNaive = measureError(*naive, st.image);
    if (m_opt.writeImages) st.heatmapNaivePath = writeHeatmap(*naive, st.image, stem + "_vs_naive");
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
  double renderSum = 0, wallSum = 0;
  for (auto _ : state) {
    RenderResult r;
    try {
      r = engine.render(st.settings, {});
    } catch (const Error& e) {
      st.failure = e.what();
      state.SkipWithError(st.failure.c_str());
      break;
    }
    if (gpu) state.SetIterationTime(std::max(r.renderSeconds, 1e-9));
    renderSum += r.renderSeconds, wallSum += r.wallSeconds;
    if (!gpu) {
      if (st.raysKnown && !(r.rays == st.rays)) st.raysStable = false;
      st.rays = r.rays, st.raysKnown = true;
    }
    st.buildSeconds = r.buildSeconds, st.engineName = r.engine, st.device = r.device, st.threadsUsed = r.threads;
    st.image = std::move(r.image);
  }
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
  const double n = double(state.iterations());
  state.counters["build_ms"] = st.buildSeconds * 1e3;
  state.counters["render_ms"] = renderSum / n * 1e3;
  state.counters["wall_ms"] = wallSum / n * 1e3;
  state.counters["rays_primary"] = double(st.rays.primary);
  state.counters["rays_reflection"] = double(st.rays.reflection);
  state.counters["rays_refraction"] = double(st.rays.refraction);
  state.counters["rays_shadow"] = double(st.rays.shadow);
  state.counters["Mrays"] = benchmark::Counter(double(st.rays.total()) * n / 1e6, benchmark::Counter::kIsRate);
  for (const auto& [prefix, e] : {std::pair{"ref_", &st.vsReference}, {"naive_", &st.vsNaive}}) {
    if (!e->valid) continue;
    putCounter(state, std::string(prefix) + "rmse", e->diff.rmse);
    putCounter(state, std::string(prefix) + "psnr", e->diff.psnr);
    putCounter(state, std::string(prefix) + "max_abs", e->diff.maxAbs);
    putCounter(state, std::string(prefix) + "mean_abs", e->diff.meanAbs);
    putCounter(state, std::string(prefix) + "flip", e->flip);
  }
}

void Harness::finishPoint(const std::string& name, const std::vector<benchmark::BenchmarkReporter::Run>& runs) {
  const auto it = m_byName.find(name);
  RTB_CHECK(it != m_byName.end());
  const std::size_t index = it->second;
  const SweepPoint& p = m_points[index];
  const PointState& st = m_state[index];

  Row row;
  row["key"] = p.key();
  row["machine"] = m_machine;
  row["commit"] = m_commit;
  row["code_version"] = m_codeVersion;
  row["timestamp"] = utcNow();
  row["scene"] = p.scene;
  row["scene_hash"] = m_sceneHashes[p.scene];
  row["triangles"] = st.triangles ? std::to_string(st.triangles) : "";
  row["engine"] = p.engine;
  row["engine_name"] = st.engineName;
  // CPU engines may leave the device empty: it is this host's CPU.
  row["device"] = !st.device.empty() || isGpu(p.engine) || st.engineName.empty() ? st.device : m_cpuModel;
  row["width"] = std::to_string(p.width);
  row["height"] = std::to_string(p.height);
  row["spp"] = std::to_string(p.spp);
  row["max_depth"] = std::to_string(p.maxDepth);
  row["offset"] = offsetName(p.offset);
  row["bias"] = num(p.bias, 9);
  row["seed"] = std::to_string(p.seed);
  row["threads"] = std::to_string(p.threads);
  row["threads_used"] = st.engineName.empty() ? "" : std::to_string(st.threadsUsed);
  row["predicted_s"] = st.predictedSeconds >= 0 ? num(st.predictedSeconds, 4) : "";
  if (p.reference) {
    row["ref_hash"] = st.referenceHash;
    row["ref_engine"] = st.referenceEngine;
    row["ref_spp"] = std::to_string(p.reference->spp);
    row["ref_depth"] = std::to_string(p.reference->maxDepth);
    row["ref_seed"] = std::to_string(p.reference->seed);
    row["ref_offset"] = offsetName(p.reference->offset);
    row["ref_min_weight"] = num(p.referenceMinWeight, 9);
  }

  const bool failed = std::any_of(runs.begin(), runs.end(), [](const auto& r) { return r.error_occurred; });
  if (failed) {
    row["status"] = st.skipped ? "skipped" : "error";
    row["note"] = st.failure.empty() ? runs.front().error_message : st.failure;
    (st.skipped ? m_skipped : m_errors)++;
  } else {
    std::vector<double> t;
    double iterations = 0;
    for (const auto& r : runs) t.push_back(r.GetAdjustedRealTime()), iterations += double(r.iterations);
    std::vector<double> sorted = t;
    std::sort(sorted.begin(), sorted.end());
    const std::size_t k = sorted.size();
    const double median = k % 2 ? sorted[k / 2] : 0.5 * (sorted[k / 2 - 1] + sorted[k / 2]);
    double mean = 0;
    for (double v : t) mean += v;
    mean /= double(k);
    double var = 0;
    for (double v : t) var += (v - mean) * (v - mean);
    const double stddev = k > 1 ? std::sqrt(var / double(k - 1)) : 0.0;
    auto counterMean = [&](const std::string& c) {
      double s = 0;
      for (const auto& r : runs) s += r.counters.count(c) ? double(r.counters.at(c)) : 0.0;
      return s / double(runs.size());
    };
    row["status"] = "ok";
    std::string note;
    if (!st.raysStable) note += (note.empty() ? "" : "; ") + std::string("ray counts varied between renders");
    if (st.nonFinite) note += (note.empty() ? "" : "; ") + std::to_string(st.nonFinite) + " non-finite pixels";
    if (!st.naiveNote.empty()) note += (note.empty() ? "" : "; ") + st.naiveNote;
    row["note"] = note;
    row["repetitions"] = std::to_string(runs.size());
    row["iterations"] = num(iterations, 12);
    row["time_ms_mean"] = num(mean, 8);
    row["time_ms_median"] = num(median, 8);
    row["time_ms_stddev"] = num(stddev, 8);
    row["time_ms_min"] = num(sorted.front(), 8);
    row["time_ms_max"] = num(sorted.back(), 8);
    row["build_ms"] = num(counterMean("build_ms"), 8);
    row["render_ms"] = num(counterMean("render_ms"), 8);
    row["wall_ms"] = num(counterMean("wall_ms"), 8);
    row["rays_primary"] = std::to_string(st.rays.primary);
    row["rays_reflection"] = std::to_string(st.rays.reflection);
    row["rays_refraction"] = std::to_string(st.rays.refraction);
    row["rays_shadow"] = std::to_string(st.rays.shadow);
    row["rays_total"] = std::to_string(st.rays.total());
    row["mrays_per_s"] = num(double(st.rays.total()) / (mean * 1e-3) / 1e6, 8);
    putErrors(row, "ref", st.vsReference);
    putErrors(row, "naive", st.vsNaive);
    row["naive_rays_match"] = st.naiveRaysMatch;
    row["nonfinite_pixels"] = std::to_string(st.nonFinite);
    row["image"] = st.imagePath;
    row["image_checksum"] = st.imageChecksum;
    row["heatmap_ref"] = st.heatmapRefPath;
    row["heatmap_naive"] = st.heatmapNaivePath;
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
  m_out = m_opt.outDir;
  if (m_out.empty()) throw Error("--out: empty folder name");
  const HostInfo host = hostInfo();
  m_machine = m_opt.machine.empty() ? host.hostname : m_opt.machine;
  m_commit = buildCommit();
  m_codeVersion = m_opt.codeVersion.empty() ? builtCodeVersion() : m_opt.codeVersion;
  m_cpuModel = host.cpuModel;
  m_haveOiio = imageFormatSupported("x.exr") && imageFormatSupported("x.png");
  if (m_opt.list) {
    m_table.load((m_out / kTableFile).string());
    resolvePoints();
    listPoints();
    return 0;
  }
  for (const char* d : kOutputFolders) {
    std::error_code ec;
    fs::create_directories(m_out / d, ec);
    if (ec) throw Error("--out " + m_out.string() + ": cannot create folder '" + (m_out / d).string() + "': " + ec.message());
    // create_directories succeeds on an existing folder it cannot write in: say so before any work.
    if (::access((m_out / d).c_str(), W_OK | X_OK) != 0)
      throw Error("--out " + m_out.string() + ": cannot write in folder '" + (m_out / d).string() + "': " + std::strerror(errno));
  }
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
    const fs::path json = m_out / "gbench" / ("benchmark-" + stamp + ".json");
    const fs::path partial = json.string() + ".partial";
    // A user's --benchmark_out replaces ours (Google Benchmark keeps the last): the manifest then
    // names the user's file.
    std::string userOut;
    for (const std::string& f : m_opt.benchmarkFlags)
      if (f.rfind("--benchmark_out=", 0) == 0) userOut = f.substr(std::strlen("--benchmark_out="));
    std::vector<std::string> args = {"rtbench"};
    if (userOut.empty()) args.insert(args.end(), {"--benchmark_out=" + partial.string(), "--benchmark_out_format=json"});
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
      b->Unit(benchmark::kMillisecond)->Repetitions(m_opt.repetitions);
      if (m_opt.minTime > 0) b->MinTime(m_opt.minTime);
      else b->Iterations(1);
      if (isGpu(p.engine)) b->UseManualTime();
      else b->UseRealTime();
    }
    RecordingReporter reporter(*this);
    benchmark::RunSpecifiedBenchmarks(&reporter);
    benchmark::Shutdown();
    std::error_code ec;
    if (userOut.empty()) {
      fs::rename(partial, json, ec);
      if (!ec) m_manifest["runs"][m_runIndex]["benchmark_json"] = fs::relative(json, m_out).string();
    } else if (fs::is_regular_file(userOut, ec)) {
      m_manifest["runs"][m_runIndex]["benchmark_json"] = fs::absolute(userOut).lexically_normal().string();
    }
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
