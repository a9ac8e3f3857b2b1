// The tidy results table: one CSV row per sweep point (settings, status, statistics, counters,
// errors, machine), keyed by SweepPoint::key(). Every change rewrites the whole file atomically, so
// an interrupted run leaves the previous complete table and never a torn or duplicated row.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace rtb::bench {

// The columns added after the schema's first committed tables, which a table may lack (read as
// empty: unknown): the contention of a timed point (rtbench_point.h's busy rule).
struct ColumnName {
  const char* name;
};
inline constexpr ColumnName kContentionColumns[] = {{"cpu_s"}, {"cpu_per_wall"}, {"load_1m"}, {"cpus"}, {"busy"}};

// The schema, in column order. Scripts (scripts/plot.py) read columns by name.
const std::vector<std::string>& tableColumns();

using Row = std::map<std::string, std::string>;

// A number as the table (and rtbench's messages) write it: %.*g, or "nan", "inf", "-inf".
std::string csvNumber(double v, int digits = 6);

class ResultTable {
 public:
  // Loads `path` if it exists (a missing file is an empty table). Throws rtb::Error when the file
  // is not a table of this schema or was cut short (does not end with a newline).
  void load(const std::string& path);
  // Writes the table to `path` atomically. Throws rtb::Error on I/O failure.
  void save(const std::string& path) const;

  const Row* find(const std::string& key) const;
  // Inserts the row, or replaces the row with the same key in place. Unknown columns are a
  // programming error.
  void upsert(const Row& row);
  // Removes the row with this key; false when there is none.
  bool erase(const std::string& key);
  const std::vector<Row>& rows() const { return m_rows; }

  std::string toCsv() const;
  static std::vector<std::vector<std::string>> parseCsv(const std::string& text, const std::string& where);

 private:
  std::vector<Row> m_rows;
};

}  // namespace rtb::bench
