// The harness behind runSweep: the sweep's points and the output folder they are recorded in
// (rtbench_run.cpp), and the measurement of one point, with its scene, engines and the images it is
// compared with (rtbench_measure.cpp). Private to those two files.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include "rtb/image.h"
#include "rtb/render.h"
#include "rtbench_engines.h"
#include "rtbench_gbench.h"
#include "rtbench_output.h"
#include "rtbench_pilot.h"
#include "rtbench_point.h"
#include "rtbench_reference.h"
#include "rtbench_run.h"
#include "rtbench_scene.h"
#include "rtbench_table.h"

namespace rtb::bench {

// The naive engine's point at the same settings: the agreement baseline of `p`.
inline SweepPoint naiveCounterpart(const SweepPoint& p) {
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
  // Whether a skipped row's point is still over this run's budget (then it is not run again).
  bool stillSkipped(const Row& row, const SweepPoint& p) const;
  void loadManifest();
  void saveManifest();
  // Sweep-wide progress (rtbench_run.cpp): the predicted total before the first point, "N/M points,
  // about T left" after each, and the summary at the end.
  void predictSweep();
  double recordedSeconds(const SweepPoint& p) const;
  void printProgress(std::size_t index);
  void printSummary() const;
  void benchmarkPoint(benchmark::State& state, std::size_t index);
  // After the sweep: each point measured busy measured once more (rtbench_measure.cpp), where the
  // per-point budget affords its measured time; its new row replaces the old. Not with
  // --benchmark_out (gbenchOut): Google Benchmark rewrites that file on each pass.
  void remeasureBusy(RtbenchReporter& reporter, bool gbenchOut);
  void prepare(std::size_t index);
  void measure(std::size_t index);
  void useScene(const std::string& spec);
  // The scene's one engine of this configuration, set to count rays (or not) in its next renders.
  Engine& engineFor(const std::string& spec, std::uint32_t threads, bool countRays, float minWeight = 0.0f);
  double predictSeconds(const std::string& engine, std::uint32_t threads, const RenderSettings& s, float minWeight,
                        std::string& how);
  const Image* referenceFor(std::size_t index);
  const Image* renderReference(const SweepPoint& p, PointState& st);
  const Image* naiveImageFor(const SweepPoint& p, PointState& st);
  bool isGpu(const std::string& engine) const { return findEngine(engine) && findEngine(engine)->gpu; }
  // A point's budget plan at its predicted seconds: whole renders or crops, or skipped (and why).
  CropPlan planBudget(const std::string& engine, double predicted, const std::string& how) const;

  RunOptions m_opt;
  std::filesystem::path m_out;
  int m_lockFd = -1;  // held until the process exits
  std::string m_machine, m_commit, m_codeVersion;
  ResultTable m_table;
  nlohmann::json m_manifest;
  std::size_t m_runIndex = 0;
  std::vector<SweepPoint> m_points;
  std::vector<PointState> m_state;
  std::vector<std::size_t> m_todo;
  std::map<std::string, std::size_t> m_byName;
  std::vector<std::pair<std::string, std::string>> m_notes;  // (engine spec, note)
  std::map<std::string, std::string> m_sceneHashes;          // scene spec -> sceneContentHash; empty: did not load
  int m_ran = 0, m_skipped = 0, m_errors = 0;
  bool m_vulkanRecorded = false;
  std::optional<ImageWriter> m_images;
  std::string m_cpuModel;
  std::vector<double> m_predictedCost;  // by point: predicted seconds of the whole point; < 0 unknown
  double m_predictedTotal = 0, m_measuredPredicted = 0, m_measuredSeconds = 0;
  std::size_t m_finished = 0;
  std::vector<std::size_t> m_busy;  // points measured busy in this run, to measure once more
  bool m_remeasuring = false;
  std::chrono::steady_clock::time_point m_pointStart;

  // The scene being measured, and what is built for it (released when the sweep moves on).
  MeasuredScene m_scene;
  ReferenceCache m_references{m_out, m_manifest};
  std::map<std::string, Image> m_naiveImages;  // by naive point key
  std::set<std::string> m_warmed;              // engine configurations warmed up (RunOptions::warmUpOnce)
  std::map<std::string, Pilots> m_pilots;      // by scene spec: kept across scene changes (the sweep's
                                               // prediction pilots every point before the run)
};

}  // namespace rtb::bench
