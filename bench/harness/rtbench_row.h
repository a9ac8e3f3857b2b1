// The CSV row of one sweep point (rtbench_table.h's schema): its settings and provenance, and
// either its outcome (skipped, error) or its statistics over the repetitions, rays and errors.
#pragma once

#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "rtbench_point.h"
#include "rtbench_sweep.h"
#include "rtbench_table.h"

namespace rtb::bench {

// What a row records beside the point and its measurement.
struct RowContext {
  std::string machine, commit, codeVersion, sceneHash;
  std::string cpuModel;  // the device of a CPU engine that names none
  bool gpu = false;
  std::string timestamp;
};

// A point's time per render over its repetitions, in milliseconds: Google Benchmark's aggregates
// (mean, median, stddev, and the custom min and max); one repetition is all of them, stddev 0.
struct TimeStats {
  double mean = 0, median = 0, stddev = 0, min = 0, max = 0;
};
// The one list of them, in column order: aggregate NAME is column time_ms_NAME of rtbench.csv.
struct TimeStatInfo {
  const char* name;
  double TimeStats::*value;
};
inline constexpr TimeStatInfo kTimeStats[] = {{"mean", &TimeStats::mean},
                                              {"median", &TimeStats::median},
                                              {"stddev", &TimeStats::stddev},
                                              {"min", &TimeStats::min},
                                              {"max", &TimeStats::max}};
TimeStats timeStatistics(const std::vector<benchmark::BenchmarkReporter::Run>& runs);

// The row of `p`. runs: the repetitions Google Benchmark reported for it (iterations, then its
// aggregates); any in error makes the row "skipped" (by the budget) or "error", with the note.
Row pointRow(const SweepPoint& p, const PointState& st, const RowContext& c,
             const std::vector<benchmark::BenchmarkReporter::Run>& runs);

// Whether a row recorded exactly these rays of each kind.
bool sameRays(const Row& row, const RayCounts& rays);

}  // namespace rtb::bench
