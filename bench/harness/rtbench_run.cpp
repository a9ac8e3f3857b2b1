#include "rtbench_harness.h"

#include <algorithm>
#include <chrono>
#include <cmath>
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
#include "rtbench_resume.h"
#include "rtbench_row.h"
#include "rtbench_scene.h"
#include "rtbench_table.h"

namespace rtb::bench {

namespace fs = std::filesystem;
using nlohmann::json;

void Harness::resolvePoints() {
  checkSceneSpecs(m_opt.sweeps);
  EngineResolver resolver;
  resolver.expand = usableEngines(m_notes);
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
  const StaleRows stale = findStaleRows(m_table, m_points, m_sceneHashes, m_codeVersion, m_machine);
  if (stale.keys.empty()) return;
  const std::string list = stale.summary(), table = (m_out / kTableFile).string();
  if (!m_opt.remeasure)
    throw Error(table + ": " + std::to_string(stale.keys.size()) + " row(s) measured with other settings: " + list +
                "; add --remeasure to measure them again (rows of points not in this sweep are dropped), or use "
                "another --out");
  for (const std::string& key : stale.keys) m_table.erase(key);
  std::cerr << "rtbench: --remeasure: dropped " << stale.keys.size() << " row(s) of " << list
            << "; this sweep's points among them are measured again\n";
}

bool Harness::stillSkipped(const Row& row, const SweepPoint& p) const {
  if (m_opt.maxSecondsPerPoint <= 0 || m_opt.forceCrops) return false;  // no budget: every point runs
  double predicted = 0.0;
  try {
    predicted = std::stod(row.at("predicted_s"));
  } catch (const std::exception&) {
    return false;  // no prediction recorded: measure it
  }
  return !planBudget(p.engine, predicted, "").budget.skipped.empty();
}

void Harness::listPoints() const {
  for (const auto& [spec, n] : m_notes) std::cout << "note: " << spec << ": " << n << "\n";
  std::size_t done = 0, skipped = 0;
  for (const SweepPoint& p : m_points) {
    const Row* row = m_table.find(p.key());
    std::string status = listedStatus(row, m_codeVersion);
    // A skipped point this budget would skip again is settled; one it now affords is to run.
    if (status == "skipped" && !stillSkipped(*row, p)) status = "todo";
    done += status == "ok";
    skipped += status == "skipped";
    const std::string label = status == "ok"                                                  ? "done"
                              : status == "skipped" || status == "error" || status == "stale" ? status
                                                                                              : "todo";
    std::cout << label << std::string(8 - label.size(), ' ') << p.benchmarkName() << "\n";
  }
  std::cout << m_points.size() << " points, " << done << " done, " << skipped << " skipped by this budget, "
            << m_points.size() - done - skipped << " to run\n";
}

void Harness::loadManifest() {
  m_manifest = readManifest((m_out / kManifestFile).string());
  stampManifest(m_manifest, m_commit, m_codeVersion, m_machine, m_notes);
  json run = {{"started", utcNow()},
              {"commit", m_commit},
              {"code_version", m_codeVersion},
              {"machine", m_machine},
              {"command", m_opt.commandLine},
              {"points", m_points.size()},
              {"to_run", m_todo.size()},
              {"repetitions", m_opt.repetitions},
              {"min_time_s", m_opt.minTime},
              {"max_seconds_per_point", m_opt.maxSecondsPerPoint},
              {"crops", cropCount(m_opt.crops)},
              {"complete", false}};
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
// A point's seconds a render from the folder's row of it (a skipped or failed point's recorded
// prediction, or a stale row's measured median), so that no pilot is rendered for it; < 0: none.
double Harness::recordedSeconds(const SweepPoint& p) const {
  const Row* row = m_table.find(p.key());
  if (!row) return -1;
  for (const char* column : {"predicted_s", "time_ms_median"}) {
    const auto it = row->find(column);
    if (it == row->end() || it->second.empty()) continue;
    const double v = std::atof(it->second.c_str()) / (column[0] == 't' ? 1000.0 : 1.0);
    if (v > 0 && std::isfinite(v)) return v;
  }
  return -1;
}

// Each point to run predicted from the folder's row of it where it has one, else from its pilots
// (the pilots the point itself would render, kept for it), as the budget counts it: repetitions,
// warm-up, and zero for a point the budget skips; and each reference not yet in the folder.
// Without a budget nothing is rendered to predict.
void Harness::predictSweep() {
  m_predictedCost.assign(m_points.size(), -1.0);
  if (m_opt.maxSecondsPerPoint <= 0 || m_todo.empty()) return;
  std::size_t unknown = 0;
  std::map<std::string, double> references;
  for (std::size_t index : m_todo) {
    const SweepPoint& p = m_points[index];
    try {
      std::string how;
      double t = recordedSeconds(p);
      if (t < 0) {
        useScene(p.scene);
        t = predictSeconds(p.engine, p.threads, p.settings(), 0.0f, how);
      }
      const CropPlan plan = planBudget(p.engine, t, how);
      m_predictedCost[index] = plan.budget.skipped.empty() ? plan.budget.seconds : 0.0;
      if (!p.reference) continue;
      const std::string hash =
          referenceHash(p.scene, m_sceneHashes[p.scene], m_codeVersion, *p.reference, p.referenceMinWeight);
      if (references.count(hash) || fs::exists(m_references.recordPath(hash))) continue;
      const std::string engine = p.referenceEngine != "auto" ? p.referenceEngine : fixedReferenceEngine();
      useScene(p.scene);
      references[hash] = predictSeconds(engine, 0, *p.reference, p.referenceMinWeight, how);
      m_predictedCost[index] += references[hash];  // the first point of a reference renders it
    } catch (const std::exception&) {
      ++unknown;  // the point itself will say what is wrong
    }
  }
  double refSeconds = 0;
  for (const auto& [hash, t] : references) refSeconds += t;
  for (std::size_t index : m_todo) m_predictedTotal += std::max(0.0, m_predictedCost[index]);
  std::cerr << "rtbench: predicted about " << csvNumber(m_predictedTotal, 3) << " s for the " << m_todo.size()
            << " points to run (recorded rows, else pilots; budget-skipped points count 0)";
  if (!references.empty())
    std::cerr << ", of which " << csvNumber(refSeconds, 3) << " s for " << references.size() << " reference render(s)";
  if (unknown) std::cerr << "; " << unknown << " point(s) could not be predicted";
  std::cerr << "\n";
}

void Harness::printProgress(std::size_t index) {
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - m_pointStart).count();
  m_pointStart = std::chrono::steady_clock::now();
  ++m_finished;
  double left = 0;
  bool known = !m_predictedCost.empty();
  if (known && m_predictedCost[index] >= 0) m_measuredPredicted += m_predictedCost[index], m_measuredSeconds += took;
  for (std::size_t k = m_finished; known && k < m_todo.size(); ++k) {
    const double c = m_predictedCost[m_todo[k]];
    if (c < 0) known = false;
    left += c;
  }
  // The prediction scaled by how the points so far went against theirs (pilots miss by a factor).
  if (m_measuredPredicted > 0) left *= m_measuredSeconds / m_measuredPredicted;
  std::cerr << "rtbench: " << m_finished << "/" << m_todo.size() << " points";
  if (known && m_finished < m_todo.size()) std::cerr << ", about " << csvNumber(left, 3) << " s left";
  std::cerr << "\n";
}

void Harness::finishPoint(const std::string& name, const std::vector<benchmark::BenchmarkReporter::Run>& runs) {
  const auto it = m_byName.find(name);
  RTB_CHECK(it != m_byName.end());
  const std::size_t index = it->second;
  const SweepPoint& p = m_points[index];
  const PointState& st = m_state[index];

  const RowContext context{m_machine,  m_commit,        m_codeVersion, m_sceneHashes[p.scene],
                           m_cpuModel, isGpu(p.engine), utcNow()};
  const Row row = pointRow(p, st, context, runs);
  if (m_remeasuring) {
    // A failed second measurement leaves the first (busy) row in place.
    std::cerr << "rtbench: re-measured " << p.key() << ": "
              << (row.at("status") != "ok" ? "failed (" + row.at("note") + "), the busy row kept"
                                           : "busy " + row.at("busy") + ", " + row.at("time_ms_median") + " ms")
              << "\n";
    if (row.at("status") == "ok") m_table.upsert(row), m_table.save((m_out / kTableFile).string());
    return;
  }
  if (row.at("status") == "ok" && (row.at("busy") == "yes" || m_opt.busyForTesting)) m_busy.push_back(index);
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
      // The physical device (index, name, UUID, PCI address): a node's GPUs share one name.
      if (!st.deviceId.empty()) gpu["engine_device_id"] = st.deviceId;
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
  printProgress(index);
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
  if (!m_opt.waitBeforeLock.empty()) waitForPath(m_opt.waitBeforeLock);
  // The lock comes before the table is read: a run that read it first could write a stale copy
  // over the rows of a run that held the lock meanwhile.
  m_lockFd = lockOutputFolder(m_out);
  m_table.load((m_out / kTableFile).string());
  resolvePoints();
  hashScenes();
  checkResume();
  m_todo = pointsToRun(m_table, m_points, [this](const Row& row, const SweepPoint& p) { return stillSkipped(row, p); });
  for (const auto& [spec, n] : m_notes) std::cerr << "rtbench: " << spec << ": " << n << "\n";
  if (const int stale = removeStaleTempFiles(m_out))
    std::cerr << "rtbench: removed " << stale << " temp file(s) of an interrupted run\n";
  installInterruptHandlers(m_out / kTableFile);
  loadManifest();
  std::cerr << "rtbench: " << m_points.size() << " points, " << m_points.size() - m_todo.size()
            << " already recorded in " << (m_out / kTableFile).string()
            << " (skipped points count as recorded while this budget would skip them again), " << m_todo.size()
            << " to run\n";
  predictSweep();
  m_pointStart = std::chrono::steady_clock::now();

  if (!m_todo.empty()) {
    const std::string rel = "gbench/" + gbenchJsonName(utcNow(), m_runIndex);
    const GbenchFlags flags = parseGbenchFlags(m_opt.benchmarkFlags);
    if (!initializeGbench(m_opt.benchmarkFlags,
                          {{"machine", m_machine}, {"git_commit", m_commit}, {"code_version", m_codeVersion}}))
      return 1;
    for (std::size_t index : m_todo)
      registerPoint(m_points[index].benchmarkName(), m_opt.repetitions, m_opt.minTime,
                    [this, index](benchmark::State& s) { benchmarkPoint(s, index); });
    m_manifest["runs"][m_runIndex]["benchmark_json"] = rel;
    if (!flags.out.empty())
      m_manifest["runs"][m_runIndex]["benchmark_out"] = fs::absolute(flags.out).lexically_normal().string();
    saveManifest();
    RtbenchReporter reporter(flags, (m_out / rel).string(),
                             [this](const std::vector<benchmark::BenchmarkReporter::Run>& runs) {
                               finishPoint(runs.front().run_name.function_name, runs);
                             });
    reporter.holdFinalize();
    benchmark::RunSpecifiedBenchmarks(&reporter, gbenchFilter());
    remeasureBusy(reporter, !flags.out.empty());
    reporter.finish();
    benchmark::Shutdown();
    std::error_code ec;
    if (!flags.out.empty() && !fs::is_regular_file(flags.out, ec))
      m_manifest["runs"][m_runIndex].erase("benchmark_out");
  }
  m_manifest["runs"][m_runIndex]["finished"] = utcNow();
  m_manifest["runs"][m_runIndex]["ran"] = m_ran;
  m_manifest["runs"][m_runIndex]["skipped"] = m_skipped;
  m_manifest["runs"][m_runIndex]["errors"] = m_errors;
  m_manifest["runs"][m_runIndex]["complete"] = true;
  saveManifest();
  std::cerr << "rtbench: measured " << m_ran << ", skipped by budget " << m_skipped << ", failed " << m_errors
            << "; results in " << (m_out / kTableFile).string() << "\n";
  printSummary();
  return m_errors ? 1 : 0;
}

namespace {

// Levels of the 1-2-5 series between the smallest and the largest value (at most six, spread), or
// the one just above them.
std::vector<double> errorLevels(double lo, double hi) {
  std::vector<double> levels;
  if (!(lo > 0) || !(hi >= lo) || !std::isfinite(hi)) return levels;
  for (double decade = std::pow(10.0, std::floor(std::log10(lo))); decade <= hi * 10; decade *= 10)
    for (double m : {1.0, 2.0, 5.0})
      if (m * decade >= lo && m * decade <= hi) levels.push_back(m * decade);
  // All values between two levels: the level above them, which every engine's points reach.
  if (levels.empty())
    for (double decade = std::pow(10.0, std::floor(std::log10(hi))); levels.empty(); decade *= 10)
      for (double m : {1.0, 2.0, 5.0})
        if (levels.empty() && m * decade >= hi) levels.push_back(m * decade);
  while (levels.size() > 6) {
    std::vector<double> half;
    for (std::size_t i = 0; i < levels.size(); i += 2) half.push_back(levels[i]);
    levels.swap(half);
  }
  return levels;
}

double cell(const Row& r, const std::string& column) {
  const auto it = r.find(column);
  return it == r.end() || it->second.empty() ? std::nan("") : std::atof(it->second.c_str());
}

}  // namespace

// Per metric and level present in this sweep's rows, each engine's fastest point at or under it;
// then the counts, and the commands that show the folder.
void Harness::printSummary() const {
  std::vector<Row> rows;
  for (const SweepPoint& p : m_points)
    if (const Row* r = m_table.find(p.key()); r && r->at("status") == "ok") rows.push_back(*r);
  for (const auto& [column, name] : {std::pair{"ref_rmse", "RMSE"}, std::pair{"ref_flip", "FLIP"}}) {
    double lo = INFINITY, hi = 0;
    for (const Row& r : rows)
      if (const double v = cell(r, column); std::isfinite(v) && v > 0) lo = std::min(lo, v), hi = std::max(hi, v);
    for (double level : errorLevels(lo, hi)) {
      std::map<std::string, const Row*> fastest;
      for (const Row& r : rows) {
        const Row*& f = fastest[r.at("engine")];
        if (cell(r, column) <= level && (!f || cell(r, "time_ms_median") < cell(*f, "time_ms_median"))) f = &r;
      }
      std::cerr << "rtbench: " << name << " <= " << csvNumber(level, 3) << ":";
      for (const auto& [engine, f] : fastest)
        std::cerr << "  " << engine << " "
                  << (f ? "depth " + f->at("max_depth") + " spp " + f->at("spp") + " " +
                              csvNumber(cell(*f, "time_ms_median") / 1000, 3) + " s"
                        : std::string("none"));
      std::cerr << "\n";
    }
  }
  if (m_measuredPredicted > 0)
    std::cerr << "rtbench: the measured points took " << csvNumber(m_measuredSeconds, 3)
              << " s in all (builds, warm-ups, references and files included), their pilots predicted "
              << csvNumber(m_measuredPredicted, 3) << " s\n";
  std::cerr << "rtbench: " << m_ran << " measured and " << m_skipped
            << " predicted only (skipped by the budget, their predictions in the CSV); plots and README: "
               "scripts/plot.py "
            << m_out.string() << " --readme; HTML report: scripts/report.py " << m_out.string() << "\n";
}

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
