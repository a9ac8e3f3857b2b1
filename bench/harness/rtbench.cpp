// rtbench: sweeps scenes x engines x settings under Google Benchmark and records time, rays and
// image error per point (see rtbench_run.h). Flags override the sweep file, which overrides the
// defaults (depth {0,1,2,3,5,10,16,32} x spp {1,4,16,64} on pen-glass).
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "rtb/error.h"
#include "rtbench_engines.h"
#include "rtbench_merge.h"
#include "rtbench_run.h"
#include "rtbench_shard.h"
#include "rtbench_sweep.h"
#include "rtbench_target.h"

namespace {
using namespace rtb::bench;

// The command line's values before they are applied: flags override the sweep file's settings.
struct Flags {
  std::string shardText, planSource;
  std::string sweepFile, engines, scenes, sizes, depths, spp, threads, offsets, referenceEngine;
  int repetitions = 0, referenceSpp = -1, referenceDepth = -1, crops = -1;
  double maxSeconds = -1, minTime = -1, referenceMinWeight = -1;
  bool noImages = false, noReference = false, listEngines = false, listJson = false, noBusyRemeasure = false;
};

// `rtbench plan|merge|target ...` and `rtbench --target-error E ...`; nullopt for a sweep.
std::optional<int> runSubcommand(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "plan") return runPlanCommand(argc - 1, argv + 1);
  if (argc > 1 && std::string(argv[1]) == "merge") return runMergeCommand(argc - 1, argv + 1);
  // The target search runs sweeps by this binary.
  std::error_code ec;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (argc > 1 && std::string(argv[1]) == "target") return runTargetCommand(argc - 1, argv + 1, ec ? argv[0] : self);
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]).rfind("--target-error", 0) == 0) return runTargetCommand(argc, argv, ec ? argv[0] : self);
  return std::nullopt;
}

// The sweep's options, then the run's (output, lists, shards, testing hooks).
void addSweepOptions(CLI::App& app, Flags& f) {
  app.add_option("--sweep", f.sweepFile, "JSON sweep file (see bench/sweeps/)")->check(CLI::ExistingFile);
  app.add_option("--engines", f.engines,
                 "Comma-separated engines: all (= " + rtb::bench::engineNames(true) + ", those this build has), " +
                     rtb::bench::engineNames());
  app.add_option("--scenes", f.scenes, "Comma-separated scene specs (e.g. pen-glass,pen-glass:tess=4)");
  app.add_option("--sizes", f.sizes, "Comma-separated image sizes WxH");
  app.add_option("--depths", f.depths, "Comma-separated max depths");
  app.add_option("--spp", f.spp, "Comma-separated samples per pixel");
  app.add_option("--threads", f.threads, "Comma-separated thread counts for multi-threaded engines (0 = all cores)");
  app.add_option("--offsets", f.offsets, "Comma-separated offset modes: bias, robust");
  app.add_option("--repetitions", f.repetitions, "Timed repetitions per point (default 3)")->check(CLI::PositiveNumber);
  app.add_option("--min-time", f.minTime, "Minimum seconds per repetition (Google Benchmark; default 0.1)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--max-seconds-per-point", f.maxSeconds,
                 "Skip points predicted (by a pilot render) to take longer (default 30; 0 = no limit, no pilots)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--crops", f.crops,
                 "Measure a naive point over the budget by N concurrent crops, its time their sum (default 0: the "
                 "hardware threads; 1: never)")
      ->check(CLI::Range(0, 4096));
  app.add_option("--reference-engine", f.referenceEngine,
                 "Engine for the reference images (default auto: the fastest)");
  app.add_option("--reference-spp", f.referenceSpp, "Reference spp (default 4x the largest spp)")
      ->check(CLI::PositiveNumber);
  app.add_option("--reference-depth", f.referenceDepth, "Reference depth (default max(32, largest depth))")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--reference-min-weight", f.referenceMinWeight,
                 "Reference prunes branches of smaller path weight (default 1e-5; 0 = exact)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--no-reference", f.noReference, "Do not compare with a reference (e.g. for a tessellation ladder)");
}

