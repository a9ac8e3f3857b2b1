// What an output folder's rows mean to a sweep resumed on it: which points are still to run, and
// which rows it must not reuse (measured by another code version or machine, or of one of its
// points with other reference settings or scene content).
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "rtbench_sweep.h"
#include "rtbench_table.h"

namespace rtb::bench {

struct StaleRows {
  std::vector<std::string> keys;  // rows to refuse
  std::vector<std::string> what;  // how they differ, each way once, in the order first met
  // The first three ways, then "and N more".
  std::string summary() const;
};

// sceneHashes: scene spec -> sceneContentHash of this run (empty: did not load, not compared).
StaleRows findStaleRows(const ResultTable& table, const std::vector<SweepPoint>& points,
                        const std::map<std::string, std::string>& sceneHashes, const std::string& codeVersion,
                        const std::string& machine);

// A "skipped" row's point is not run again while the budget still skips it: the row's prediction
// checked against this run's budget (repetitions, crops and seconds). A larger budget runs it.
using StillSkipped = std::function<bool(const Row& row, const SweepPoint& point)>;

// The indices of the points without an "ok" row, less those `stillSkipped` keeps (when given).
std::vector<std::size_t> pointsToRun(const ResultTable& table, const std::vector<SweepPoint>& points,
                                     const StillSkipped& stillSkipped = {});

// A point's state for --list: "todo" (no row), "stale" (a row of another code version: no result of
// this build), else the row's status.
std::string listedStatus(const Row* row, const std::string& codeVersion);

}  // namespace rtb::bench
