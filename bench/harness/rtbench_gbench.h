// rtbench's side of Google Benchmark: the reporter that shows what --benchmark_format and
// --benchmark_color ask for, keeps this run's JSON complete on disk after every point (an
// interrupted run leaves valid JSON of the points it finished), and hands each point to the harness.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

namespace rtb::bench {

// The --benchmark_* flags rtbench itself must honour (the rest go to Google Benchmark as given).
struct GbenchFlags {
  std::string format = "console";  // --benchmark_format: console | json | csv
  std::optional<bool> colour;      // --benchmark_color: true/false; unset or auto: decide by the terminal
  bool tabular = false;            // --benchmark_counters_tabular
  std::string out;                 // --benchmark_out (written by Google Benchmark itself)
};

// Throws rtb::Error on a value Google Benchmark would not accept (e.g. --benchmark_format=xml).
GbenchFlags parseGbenchFlags(const std::vector<std::string>& flags);

// Colour on the console: an explicit --benchmark_color wins; otherwise only on a terminal (stdout)
// whose TERM is set and not "dumb", and never when NO_COLOR is set (https://no-color.org).
bool consoleColour(const GbenchFlags& flags);

// Hands Google Benchmark the flags (as if after argv[0] "rtbench") and the run's context (name,
// value). False when it refuses an argument (it says which on stderr).
bool initializeGbench(const std::vector<std::string>& flags,
                      const std::vector<std::pair<std::string, std::string>>& context);

// The --benchmark_filter to run with: the user's, except that "all", "." and none become ".*".
// Google Benchmark 1.7.1 reserves room for exactly one more instance per benchmark found when the
// filter is "." (its own spelling of "all"), reallocating and copying every instance so far:
// quadratic in the points (10^5 points: no first point after 11 minutes). ".*" matches the same.
std::string gbenchFilter();

// Registers one sweep point: `repetitions` of manual time, in microseconds, for at least minTime
// seconds each (0: one iteration), with min and max beside Google Benchmark's own statistics.
void registerPoint(const std::string& name, int repetitions, double minTime,
                   std::function<void(benchmark::State&)> body);

// The name of one run's Google Benchmark JSON, from its start (utcNow()) and its index in the
// manifest, so that no run overwrites another's: benchmark-20240131T123456Z-run3.json.
std::string gbenchJsonName(std::string started, std::size_t runIndex);

// Milliseconds of one run (Google Benchmark reports in the benchmark's own unit).
double runMilliseconds(const benchmark::BenchmarkReporter::Run& run);

// Shows the runs as the flags ask, keeps the JSON on disk, and hands each point's runs to the
// harness once they are complete: its repetitions, then the aggregates Google Benchmark computed
// from them (mean, median, stddev, cv, min, max), which come only from two successful ones on.
class RtbenchReporter : public benchmark::BenchmarkReporter {
 public:
  using PointDone = std::function<void(const std::vector<Run>& runs)>;
  RtbenchReporter(const GbenchFlags& flags, std::string jsonPath, PointDone pointDone);
  bool ReportContext(const Context& context) override;
  void ReportRuns(const std::vector<Run>& runs) override;
  void Finalize() override;
  // One run may take several RunSpecifiedBenchmarks calls (the busy points measured again): then the
  // display shows its context once and is finalized by finish(), so --benchmark_format=json still
  // prints one document.
  void holdFinalize() { m_hold = true; }
  void finish();

 private:
  void rewriteJson();
  void handOver();
  std::unique_ptr<benchmark::BenchmarkReporter> m_display;
  std::string m_jsonPath;
  PointDone m_pointDone;
  std::optional<Context> m_context;
  std::vector<Run> m_runs;
  std::vector<Run> m_point;  // the point whose aggregates are still to come
  bool m_hold = false, m_shown = false, m_finalizePending = false;
};

}  // namespace rtb::bench
