// The rtbench sweep: every point rendered in-process under Google Benchmark, its result appended to
// the tidy CSV as soon as it is measured (so an interrupted sweep resumes where it stopped), images
// and difference heatmaps written next to it, and manifest.json describing the run.
#pragma once

#include <optional>
#include <set>
#include <string>
#include <vector>

#include "rtbench_sweep.h"

namespace rtb::bench {

struct RunOptions {
  std::vector<Sweep> sweeps;
  std::string outDir = "rtbench-out";
  int repetitions = 3;
  double minTime = 0.1;            // Google Benchmark minimum time per repetition, seconds
  double maxSecondsPerPoint = 30;  // 0: no budget (and no pilot renders)
  // Naive points over the budget are measured by this many concurrent crops (0: the hardware
  // threads; 1: never); forceCrops measures every naive point so (testing).
  std::uint32_t crops = 0;
  bool forceCrops = false;
  std::string machine;  // machine id in the CSV; empty: the host name
  bool list = false;    // print the points and their state, run nothing
  // Rows of the folder that another code version, machine, scene content or reference settings
  // made refuse the run; with remeasure they are dropped and their points measured again.
  bool remeasure = false;
  std::string codeVersion;  // testing: stands in for the build's code version; empty: the build's
  bool writeImages = true;
  // Only the first point of each engine configuration gets a warm-up render (later ones find it
  // warm): `rtbench target`'s batches, which take no pilots either.
  bool warmUpOnce = false;
  double heatmapMax = 0.25;   // difference that maps to the top of the heatmap colour ramp
  int pauseAfterPointMs = 0;  // testing: sleep after each recorded point (to be killed there)
  // Points measured busy are measured once more when the sweep ends (docs/harness.md, the busy rule).
  bool remeasureBusy = true;
  bool busyForTesting = false;  // testing: every first measurement counts as busy
  // Testing: before taking the folder lock, create this path + ".waiting" and wait until the path
  // exists (so a test can let another run go first at exactly that moment).
  std::string waitBeforeLock;
  std::vector<std::string> benchmarkFlags;  // passed to Google Benchmark (--benchmark_*)
  std::string commandLine;
  // A shard (--shard K/N): only the points with these keys are listed, run and counted.
  std::optional<std::set<std::string>> shardKeys;
};

// Runs (or lists) the sweep. Returns the process exit code: 0 when every point was measured or
// skipped by the budget, 1 when a point failed or on a user error (one line on stderr), e.g. a
// folder whose rows another code version, machine, scene content or reference settings measured.
int runSweep(const RunOptions& options);

// The file names inside an output folder.
inline constexpr const char* kTableFile = "rtbench.csv";
inline constexpr const char* kManifestFile = "manifest.json";

}  // namespace rtb::bench
