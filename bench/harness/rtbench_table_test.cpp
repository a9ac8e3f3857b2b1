#include "rtbench_table.h"

#include <filesystem>
#include <fstream>
#include <set>

#include <unistd.h>

#include <gtest/gtest.h>

#include "rtb/error.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;

bool isContentionColumn(const std::string& c) {
  for (const ColumnName& n : kContentionColumns)
    if (c == n.name) return true;
  return false;
}

fs::path tempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("rtbench_table_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// The columns built from the ray-kind and metric lists are the header the committed results carry.
TEST(ResultTable, ColumnsAreTheCommittedResultsHeader) {
  std::ifstream in(fs::path(RTB_SOURCE_DIR) / "results" / "cpu-2core" / "rtbench.csv");
  std::string header, columns;
  ASSERT_TRUE(std::getline(in, header));
  std::string older;  // committed before the contention columns: the same without them
  for (const std::string& c : tableColumns()) {
    columns += (columns.empty() ? "" : ",") + c;
    if (!isContentionColumn(c)) older += (older.empty() ? "" : ",") + c;
  }
  EXPECT_TRUE(header == columns || header == older) << header;
}

// A table from before the contention columns loads, its rows' contention empty (unknown), and is
// saved with the full schema.
TEST(ResultTable, ATableWithoutTheContentionColumnsLoadsWithThemEmpty) {
  const fs::path dir = tempDir("contention");
  std::string header, row;
  for (const std::string& c : tableColumns())
    if (!isContentionColumn(c))
      header += (header.empty() ? "" : ",") + c, row += std::string(row.empty() ? "" : ",") + (c == "key" ? "k1" : "x");
  std::ofstream((dir / "old.csv").string()) << header << "\n" << row << "\n";
  ResultTable t;
  t.load((dir / "old.csv").string());
  ASSERT_EQ(t.rows().size(), 1u);
  EXPECT_EQ(t.rows()[0].at("busy"), "");
  EXPECT_EQ(t.rows()[0].at("cpu_s"), "");
  EXPECT_EQ(t.rows()[0].at("status"), "x");
  EXPECT_EQ(t.toCsv().substr(0, t.toCsv().find('\n')).find("cpu_s,cpu_per_wall,load_1m,cpus,busy") != std::string::npos,
            true);
  fs::remove_all(dir);
}

TEST(ResultTable, SchemaHasSettingsStatisticsCountersAndErrors) {
  const auto& c = tableColumns();
  // clang-format off
  for (const char* name : {"key", "status", "machine", "scene", "engine", "width", "height", "spp", "max_depth",
                           "offset", "threads", "time_ms_mean", "time_ms_median", "time_ms_stddev", "build_ms",
                           "render_ms", "wall_ms", "rays_primary", "rays_reflection", "rays_refraction",
                           "rays_shadow", "mrays_per_s", "ref_rmse", "ref_psnr", "ref_max_abs", "ref_mean_abs",
                           "ref_flip", "naive_rmse", "naive_psnr", "naive_flip", "predicted_s", "image"})
    // clang-format on
    EXPECT_NE(std::find(c.begin(), c.end(), name), c.end()) << name;
  EXPECT_EQ(std::set<std::string>(c.begin(), c.end()).size(), c.size());
}

TEST(ResultTable, UpsertReplacesInPlaceAndNeverDuplicates) {
  ResultTable t;
  t.upsert({{"key", "a"}, {"status", "skipped"}});
  t.upsert({{"key", "b"}, {"status", "ok"}});
  t.upsert({{"key", "a"}, {"status", "ok"}, {"note", "ran later"}});
  ASSERT_EQ(t.rows().size(), 2u);
  EXPECT_EQ(t.rows()[0].at("key"), "a");
  EXPECT_EQ(t.rows()[0].at("status"), "ok");
  EXPECT_EQ(t.rows()[0].at("note"), "ran later");
  EXPECT_EQ(t.find("b")->at("status"), "ok");
  EXPECT_EQ(t.find("c"), nullptr);
}

TEST(ResultTable, RoundTripsQuotesCommasAndNewlines) {
  const fs::path dir = tempDir("roundtrip");
  ResultTable t;
  t.upsert({{"key", "scene=x;engine=naive"}, {"note", "a, \"quoted\"\nsecond line"}, {"ref_psnr", "inf"}});
  t.save((dir / "t.csv").string());
  ResultTable u;
  u.load((dir / "t.csv").string());
  ASSERT_EQ(u.rows().size(), 1u);
  EXPECT_EQ(u.rows()[0], t.rows()[0]);
  // Saving leaves no temporary file behind.
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1u);
  fs::remove_all(dir);
}

TEST(ResultTable, MissingFileIsEmptyAndForeignSchemaIsRefused) {
  const fs::path dir = tempDir("schema");
  ResultTable t;
  t.load((dir / "absent.csv").string());
  EXPECT_TRUE(t.rows().empty());
  std::ofstream((dir / "other.csv").string()) << "a,b\n1,2\n";
  EXPECT_THROW(t.load((dir / "other.csv").string()), Error);
  fs::remove_all(dir);
}

TEST(ResultTable, ATableOfAnOlderRtbenchIsRefusedNamingWhatItLacks) {
  const fs::path dir = tempDir("older");
  std::string header;
  for (const std::string& c : tableColumns())
    if (c != "commit" && c != "code_version") header += (header.empty() ? "" : ",") + c;
  std::ofstream((dir / "old.csv").string()) << header << "\n";
  ResultTable t;
  try {
    t.load((dir / "old.csv").string());
    ADD_FAILURE() << "loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no column commit, code_version"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(ResultTable, EraseRemovesOneRow) {
  ResultTable t;
  t.upsert({{"key", "a"}});
  t.upsert({{"key", "b"}});
  EXPECT_TRUE(t.erase("a"));
  EXPECT_FALSE(t.erase("a"));
  ASSERT_EQ(t.rows().size(), 1u);
  EXPECT_EQ(t.rows()[0].at("key"), "b");
}

// docs/harness.md's column dictionary names every column of the table, with its unit, once.
TEST(ResultTable, TheHarnessPageDocumentsEveryColumn) {
  std::ifstream in(std::string(RTB_SOURCE_DIR) + "/docs/harness.md");
  ASSERT_TRUE(in);
  std::set<std::string> documented;
  bool inDictionary = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("#", 0) == 0) inDictionary = line.find("rtbench.csv column dictionary") != std::string::npos;
    if (inDictionary && line.rfind("| `", 0) == 0) {
      const auto e = line.find('`', 3);
      const std::string name = line.substr(3, e - 3);
      EXPECT_TRUE(documented.insert(name).second) << name << " documented twice";
    }
  }
  for (const std::string& c : tableColumns())
    EXPECT_TRUE(documented.count(c)) << c << " is not in docs/harness.md's column dictionary";
  for (const std::string& d : documented)
    EXPECT_NE(std::find(tableColumns().begin(), tableColumns().end(), d), tableColumns().end()) << d << " is no column";
}

TEST(ResultTable, ParsesCsvCorners) {
  const auto r = ResultTable::parseCsv("a,\"b,c\",\"d\"\"e\"\r\n,,\n", "x");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0], (std::vector<std::string>{"a", "b,c", "d\"e"}));
  EXPECT_EQ(r[1], (std::vector<std::string>{"", "", ""}));
  EXPECT_THROW(ResultTable::parseCsv("\"open", "x"), Error);
}

}  // namespace
}  // namespace rtb::bench