void addRunOptions(CLI::App& app, Flags& f, RunOptions& opt) {
  app.add_option("--out", opt.outDir, "Output folder (CSV, JSON, images, manifest); re-running resumes it")
      ->capture_default_str();
  app.add_option("--machine", opt.machine, "Machine id recorded in every row (default: host name)");
  app.add_option("--heatmap-max", opt.heatmapMax, "Difference shown at the top of the heatmap colour ramp")
      ->capture_default_str();
  app.add_flag("--no-images", f.noImages, "Do not write images and heatmaps");
  app.add_flag("--list", opt.list, "Print the sweep points and whether each is recorded already; run nothing");
  app.add_flag("--remeasure", opt.remeasure,
               "Measure again the rows of the folder that another code version, machine, scene content or reference "
               "settings made (without it such a folder is refused)");
  CLI::Option* listOpt = app.add_flag("--list-engines", f.listEngines, "Print the engines of this build");
  app.add_flag("--json", f.listJson, "With --list-engines: every engine's registry row as JSON")->needs(listOpt);
  app.add_option("--shard", f.shardText,
                 "Run only shard K of N of the sweep's points (K/N, 1 <= K <= N; see `rtbench plan`)");
  app.add_option("--plan", f.planSource,
                 "With --shard: balance shards by the predicted costs of a plan JSON or an earlier results folder");
  app.add_flag("--no-busy-remeasure", f.noBusyRemeasure,
               "Do not measure the points timed on a busy machine once more when the sweep ends");
}

// Hidden flags the tests use; not part of the interface.
void addTestingOptions(CLI::App& app, RunOptions& opt) {
  app.add_flag("--force-crops-for-testing", opt.forceCrops, "Testing: measure every naive point by crops")->group("");
  app.add_flag("--warm-up-once", opt.warmUpOnce,
               "Warm up only the first point of each engine (rtbench target's batches)")
      ->group("");
  app.add_option("--code-version-for-testing", opt.codeVersion, "Testing: stand in for the build's code version")
      ->group("");
  app.add_flag("--busy-for-testing", opt.busyForTesting, "Testing: count every first measurement as busy")->group("");
  app.add_option("--pause-after-point-ms", opt.pauseAfterPointMs, "Testing: sleep after recording each point")
      ->group("");
  app.add_option("--wait-before-lock", opt.waitBeforeLock, "Testing: wait for this file before locking the folder")
      ->group("");
}

// The sweep file's settings; a mistake inside it is the user's (exit 1).
void loadSweeps(const Flags& f, RunOptions& opt) {
  if (f.sweepFile.empty()) {
    opt.sweeps = {Sweep{}};
    return;
  }
  SweepFile file = loadSweepFile(f.sweepFile);
  opt.sweeps = file.sweeps;
  if (file.repetitions) opt.repetitions = *file.repetitions;
  if (file.maxSecondsPerPoint) opt.maxSecondsPerPoint = *file.maxSecondsPerPoint;
  if (file.minTime) opt.minTime = *file.minTime;
  if (file.crops) opt.crops = *file.crops;
}

// Flags over every sweep of the file; a bad value is a command-line error (exit 2).
void applyFlags(const Flags& f, RunOptions& opt) {
  for (Sweep& s : opt.sweeps) {
    if (!f.engines.empty() && (s.engines = parseStringList(f.engines)).empty())
      throw rtb::Error("--engines: expected a comma-separated list of engines (or all)");
    if (!f.scenes.empty() && (s.scenes = parseStringList(f.scenes)).empty())
      throw rtb::Error("--scenes: expected a comma-separated list of scenes");
    if (!f.sizes.empty()) s.sizes = parseSizes(f.sizes, "--sizes");
    if (!f.depths.empty()) checkDepths(s.depths = parseUintList(f.depths, "--depths"), "--depths");
    if (!f.spp.empty()) checkSpps(s.spp = parseUintList(f.spp, "--spp"), "--spp");
    if (!f.threads.empty()) checkThreadCounts(s.threads = parseUintList(f.threads, "--threads"), "--threads");
    if (!f.offsets.empty()) {
      s.offsets.clear();
      for (const std::string& o : parseStringList(f.offsets)) s.offsets.push_back(parseOffset(o, "--offsets"));
    }
    if (!f.referenceEngine.empty()) s.reference.engine = f.referenceEngine;
    if (f.referenceSpp > 0) checkSpps({s.reference.spp = std::uint32_t(f.referenceSpp)}, "--reference-spp");
    if (f.referenceDepth >= 0)
      checkDepths({s.reference.maxDepth = std::uint32_t(f.referenceDepth)}, "--reference-depth");
    if (f.referenceMinWeight >= 0) s.reference.minWeight = float(f.referenceMinWeight);
    if (f.noReference) s.reference.enabled = false;
    if (s.reference.engine != "auto" && !findEngine(s.reference.engine))
      throw rtb::Error("--reference-engine: unknown engine '" + s.reference.engine + "'");
  }
  if (f.repetitions > 0) opt.repetitions = f.repetitions;
  if (f.maxSeconds >= 0) opt.maxSecondsPerPoint = f.maxSeconds;
  if (f.minTime >= 0) opt.minTime = f.minTime;
  if (f.crops >= 0) opt.crops = std::uint32_t(f.crops);
  opt.writeImages = !f.noImages;
  opt.remeasureBusy = !f.noBusyRemeasure;
}

