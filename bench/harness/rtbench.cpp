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

int main(int argc, char** argv) {
  using namespace rtb::bench;
  // Subcommands: `rtbench plan ...` and `rtbench merge ...` (see rtbench_shard.h, rtbench_merge.h).
  if (argc > 1 && std::string(argv[1]) == "plan") return runPlanCommand(argc - 1, argv + 1);
  if (argc > 1 && std::string(argv[1]) == "merge") return runMergeCommand(argc - 1, argv + 1);
  // `rtbench target ...` or `rtbench --target-error E ...` (rtbench_target.h) runs sweeps by this binary.
  std::error_code ec;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (argc > 1 && std::string(argv[1]) == "target") return runTargetCommand(argc - 1, argv + 1, ec ? argv[0] : self);
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]).rfind("--target-error", 0) == 0) return runTargetCommand(argc, argv, ec ? argv[0] : self);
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
  std::string shardText, planSource;
  std::string sweepFile, engines, scenes, sizes, depths, spp, threads, offsets, referenceEngine;
  int repetitions = 0, referenceSpp = -1, referenceDepth = -1, crops = -1;
  double maxSeconds = -1, minTime = -1, referenceMinWeight = -1;
  RunOptions opt;
  std::optional<ShardSpec> shard;
  bool noImages = false, noReference = false, listEngines = false;
  app.add_option("--sweep", sweepFile, "JSON sweep file (see bench/sweeps/)")->check(CLI::ExistingFile);
  app.add_option("--engines", engines,
                 "Comma-separated engines: all (= " + rtb::bench::engineNames(true) + ", those this build has), " +
                     rtb::bench::engineNames());
  app.add_option("--scenes", scenes, "Comma-separated scene specs (e.g. pen-glass,pen-glass:tess=4)");
  app.add_option("--sizes", sizes, "Comma-separated image sizes WxH");
  app.add_option("--depths", depths, "Comma-separated max depths");
  app.add_option("--spp", spp, "Comma-separated samples per pixel");
  app.add_option("--threads", threads, "Comma-separated thread counts for multi-threaded engines (0 = all cores)");
  app.add_option("--offsets", offsets, "Comma-separated offset modes: bias, robust");
  app.add_option("--repetitions", repetitions, "Timed repetitions per point (default 3)")->check(CLI::PositiveNumber);
  app.add_option("--min-time", minTime, "Minimum seconds per repetition (Google Benchmark; default 0.1)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--max-seconds-per-point", maxSeconds,
                 "Skip points predicted (by a pilot render) to take longer (default 30; 0 = no limit, no pilots)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--crops", crops,
                 "Measure a naive point over the budget by N concurrent crops, its time their sum (default 0: the "
                 "hardware threads; 1: never)")
      ->check(CLI::Range(0, 4096));
  app.add_flag("--force-crops-for-testing", opt.forceCrops, "Testing: measure every naive point by crops")->group("");
  app.add_option("--reference-engine", referenceEngine, "Engine for the reference images (default auto: the fastest)");
  app.add_option("--reference-spp", referenceSpp, "Reference spp (default 4x the largest spp)")
      ->check(CLI::PositiveNumber);
  app.add_option("--reference-depth", referenceDepth, "Reference depth (default max(32, largest depth))")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--reference-min-weight", referenceMinWeight,
                 "Reference prunes branches of smaller path weight (default 1e-5; 0 = exact)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--no-reference", noReference, "Do not compare with a reference (e.g. for a tessellation ladder)");
  app.add_option("--out", opt.outDir, "Output folder (CSV, JSON, images, manifest); re-running resumes it")
      ->capture_default_str();
  app.add_option("--machine", opt.machine, "Machine id recorded in every row (default: host name)");
  app.add_option("--heatmap-max", opt.heatmapMax, "Difference shown at the top of the heatmap colour ramp")
      ->capture_default_str();
  app.add_flag("--no-images", noImages, "Do not write images and heatmaps");
  app.add_flag("--list", opt.list, "Print the sweep points and whether each is recorded already; run nothing");
  app.add_flag("--remeasure", opt.remeasure,
               "Measure again the rows of the folder that another code version, machine, scene content or reference "
               "settings made (without it such a folder is refused)");
  app.add_option("--code-version-for-testing", opt.codeVersion, "Testing: stand in for the build's code version")
      ->group("");
  bool listJson = false;
  CLI::Option* listOpt = app.add_flag("--list-engines", listEngines, "Print the engines of this build");
  app.add_flag("--json", listJson, "With --list-engines: every engine's registry row as JSON")->needs(listOpt);
  app.add_option("--shard", shardText,
                 "Run only shard K of N of the sweep's points (K/N, 1 <= K <= N; see `rtbench plan`)");
  app.add_option("--plan", planSource,
                 "With --shard: balance shards by the predicted costs of a plan JSON or an earlier results folder");
  app.add_option("--pause-after-point-ms", opt.pauseAfterPointMs, "Testing: sleep after recording each point")
      ->group("");
  app.add_option("--wait-before-lock", opt.waitBeforeLock, "Testing: wait for this file before locking the folder")
      ->group("");
  app.footer("Google Benchmark flags (--benchmark_filter=..., --benchmark_format=...) are passed through.");
  try {
    int n = int(args.size());
    app.parse(n, args.data());
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (listEngines && listJson) {
    std::cout << engineListJson();
    return 0;
  }
  if (listEngines) {
    for (const EngineInfo& e : knownEngines()) std::cout << e.spec << (e.built ? "" : "  (" + e.note + ")") << "\n";
    return 0;
  }

  // A mistake inside a sweep file is a user error (1); a bad flag value a command-line error (2).
  try {
    if (!sweepFile.empty()) {
      SweepFile file = loadSweepFile(sweepFile);
      opt.sweeps = file.sweeps;
      if (file.repetitions) opt.repetitions = *file.repetitions;
      if (file.maxSecondsPerPoint) opt.maxSecondsPerPoint = *file.maxSecondsPerPoint;
      if (file.minTime) opt.minTime = *file.minTime;
      if (file.crops) opt.crops = *file.crops;
    } else {
      opt.sweeps = {Sweep{}};
    }
  } catch (const rtb::Error& e) {
    std::cerr << "rtbench: " << e.what() << "\n";
    return 1;
  }
  try {
    for (Sweep& s : opt.sweeps) {
      if (!engines.empty() && (s.engines = parseStringList(engines)).empty())
        throw rtb::Error("--engines: expected a comma-separated list of engines (or all)");
      if (!scenes.empty() && (s.scenes = parseStringList(scenes)).empty())
        throw rtb::Error("--scenes: expected a comma-separated list of scenes");
      if (!sizes.empty()) s.sizes = parseSizes(sizes, "--sizes");
      if (!depths.empty()) checkDepths(s.depths = parseUintList(depths, "--depths"), "--depths");
      if (!spp.empty()) checkSpps(s.spp = parseUintList(spp, "--spp"), "--spp");
      if (!threads.empty()) checkThreadCounts(s.threads = parseUintList(threads, "--threads"), "--threads");
      if (!offsets.empty()) {
        s.offsets.clear();
        for (const std::string& o : parseStringList(offsets)) s.offsets.push_back(parseOffset(o, "--offsets"));
      }
      if (!referenceEngine.empty()) s.reference.engine = referenceEngine;
      if (referenceSpp > 0) checkSpps({s.reference.spp = std::uint32_t(referenceSpp)}, "--reference-spp");
      if (referenceDepth >= 0) checkDepths({s.reference.maxDepth = std::uint32_t(referenceDepth)}, "--reference-depth");
      if (referenceMinWeight >= 0) s.reference.minWeight = float(referenceMinWeight);
      if (noReference) s.reference.enabled = false;
      if (s.reference.engine != "auto" && !findEngine(s.reference.engine))
        throw rtb::Error("--reference-engine: unknown engine '" + s.reference.engine + "'");
    }
    if (repetitions > 0) opt.repetitions = repetitions;
    if (maxSeconds >= 0) opt.maxSecondsPerPoint = maxSeconds;
    if (minTime >= 0) opt.minTime = minTime;
    if (crops >= 0) opt.crops = std::uint32_t(crops);
    opt.writeImages = !noImages;
    opt.benchmarkFlags = benchmarkFlags;
    opt.commandLine = commandLine;
    // Given but empty is an error, not "no shard": `--shard "$K/$N"` with both unset must not run it all.
    if (app.count("--plan") && planSource.empty()) throw rtb::Error("--plan: empty path");
    if (app.count("--plan") && !app.count("--shard")) throw rtb::Error("--plan: only meaningful with --shard K/N");
    if (app.count("--shard")) shard = parseShard(shardText);
  } catch (const rtb::Error& e) {
    std::cerr << "rtbench: " << e.what() << "\n";
    return 2;
  }
  if (shard) {
    try {
      const Plan plan = partition(planPoints(opt.sweeps), shard->count,
                                  planSource.empty() ? Predictions{} : loadPredictions(planSource));
      opt.shardKeys = shardKeys(plan, shard->index);
      // Shards must grade against the same reference image: "auto" (the fastest by pilot timings)
      // could pick different engines in different shards, so a shard fixes it.
      for (Sweep& s : opt.sweeps)
        if (s.reference.engine == "auto") s.reference.engine = findEngine("embree")->built ? "embree" : "naive";
      if (!opt.list) recordShard(opt.outDir, *shard, plan, planSource);
    } catch (const rtb::Error& e) {
      std::cerr << "rtbench: " << e.what() << "\n";
      return 1;
    }
  }
  return runSweep(opt);
}
