#include "rtbench_row.h"

#include <algorithm>

#include "rtb/error.h"
#include "rtbench_gbench.h"

namespace rtb::bench {

namespace {

void putErrors(Row& row, const std::string& prefix, const ErrorSet& e) {
  if (!e.valid) return;
  for (const ErrorMetric& m : kErrorMetrics) row[prefix + "_" + m.name] = csvNumber(m.of(e), 8);
}

void putSettings(Row& row, const SweepPoint& p, const PointState& st, const RowContext& c) {
  row["key"] = p.key();
  row["machine"] = c.machine;
  row["commit"] = c.commit;
  row["code_version"] = c.codeVersion;
  row["timestamp"] = c.timestamp;
  row["scene"] = p.scene;
  row["scene_hash"] = c.sceneHash;
  row["triangles"] = st.triangles ? std::to_string(st.triangles) : "";
  row["engine"] = p.engine;
  row["engine_name"] = st.engineName;
  // CPU engines may leave the device empty: it is this host's CPU.
  row["device"] = !st.device.empty() || c.gpu || st.engineName.empty() ? st.device : c.cpuModel;
  row["width"] = std::to_string(p.width);
  row["height"] = std::to_string(p.height);
  row["spp"] = std::to_string(p.spp);
  row["max_depth"] = std::to_string(p.maxDepth);
  row["offset"] = offsetName(p.offset);
  row["bias"] = csvNumber(p.bias, 9);
  row["seed"] = std::to_string(p.seed);
  row["threads"] = std::to_string(p.threads);
  row["threads_used"] = st.engineName.empty() ? "" : std::to_string(st.threadsUsed);
  // 1: a whole render per timed render; N: measured by N crops, its time their sum (rtbench_pilot.h).
  row["crops"] = st.engineName.empty() ? "" : std::to_string(st.crops);
  row["predicted_s"] = st.predictedSeconds >= 0 ? csvNumber(st.predictedSeconds, 4) : "";
  if (p.reference) {
    row["ref_hash"] = st.referenceHash;
    row["ref_engine"] = st.referenceEngine;
    row["ref_spp"] = std::to_string(p.reference->spp);
    row["ref_depth"] = std::to_string(p.reference->maxDepth);
    row["ref_seed"] = std::to_string(p.reference->seed);
    row["ref_offset"] = offsetName(p.reference->offset);
    row["ref_min_weight"] = csvNumber(p.referenceMinWeight, 9);
  }
}

// CPU time per timed render call, its share of the calls' wall time, the load and CPUs, and the
// verdict of the busy rule (empty where it cannot tell: unknown, not busy).
void putContention(Row& row, const PointState& st, bool gpu) {
  if (st.timedCalls == 0) return;
  row["cpu_s"] = csvNumber(st.cpuSeconds / st.timedCalls, 6);
  row["cpu_per_wall"] = st.callSeconds > 0 ? csvNumber(st.cpuSeconds / st.callSeconds, 4) : "";
  row["load_1m"] = st.loadMax >= 0 ? csvNumber(st.loadMax, 4) : "";
  row["cpus"] = st.cpus ? std::to_string(st.cpus) : "";
  const BusyVerdict b = busyVerdict(st, gpu);
  row["busy"] = !b.known ? "" : b.busy ? "yes" : "no";
}

// The aggregate of this name, or the single repetition when there are none.
const benchmark::BenchmarkReporter::Run& aggregate(const std::vector<benchmark::BenchmarkReporter::Run>& runs,
                                                   const std::string& name) {
  for (const auto& r : runs)
    if (r.run_type == benchmark::BenchmarkReporter::Run::RT_Aggregate && r.aggregate_name == name) return r;
  RTB_CHECK(runs.size() == 1 && runs.front().run_type == benchmark::BenchmarkReporter::Run::RT_Iteration);
  return runs.front();
}

}  // namespace

TimeStats timeStatistics(const std::vector<benchmark::BenchmarkReporter::Run>& runs) {
  TimeStats t;
  for (const TimeStatInfo& s : kTimeStats) {
    const auto& run = aggregate(runs, s.name);
    // The stddev of one repetition is 0 (its time is the only one).
    const bool single = run.run_type != benchmark::BenchmarkReporter::Run::RT_Aggregate;
    t.*s.value = single && std::string(s.name) == "stddev" ? 0.0 : runMilliseconds(run);
  }
  return t;
}

bool sameRays(const Row& row, const RayCounts& rays) {
  for (const RayKindInfo& k : kRayKinds)
    if (row.at(std::string("rays_") + k.name) != std::to_string(rays.*k.count)) return false;
  return true;
}

Row pointRow(const SweepPoint& p, const PointState& st, const RowContext& c,
             const std::vector<benchmark::BenchmarkReporter::Run>& runs) {
  Row row;
  putSettings(row, p, st, c);
  const bool failed = std::any_of(runs.begin(), runs.end(), [](const auto& r) { return r.error_occurred; });
  if (failed) {
    row["status"] = st.skipped ? "skipped" : "error";
    row["note"] = st.failure.empty() ? runs.front().error_message : st.failure;
    return row;
  }
  double iterations = 0;
  std::size_t repetitions = 0;
  for (const auto& r : runs)
    if (r.run_type == benchmark::BenchmarkReporter::Run::RT_Iteration)
      iterations += double(r.iterations), ++repetitions;
  const TimeStats t = timeStatistics(runs);
  const benchmark::UserCounters& counters = aggregate(runs, "mean").counters;
  auto counterMean = [&](const std::string& name) { return counters.count(name) ? double(counters.at(name)) : 0.0; };
  row["status"] = "ok";
  std::string note;
  if (!st.raysStable) note += (note.empty() ? "" : "; ") + std::string("ray counts varied between renders");
  if (st.nonFinite) note += (note.empty() ? "" : "; ") + std::to_string(st.nonFinite) + " non-finite pixels";
  if (!st.naiveNote.empty()) note += (note.empty() ? "" : "; ") + st.naiveNote;
  row["note"] = note;
  row["repetitions"] = std::to_string(repetitions);
  row["iterations"] = csvNumber(iterations, 12);
  for (const TimeStatInfo& s : kTimeStats) row[std::string("time_ms_") + s.name] = csvNumber(t.*s.value, 8);
  row["build_ms"] = csvNumber(counterMean("build_ms"), 8);
  row["render_ms"] = csvNumber(counterMean("render_ms"), 8);
  row["wall_ms"] = csvNumber(counterMean("wall_ms"), 8);
  // A GPU's timestamp time, over the repetitions as time_ms_* are; empty for CPU engines.
  if (counters.count("gpu_ms")) {
    row["gpu_ms_mean"] = csvNumber(counterMean("gpu_ms"), 8);
    row["gpu_ms_median"] = csvNumber(double(aggregate(runs, "median").counters.at("gpu_ms")), 8);
  }
  putContention(row, st, c.gpu);
  for (const RayKindInfo& k : kRayKinds) row[std::string("rays_") + k.name] = std::to_string(st.rays.*k.count);
  row["rays_total"] = std::to_string(st.rays.total());
  row["mrays_per_s"] = csvNumber(double(st.rays.total()) / (t.mean * 1e-3) / 1e6, 8);
  putErrors(row, "ref", st.vsReference);
  putErrors(row, "naive", st.vsNaive);
  row["naive_rays_match"] = st.naiveRaysMatch;
  row["nonfinite_pixels"] = std::to_string(st.nonFinite);
  row["image"] = st.imagePath;
  row["image_checksum"] = st.imageChecksum;
  row["heatmap_ref"] = st.heatmapRefPath;
  row["heatmap_naive"] = st.heatmapNaivePath;
  return row;
}

}  // namespace rtb::bench
