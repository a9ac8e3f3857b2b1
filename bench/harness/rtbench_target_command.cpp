// `rtbench target`: the search of rtbench_target.h measured by ordinary sweeps. Each batch of the
// search is one sweep file run by this same binary as a child process into the folder, so its
// rows, images, manifest runs and reference cache are a sweep's, and the folder plots and resumes
// like one (a second `rtbench target` on it re-measures nothing it already has).
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtbench_engines.h"
#include "rtbench_run.h"
#include "rtbench_sweep.h"
#include "rtbench_table.h"
#include "rtbench_target.h"

extern char** environ;

namespace rtb::bench {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct TargetOptions {
  std::string scene = "pen-glass", size = "80x60", engines = "all", metric = "rmse", out = "rtbench-target";
  std::string referenceEngine = "auto", threads, machine;
  double target = -1, maxSeconds = 30, minTime = 0;
  std::uint32_t width = 0, height = 0, referenceSpp = 0, referenceDepth = 0, seeds = 3;
  int repetitions = 1;
  TargetSpace space;
  bool noImages = false;
};

// The metric as the search sees it (lower is better): PSNR as the RMSE-like 10^(-psnr/20).
double searchValue(const TargetOptions& o, double v) { return o.metric == "psnr" ? std::pow(10.0, -v / 20) : v; }
double metricValue(const TargetOptions& o, double v) { return o.metric == "psnr" ? -20 * std::log10(v) : v; }
std::string metricName(const TargetOptions& o) {
  return o.metric == "rmse" ? "RMSE" : o.metric == "flip" ? "FLIP" : "PSNR";
}

std::string settingText(TargetSetting s) {
  return "depth " + std::to_string(s.depth) + ", spp " + std::to_string(s.spp);
}

// Runs one sweep file by this binary into the folder; the child's console table goes to stderr.
class BatchRunner {
 public:
  BatchRunner(const TargetOptions& o, std::string self) : m_o(o), m_self(std::move(self)) {}

  // One sweep of the settings, setting i with seed seeds[i] (0 where seeds is shorter).
  std::vector<TargetSample> run(const std::string& engine, const std::vector<TargetSetting>& batch,
                                const std::vector<std::uint32_t>& seeds = {});
  int sweeps = 0;
  double wallSeconds = 0, timedSeconds = 0;
  std::size_t renders = 0;

