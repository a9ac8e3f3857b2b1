#include "rtbench_table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtbench_point.h"
#include "rtbench_row.h"
#include "rtbench_sweep.h"

namespace rtb::bench {

std::string csvNumber(double v, int digits) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// The columns in their committed order (results/ reads them by this header, byte for byte); the
// rays, time statistics and error metrics from their one list each.
const std::vector<std::string>& tableColumns() {
  static const std::vector<std::string> kColumns = [] {
    std::vector<std::string> c;
    auto add = [&c](std::initializer_list<const char*> names) { c.insert(c.end(), names.begin(), names.end()); };
    auto addEach = [&c](const std::string& prefix, const auto& list) {
      for (const auto& entry : list) c.push_back(prefix + entry.name);
    };
    // identity and outcome
    add({"key", "status", "note", "machine", "timestamp"});
    // provenance: the build that measured the row
    add({"commit", "code_version"});
    // settings
    add({"scene", "scene_hash", "triangles", "engine", "engine_name", "device", "width", "height", "spp", "max_depth",
         "offset", "bias", "seed", "threads", "threads_used", "crops"});
    // timing statistics over the repetitions (per render, milliseconds)
    add({"repetitions", "iterations", "predicted_s"});
    addEach("time_ms_", kTimeStats);
    add({"build_ms", "render_ms", "wall_ms", "gpu_ms_mean", "gpu_ms_median"});
    // contention: the CPU time and load the timed renders ran under, and the busy verdict
    addEach("", kContentionColumns);
    // rays
    addEach("rays_", kRayKinds);
    add({"rays_total", "mrays_per_s"});
    // error against the reference
    add({"ref_hash", "ref_engine", "ref_spp", "ref_depth", "ref_seed", "ref_offset", "ref_min_weight"});
    addEach("ref_", kErrorMetrics);
    // agreement with the naive engine at the same settings
    addEach("naive_", kErrorMetrics);
    add({"naive_rays_match"});
    // files
    add({"nonfinite_pixels", "image", "image_checksum", "heatmap_ref", "heatmap_naive"});
    return c;
  }();
  return kColumns;
}

namespace {

std::string escape(const std::string& v) {
  if (v.find_first_of(",\"\n\r") == std::string::npos) return v;
  std::string out = "\"";
  for (char c : v) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

std::vector<std::vector<std::string>> ResultTable::parseCsv(const std::string& text, const std::string& where) {
  std::vector<std::vector<std::string>> records;
  std::vector<std::string> record;
  std::string field;
  bool quoted = false, fieldStarted = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"')
        field += '"', ++i;
      else if (c == '"')
        quoted = false;
      else
        field += c;
    } else if (c == '"') {
      quoted = true, fieldStarted = true;
    } else if (c == ',') {
      record.push_back(field), field.clear(), fieldStarted = true;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      if (fieldStarted || !field.empty() || !record.empty()) record.push_back(field);
      if (!record.empty()) records.push_back(record);
      record.clear(), field.clear(), fieldStarted = false;
    } else {
      field += c, fieldStarted = true;
    }
  }
  if (quoted) throw Error(where + ": unterminated quoted field");
  if (fieldStarted || !field.empty() || !record.empty()) {
    record.push_back(field);
    records.push_back(record);
  }
  return records;
}

void ResultTable::load(const std::string& path) {
  m_rows.clear();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return;
  const std::string text = readRegularFile(path, std::uint64_t(4) << 30);
  // Every save ends with a newline: a file that does not was cut short, maybe inside a field that
  // would still parse.
  if (!text.empty() && text.back() != '\n')
    throw Error(path + ": ends inside a row (truncated); restore it or move it away");
  const auto records = parseCsv(text, path);
  if (records.empty()) return;
  const std::vector<std::string>& header = records[0];
  // Tables from before the contention columns: the same schema without them (unknown, not busy).
  std::vector<std::string> older;
  for (const std::string& c : tableColumns())
    if (std::none_of(std::begin(kContentionColumns), std::end(kContentionColumns),
                     [&c](const ColumnName& n) { return c == n.name; }))
      older.push_back(c);
  if (header != tableColumns() && header != older) {
    std::string missing;
    for (const std::string& c : tableColumns())
      if (std::find(header.begin(), header.end(), c) == header.end()) missing += (missing.empty() ? "" : ", ") + c;
    throw Error(path + ": written by another rtbench version" +
                (missing.empty() ? std::string() : " (no column " + missing + ")") +
                ", so its rows cannot be resumed; move it away or use another --out");
  }
  for (std::size_t r = 1; r < records.size(); ++r) {
    if (records[r].size() != header.size())
      throw Error(path + ": row " + std::to_string(r + 1) + " has " + std::to_string(records[r].size()) +
                  " fields, expected " + std::to_string(header.size()));
    Row row;
    for (const std::string& c : tableColumns()) row[c] = "";
    for (std::size_t c = 0; c < header.size(); ++c) row[header[c]] = records[r][c];
    row["key"] = currentKey(row["key"]);  // rows of older versions named the reference engine
    upsert(row);
  }
}

std::string ResultTable::toCsv() const {
  std::ostringstream o;
  const auto& cols = tableColumns();
  for (std::size_t c = 0; c < cols.size(); ++c) o << (c ? "," : "") << cols[c];
  o << "\n";
  for (const Row& row : m_rows) {
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const auto it = row.find(cols[c]);
      o << (c ? "," : "") << escape(it == row.end() ? std::string() : it->second);
    }
    o << "\n";
  }
  return o.str();
}

void ResultTable::save(const std::string& path) const { writeFileAtomic(path, toCsv()); }

const Row* ResultTable::find(const std::string& key) const {
  for (const Row& row : m_rows)
    if (row.at("key") == key) return &row;
  return nullptr;
}

bool ResultTable::erase(const std::string& key) {
  const auto it = std::find_if(m_rows.begin(), m_rows.end(), [&](const Row& r) { return r.at("key") == key; });
  if (it == m_rows.end()) return false;
  m_rows.erase(it);
  return true;
}

void ResultTable::upsert(const Row& row) {
  const auto& cols = tableColumns();
  for (const auto& [name, value] : row) RTB_CHECK(std::find(cols.begin(), cols.end(), name) != cols.end());
  RTB_CHECK(row.count("key") && !row.at("key").empty());
  Row full;
  for (const std::string& c : cols) {
    const auto it = row.find(c);
    full[c] = it == row.end() ? std::string() : it->second;
  }
  for (Row& existing : m_rows)
    if (existing.at("key") == full.at("key")) {
      existing = full;
      return;
    }
  m_rows.push_back(full);
}

}  // namespace rtb::bench