// This shard's points of the plan; a shard fixes the reference engine, since "auto" (the fastest by
// pilot timings) could pick different engines in different shards and grade them differently.
void setUpShard(const Flags& f, const ShardSpec& shard, RunOptions& opt) {
  const Plan plan = partition(planPoints(opt.sweeps), shard.count,
                              f.planSource.empty() ? Predictions{} : loadPredictions(f.planSource));
  opt.shardKeys = shardKeys(plan, shard.index);
  for (Sweep& s : opt.sweeps)
    if (s.reference.engine == "auto") s.reference.engine = fixedReferenceEngine();
  if (!opt.list) recordShard(opt.outDir, shard, plan, f.planSource);
}

int listTheEngines(bool json) {
  if (json) {
    std::cout << engineListJson();
    return 0;
  }
  for (const EngineInfo& e : knownEngines()) std::cout << e.spec << (e.built ? "" : "  (" + e.note + ")") << "\n";
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  if (const std::optional<int> rc = runSubcommand(argc, argv)) return *rc;
  // Google Benchmark's own flags pass through untouched.
  std::vector<std::string> benchmarkFlags;
  std::vector<char*> args;
  std::string commandLine;
  for (int i = 0; i < argc; ++i) {
    commandLine += (i ? " " : "") + std::string(argv[i]);
    if (i > 0 && std::string(argv[i]).rfind("--benchmark_", 0) == 0)
      benchmarkFlags.push_back(argv[i]);
    else
      args.push_back(argv[i]);
  }
  CLI::App app{"rtbench: time, rays and image error of each engine across depth and spp sweeps"};
  Flags f;
  RunOptions opt;
  addSweepOptions(app, f);
  addRunOptions(app, f, opt);
  addTestingOptions(app, opt);
  app.footer("Google Benchmark flags (--benchmark_filter=..., --benchmark_format=...) are passed through.");
  try {
    int n = int(args.size());
    app.parse(n, args.data());
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (f.listEngines) return listTheEngines(f.listJson);
  try {
    loadSweeps(f, opt);
  } catch (const rtb::Error& e) {
    std::cerr << "rtbench: " << e.what() << "\n";
    return 1;
  }
  std::optional<ShardSpec> shard;
  try {
    applyFlags(f, opt);
    opt.benchmarkFlags = benchmarkFlags;
    opt.commandLine = commandLine;
    // Given but empty is an error, not "no shard": `--shard "$K/$N"` with both unset must not run it all.
    if (app.count("--plan") && f.planSource.empty()) throw rtb::Error("--plan: empty path");
    if (app.count("--plan") && !app.count("--shard")) throw rtb::Error("--plan: only meaningful with --shard K/N");
    if (app.count("--shard")) shard = parseShard(f.shardText);
  } catch (const rtb::Error& e) {
    std::cerr << "rtbench: " << e.what() << "\n";
    return 2;
  }
  if (shard) {
    try {
      setUpShard(f, *shard, opt);
    } catch (const rtb::Error& e) {
      std::cerr << "rtbench: " << e.what() << "\n";
      return 1;
    }
  }
  return runSweep(opt);
}