 private:
  json sweepJson(const std::string& engine, const std::vector<TargetSetting>& batch,
                 const std::vector<std::uint32_t>& seeds) const;
  void spawn(const std::string& sweepFile);
  const TargetOptions& m_o;
  std::string m_self;
  int m_nextFile = 1;
};

json BatchRunner::sweepJson(const std::string& engine, const std::vector<TargetSetting>& batch,
                            const std::vector<std::uint32_t>& seeds) const {
  json sweeps = json::array();
  for (std::size_t i = 0; i < batch.size(); ++i) {
    const TargetSetting& s = batch[i];
    const std::uint32_t seed = i < seeds.size() ? seeds[i] : 0;
    json sw = {{"scenes", {m_o.scene}},
               {"engines", {engine}},
               {"sizes", {m_o.size}},
               {"depths", {s.depth}},
               {"spp", {s.spp}},
               {"seed", seed},
               {"reference",
                {{"engine", m_o.referenceEngine},
                 {"spp", m_o.referenceSpp},
                 {"depth", m_o.referenceDepth},
                 {"seed", referenceSeed(0)}}}};
    if (!m_o.threads.empty()) sw["threads"] = parseUintList(m_o.threads, "--threads");
    sweeps.push_back(sw);
  }
  // No budget in the batch: the search keeps it by its own time model (TargetSpace::maxSeconds),
  // so the batch renders no pilots (a child sweep would pilot every point up front and again).
  return {
      {"repetitions", m_o.repetitions}, {"min_time", m_o.minTime}, {"max_seconds_per_point", 0}, {"sweeps", sweeps}};
}

void BatchRunner::spawn(const std::string& sweepFile) {
  std::vector<std::string> args = {m_self, "--sweep", sweepFile, "--out", m_o.out, "--warm-up-once"};
  if (m_o.noImages) args.push_back("--no-images");
  if (!m_o.machine.empty()) args.insert(args.end(), {"--machine", m_o.machine});
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, 2, 1);
  pid_t pid = 0;
  const auto start = std::chrono::steady_clock::now();
  const int rc = posix_spawn(&pid, m_self.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw Error("could not start " + m_self + ": " + std::strerror(rc));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  wallSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ++sweeps;
  // Exit 1 is a point that failed (its row says why); anything else is a sweep that did not run.
  if (!WIFEXITED(status) || (WEXITSTATUS(status) != 0 && WEXITSTATUS(status) != 1))
    throw Error("the sweep " + sweepFile + " stopped (status " + std::to_string(status) + "); its rows are kept");
}

std::vector<TargetSample> BatchRunner::run(const std::string& engine, const std::vector<TargetSetting>& batch,
                                           const std::vector<std::uint32_t>& seeds) {
  const fs::path dir = fs::path(m_o.out) / "target";
  fs::create_directories(dir);
  // Numbered on from the files of earlier searches in the folder, which stay as their record.
  while (fs::exists(dir / ("sweep-" + std::to_string(m_nextFile) + ".json"))) ++m_nextFile;
  const std::string file = (dir / ("sweep-" + std::to_string(m_nextFile) + ".json")).string();
  writeFileAtomic(file, sweepJson(engine, batch, seeds).dump(1) + "\n");
  spawn(file);
  ResultTable table;
  table.load((fs::path(m_o.out) / kTableFile).string());
  std::vector<TargetSample> samples;
  for (std::size_t i = 0; i < batch.size(); ++i) {
    const TargetSetting& s = batch[i];
    const std::uint32_t seed = i < seeds.size() ? seeds[i] : 0;
    TargetSample m;
    bool recorded = false;
    for (const Row& row : table.rows()) {
      auto is = [&](const char* k, const std::string& v) { return row.count(k) && row.at(k) == v; };
      if (!is("scene", m_o.scene) || !is("engine", engine) || !is("width", std::to_string(m_o.width)) ||
          !is("height", std::to_string(m_o.height)) || !is("spp", std::to_string(s.spp)) ||
          !is("max_depth", std::to_string(s.depth)) || !is("seed", std::to_string(seed)) ||
          !is("ref_spp", std::to_string(m_o.referenceSpp)) || !is("ref_depth", std::to_string(m_o.referenceDepth)) ||
          !is("ref_seed", std::to_string(referenceSeed(0))))
        continue;
      recorded = true;
      if (!is("status", "ok")) continue;
      const std::string value = row.at("ref_" + m_o.metric);
      if (value.empty()) continue;
      m.ok = true;
      m.error = searchValue(m_o, std::stod(value));
      m.seconds = std::stod(row.at("time_ms_median")) / 1000;
      const double reps = row.at("iterations").empty() ? 1 : std::stod(row.at("iterations"));
      timedSeconds += std::stod(row.at("time_ms_mean")) / 1000 * reps;
    }
    // No row at all (not even skipped or failed): the sweep stopped before it, and said why.
    if (!recorded) throw Error("the sweep " + file + " recorded no row for " + engine + " at " + settingText(s));
    renders += m.ok;
    samples.push_back(m);
  }
  return samples;
}

// One engine's search and, at its answer, the repetition by other seeds that says how much of the
// margin to the target is the noise of the error estimate.
struct EngineAnswer {
  std::string engine;
  TargetResult result;
  std::vector<double> seedErrors;   // in the metric's units: seed 0 (the search's) and the others
  std::vector<double> seedSeconds;  // the same renders' seconds
  std::size_t seedPasses = 0;
};

EngineAnswer searchEngine(const TargetOptions& o, BatchRunner& runner, const std::string& engine) {
  EngineAnswer a;
  a.engine = engine;
  std::cerr << "rtbench target: searching " << engine << "\n";
  TargetSpace space = o.space;
  space.maxSeconds = o.maxSeconds / o.repetitions;  // the point budget of a sweep, a render at a time
  a.result = searchTarget(space, searchValue(o, o.target),
                          [&](const std::vector<TargetSetting>& b) { return runner.run(engine, b); });
  if (!a.result.answer) return a;
  a.seedErrors.push_back(metricValue(o, a.result.answerSample.error));
  a.seedSeconds.push_back(a.result.answerSample.seconds);
  // The other seeds in one sweep (one start-up).
  std::vector<std::uint32_t> seeds;
  for (std::uint32_t seed = 1; seed < o.seeds; ++seed)
    if (seed != referenceSeed(0)) seeds.push_back(seed);  // never the reference's own samples
  if (seeds.empty()) return a;
  for (const TargetSample& m : runner.run(engine, std::vector<TargetSetting>(seeds.size(), *a.result.answer), seeds))
    if (m.ok) a.seedErrors.push_back(metricValue(o, m.error)), a.seedSeconds.push_back(m.seconds);
  for (double e : a.seedErrors) a.seedPasses += searchValue(o, e) <= searchValue(o, o.target);
  return a;
}

// An answer's cost: the median seconds of its renders over the seeds (one render is noisy).
double answerSeconds(const EngineAnswer& a) {
  std::vector<double> v = a.seedSeconds;
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

std::string number(double v, int digits = 4) { return csvNumber(v, digits); }
double lowest(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }
double highest(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }

void printEngine(const TargetOptions& o, const EngineAnswer& a) {
  const TargetResult& r = a.result;
  std::cout << "  " << a.engine << ": ";
  if (!r.answer) {
    std::cout << "no setting of depth <= " << o.space.maxDepth << ", spp <= " << o.space.maxSpp << " reaches it ("
              << r.measured.size() << " renders; " << (r.note.empty() ? "every candidate measured" : r.note) << ")\n";
    return;
  }
  std::cout << settingText(*r.answer) << ": " << metricName(o) << " " << number(metricValue(o, r.answerSample.error))
            << ", " << number(r.answerSample.seconds) << " s a render\n";
  auto failing = [&](const char* what, const std::optional<TargetSetting>& f) {
    if (!f) return;
    for (const auto& [s, m] : r.measured)
      if (s == *f) {
        std::cout << "      " << what << ": " << settingText(s) << " fails (" << number(metricValue(o, m.error)) << ", "
                  << number(m.seconds) << " s)\n";
        return;
      }
  };
  failing("one spp less", r.failingSpp);
  failing("one depth less", r.failingDepth);
  double mean = 0, var = 0, lo = a.seedErrors.front(), hi = lo;
  for (double e : a.seedErrors) mean += e, lo = std::min(lo, e), hi = std::max(hi, e);
  mean /= double(a.seedErrors.size());
  for (double e : a.seedErrors) var += (e - mean) * (e - mean);
  const double sd = a.seedErrors.size() > 1 ? std::sqrt(var / double(a.seedErrors.size() - 1)) : 0;
  std::cout << "      confidence: " << a.seedErrors.size() << " seed(s): " << metricName(o) << " " << number(mean)
            << " +- " << number(sd, 2) << " (" << number(lo) << " .. " << number(hi) << "), within the target in "
            << a.seedPasses << " of " << a.seedErrors.size() << "; " << number(lowest(a.seedSeconds)) << " .. "
            << number(highest(a.seedSeconds)) << " s a render; "
            << (r.certified ? "every cheaper setting is excluded by a measured failure" : "not certified: " + r.note)
            << (r.flatFrom ? "; depths from " + std::to_string(*r.flatFrom) + " on taken to share its error" : "")
            << (r.overBudget
                    ? "; " + std::to_string(r.overBudget) + " setting(s) predicted over the budget not measured"
                    : "")
            << "\n";
}

json answerJson(const TargetOptions& o, const EngineAnswer& a) {
  json j = {{"engine", a.engine},
            {"certified", a.result.certified},
            {"batches", a.result.batches},
            {"over_budget", a.result.overBudget}};
  if (a.result.answer)
    j["answer"] = {{"depth", a.result.answer->depth},
                   {"spp", a.result.answer->spp},
                   {"error", metricValue(o, a.result.answerSample.error)},
                   {"seconds", a.result.answerSample.seconds},
                   {"median_seconds", answerSeconds(a)},
                   {"seed_errors", a.seedErrors},
                   {"seed_seconds", a.seedSeconds},
                   {"seed_passes", a.seedPasses}};
  if (a.result.flatFrom) j["flat_from_depth"] = *a.result.flatFrom;
  if (!a.result.note.empty()) j["note"] = a.result.note;
  json measured = json::array();
  for (const auto& [s, m] : a.result.measured)
    measured.push_back(
        m.ok ? json{{"depth", s.depth}, {"spp", s.spp}, {"error", metricValue(o, m.error)}, {"seconds", m.seconds}}
             : json{{"depth", s.depth}, {"spp", s.spp}, {"ok", false}});
  j["measured"] = measured;
  return j;
}

// The answers, the cheapest first; the report on stdout and in OUT/target.json.
int report(const TargetOptions& o, std::vector<EngineAnswer>& answers, const BatchRunner& runner) {
  std::stable_sort(answers.begin(), answers.end(), [](const EngineAnswer& a, const EngineAnswer& b) {
    if (!a.result.answer || !b.result.answer) return bool(a.result.answer);
    return answerSeconds(a) < answerSeconds(b);
  });
  std::cout << "rtbench target: " << o.scene << " " << o.size << ", " << metricName(o)
            << (o.metric == "psnr" ? " >= " : " <= ") << number(o.target) << " against a reference of spp "
            << o.referenceSpp << ", depth " << o.referenceDepth << " (seed " << referenceSeed(0) << ")\n";
  for (const EngineAnswer& a : answers) printEngine(o, a);
  json j = {{"scene", o.scene},
            {"size", o.size},
            {"metric", o.metric},
            {"target", o.target},
            {"max_depth", o.space.maxDepth},
            {"max_spp", o.space.maxSpp},
            {"engines", json::array()}};
  for (const EngineAnswer& a : answers) j["engines"].push_back(answerJson(o, a));
  const bool found = !answers.empty() && answers.front().result.answer;
  if (found) {
    const EngineAnswer& best = answers.front();
    std::cout << "answer: " << best.engine << ", " << settingText(*best.result.answer) << " ("
              << number(answerSeconds(best)) << " s a render, the median over its seeds)";
    if (answers.size() > 1 && answers[1].result.answer)
      std::cout << "; runner-up " << answers[1].engine << ", " << settingText(*answers[1].result.answer) << ", at "
                << number(answerSeconds(answers[1]) / answerSeconds(best), 3) << "x its cost";
    std::cout << "\n";
  }
  std::cout << "search: " << runner.renders << " settings measured in " << runner.sweeps << " sweeps, "
            << number(runner.timedSeconds) << " s of timed renders, " << number(runner.wallSeconds)
            << " s in all (reference and warm-ups included; a grid of the space is "
            << (o.space.maxDepth + 1) * o.space.maxSpp << " settings an engine)\n";
  j["sweeps"] = runner.sweeps, j["settings_measured"] = runner.renders;
  j["timed_seconds"] = runner.timedSeconds, j["wall_seconds"] = runner.wallSeconds;
  writeFileAtomic((fs::path(o.out) / "target.json").string(), j.dump(2) + "\n");
  std::cout << "rows in " << (fs::path(o.out) / kTableFile).string() << "; plots and README: scripts/plot.py " << o.out
            << " --readme; HTML report: scripts/report.py " << o.out << "\n";
  return found ? 0 : 1;
}

std::vector<std::string> targetEngines(const TargetOptions& o) {
  std::vector<std::pair<std::string, std::string>> notes;
  const auto expand = usableEngines(notes);
  std::vector<std::string> out;
  for (const std::string& spec : parseStringList(o.engines))
    for (const std::string& e : expand(spec))
      if (std::find(out.begin(), out.end(), e) == out.end()) out.push_back(e);
  for (const auto& [spec, n] : notes) std::cerr << "rtbench target: " << spec << ": " << n << "\n";
  if (out.empty()) throw Error("--engines: no engine of '" + o.engines + "' can run here");
  return out;
}

}  // namespace

// Long for its flag table; the work is in searchEngine and report.
int runTargetCommand(int argc, char** argv, const std::string& self) {
  TargetOptions o;
  CLI::App app{"rtbench target: per engine the cheapest depth and spp whose error is at most a target"};
  app.add_option("--target-error", o.target, "The target: RMSE or FLIP at most, PSNR (dB) at least")->required();
  app.add_option("--metric", o.metric, "rmse, flip or psnr")
      ->check(CLI::IsMember({"rmse", "flip", "psnr"}))
      ->capture_default_str();
  app.add_option("--scene", o.scene, "Scene spec")->capture_default_str();
  app.add_option("--size", o.size, "Image size WxH")->capture_default_str();
  app.add_option("--engines", o.engines, "Comma-separated engines (as rtbench --engines)")->capture_default_str();
  app.add_option("--threads", o.threads, "Thread count of multi-threaded engines (0 = all cores)");
  app.add_option("--max-depth", o.space.maxDepth, "Deepest depth searched")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--max-spp", o.space.maxSpp, "Most spp searched")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  app.add_option("--seeds", o.seeds, "Seeds the answer is rendered with (its error's noise)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--repetitions", o.repetitions, "Timed repetitions per setting")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--min-time", o.minTime, "Minimum seconds per repetition")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  app.add_option("--max-seconds-per-point", o.maxSeconds, "Skip settings predicted to take longer (0 = no limit)")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  app.add_option("--reference-engine", o.referenceEngine, "Engine of the reference")->capture_default_str();
  app.add_option("--reference-spp", o.referenceSpp, "Reference spp (default 4x --max-spp)")
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--reference-depth", o.referenceDepth, "Reference depth (default max(32, --max-depth))")
      ->check(CLI::Range(0, 1024));
  app.add_option("--out", o.out, "Results folder (a sweep's; re-running resumes it)")->capture_default_str();
  app.add_option("--machine", o.machine, "Machine id recorded in every row (default: host name)");
  app.add_flag("--no-images", o.noImages, "Do not write images and heatmaps");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    const auto size = parseSizes(o.size, "--size");
    if (size.size() != 1) throw Error("--size: expected one size WxH");
    o.width = size[0].first, o.height = size[0].second;
    if (!std::isfinite(o.target) || o.target <= 0) throw Error("--target-error: expected a positive number");
    if (o.metric == "flip" && o.target >= 1) throw Error("--target-error: FLIP is below 1");
    if (!o.threads.empty() && parseUintList(o.threads, "--threads").size() != 1)
      throw Error("--threads: expected one thread count");
    if (!o.threads.empty()) checkThreadCounts(parseUintList(o.threads, "--threads"), "--threads");
    if (o.referenceEngine != "auto" && !findEngine(o.referenceEngine))
      throw Error("--reference-engine: unknown engine '" + o.referenceEngine + "'");
    if (!o.referenceSpp) o.referenceSpp = 4 * o.space.maxSpp;
    if (!app.count("--reference-depth")) o.referenceDepth = std::max<std::uint32_t>(32, o.space.maxDepth);
    Sweep sceneOnly;
    sceneOnly.scenes = {o.scene};
    checkSceneSpecs({sceneOnly});
  } catch (const Error& e) {
    std::cerr << "rtbench target: " << e.what() << "\n";
    return 2;
  }
  try {
    BatchRunner runner(o, self);
    std::vector<EngineAnswer> answers;
    for (const std::string& engine : targetEngines(o)) answers.push_back(searchEngine(o, runner, engine));
    return report(o, answers, runner);
  } catch (const std::exception& e) {
    std::cerr << "rtbench target: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace rtb::bench
