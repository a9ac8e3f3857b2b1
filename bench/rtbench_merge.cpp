#include "rtbench_merge.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include <fcntl.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtb/image.h"
#include "rtbench_manifest.h"
#include "rtbench_run.h"
#include "rtbench_shard.h"
#include "rtbench_table.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Source {
  std::string path;
  ResultTable table;
  json manifest = json::object();
  json shard;  // shard.json, or null
};

// Columns that say what was measured (beyond the key) and with which code: two rows of one key
// that differ here are two different measurements. Empty means unknown (e.g. a failed point).
std::vector<std::string> identityColumns() {
  std::vector<std::string> cols = {"scene",   "triangles", "engine",     "width",   "height",
                                   "spp",     "max_depth", "offset",     "bias",    "seed",
                                   "threads", "ref_hash",  "ref_engine", "ref_spp", "ref_depth"};
  // Provenance columns, where this rtbench version's table has them.
  const auto& all = tableColumns();
  for (const char* c : {"commit", "code_version"})
    if (std::find(all.begin(), all.end(), c) != all.end()) cols.push_back(c);
  return cols;
}

// The identity columns in which two rows of one key differ, as "col: a vs b".
std::vector<std::string> differences(const Row& a, const Row& b) {
  std::vector<std::string> out;
  for (const std::string& c : identityColumns()) {
    const std::string& x = a.at(c);
    const std::string& y = b.at(c);
    if (!x.empty() && !y.empty() && x != y) out.push_back(c + " " + x + " vs " + y);
  }
  return out;
}

int statusRank(const std::string& s) { return s == "ok" ? 2 : s == "skipped" ? 1 : 0; }

std::string readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

json readJson(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return nullptr;
  try {
    return json::parse(in);
  } catch (const json::exception&) {
    throw Error(p.string() + ": not valid JSON");
  }
}

void copyInto(const fs::path& from, const fs::path& to) {
  fs::create_directories(to.parent_path());
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
}

// The manifest's record of one source folder (a merged input contributes its own sources).
json sourceEntry(const Source& s, std::size_t kept) {
  const json& m = s.manifest;
  json e;
  e["path"] = s.path;
  e["node"] = m.contains("host") ? m["host"].value("hostname", "") : "";
  e["machine"] = m.value("machine", "");
  e["commit"] = m.value("git_commit", "");  // folders from before the per-run provenance
  e["shard"] = s.shard.is_object() ? s.shard : json(nullptr);
  std::string start = m.value("created", ""), end = m.value("updated", "");
  bool complete = false;
  if (m.contains("runs") && m["runs"].is_array() && !m["runs"].empty()) {
    // Each run records its commit and code version; the source's are those of its last run.
    e["commit"] = m["runs"].back().value("commit", e["commit"].get<std::string>());
    e["code_version"] = m["runs"].back().value("code_version", "");
    start = m["runs"].front().value("started", start);
    complete = m["runs"].back().value("complete", false);
    end = m["runs"].back().value("finished", end);
  }
  e["start"] = start;
  e["end"] = end;
  e["complete"] = complete;
  e["rows"] = s.table.rows().size();
  e["rows_kept"] = kept;
  e["manifest"] = m;
  return e;
}

std::string joinSome(const std::vector<std::string>& items, std::size_t most = 5) {
  std::string out;
  for (std::size_t i = 0; i < items.size() && i < most; ++i) out += (i ? "; " : "") + items[i];
  if (items.size() > most) out += "; and " + std::to_string(items.size() - most) + " more";
  return out;
}

// Replaces `out` by `staged` in one step where it exists (a rename exchange), else moves it in.
void publish(const fs::path& staged, const fs::path& out) {
  if (!fs::exists(out)) {
    fs::rename(staged, out);
    return;
  }
  if (::renameat2(AT_FDCWD, staged.c_str(), AT_FDCWD, out.c_str(), RENAME_EXCHANGE) != 0)
    throw Error(out.string() + ": cannot replace it with the merged folder: " + std::strerror(errno));
  fs::remove_all(staged);  // now the previous merge
}

}  // namespace

MergeReport mergeResults(const MergeOptions& opt) {
  if (opt.inputs.empty()) throw Error("merge: no input folders");
  // Absolute and without a trailing slash: the staging folder is named after OUT, beside it.
  fs::path out = fs::absolute(opt.outDir).lexically_normal();
  if (out.filename().empty()) out = out.parent_path();
  if (fs::exists(out)) {
    const json m = fs::exists(out / kManifestFile) ? readJson(out / kManifestFile) : json(nullptr);
    const bool merged = m.is_object() && m.value("generator", "") == "rtbench merge";
    if (!merged && !(fs::is_directory(out) && fs::is_empty(out)))
      throw Error(out.string() + ": exists and was not written by rtbench merge; choose another OUT");
  }

  std::vector<Source> sources;
  for (const std::string& in : opt.inputs) {
    Source s;
    s.path = in;
    if (!fs::exists(fs::path(in) / kTableFile))
      throw Error(in + ": not an rtbench results folder (no " + std::string(kTableFile) + ")");
    s.table.load((fs::path(in) / kTableFile).string());
    if (fs::exists(fs::path(in) / kManifestFile)) s.manifest = readJson(fs::path(in) / kManifestFile);
    if (!s.manifest.is_object()) s.manifest = json::object();
    if (fs::exists(fs::path(in) / kShardFile)) s.shard = readJson(fs::path(in) / kShardFile);
    sources.push_back(std::move(s));
  }

  // Rows: per key the preferred candidate; conflicts collected to name them all at once.
  MergeReport report;
  std::vector<std::string> order;
  std::map<std::string, std::pair<std::size_t, const Row*>> chosen;
  std::vector<std::string> conflicts;
  for (std::size_t si = 0; si < sources.size(); ++si)
    for (const Row& r : sources[si].table.rows()) {
      const std::string& key = r.at("key");
      auto it = chosen.find(key);
      if (it == chosen.end()) {
        chosen[key] = {si, &r};
        order.push_back(key);
        continue;
      }
      const Row& old = *it->second.second;
      const std::vector<std::string> diff = differences(old, r);
      const bool newer = r.at("timestamp") >= old.at("timestamp");
      if (!diff.empty()) {
        if (!opt.keepNewest) {
          conflicts.push_back(key + " (" + sources[it->second.first].path + " vs " + sources[si].path + ": " +
                              joinSome(diff, 3) + ")");
          continue;
        }
        ++report.conflictsResolved;
        if (newer) it->second = {si, &r};
        continue;
      }
      ++report.duplicates;
      // Identical measurements: a finished point over a failed one, then the newer.
      const int a = statusRank(old.at("status")), b = statusRank(r.at("status"));
      if (b > a || (b == a && newer)) it->second = {si, &r};
    }

  // References by content hash: one hash, one image.
  struct Ref {
    std::size_t source;
    std::string bytes, rendered;
  };
  std::map<std::string, Ref> refs;
  std::vector<std::string> refConflicts;
  for (std::size_t si = 0; si < sources.size(); ++si) {
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(fs::path(sources[si].path) / "reference", ec)) {
      if (e.path().extension() != ".pfm" || e.path().filename().string().front() == '.') continue;
      const std::string hash = e.path().stem().string();
      const json sidecar = fs::exists(e.path().parent_path() / (hash + ".json"))
                               ? readJson(e.path().parent_path() / (hash + ".json"))
                               : json(nullptr);
      Ref r{si, readBytes(e.path()), sidecar.is_object() ? sidecar.value("rendered", "") : ""};
      auto it = refs.find(hash);
      if (it == refs.end()) {
        refs.emplace(hash, std::move(r));
      } else if (it->second.bytes != r.bytes) {
        if (!opt.keepNewest) {
          refConflicts.push_back("reference " + hash + " (" + sources[it->second.source].path + " vs " +
                                 sources[si].path + ")");
        } else {
          ++report.conflictsResolved;
          if (r.rendered >= it->second.rendered) it->second = std::move(r);
        }
      }
    }
  }
  if (!conflicts.empty() || !refConflicts.empty()) {
    std::string msg = "merge refused: ";
    if (!conflicts.empty())
      msg += std::to_string(conflicts.size()) +
             " point(s) measured with different settings or code: " + joinSome(conflicts);
    if (!refConflicts.empty())
      msg += std::string(conflicts.empty() ? "" : "; ") + std::to_string(refConflicts.size()) +
             " reference image(s) with one hash and different pixels: " + joinSome(refConflicts);
    throw Error(msg + "; pass --keep-newest to keep the newest of each");
  }

  // Stage the merged folder beside OUT (same file system, so the final rename is atomic).
  const fs::path parent = out.parent_path();
  fs::create_directories(parent);
  const fs::path staged = parent / ("." + out.filename().string() + ".merge-" + std::to_string(::getpid()));
  fs::remove_all(staged);
  fs::create_directories(staged);
  try {
    ResultTable merged;
    std::map<std::size_t, std::size_t> keptPerSource;
    for (const std::string& key : order) {
      const auto& [si, row] = chosen.at(key);
      merged.upsert(*row);
      keptPerSource[si]++;
      const fs::path in = sources[si].path;
      // The row's files: the image (and its sRGB sibling of the same stem) and the heatmaps.
      if (!row->at("image").empty()) {
        const fs::path image = row->at("image");
        for (const char* ext : {".exr", ".png", ".pfm", ".ppm"}) {
          const fs::path file = image.parent_path() / (image.stem().string() + ext);
          if (fs::exists(in / file)) copyInto(in / file, staged / file);
        }
      }
      for (const char* col : {"heatmap_ref", "heatmap_naive"})
        if (!row->at(col).empty() && fs::exists(in / row->at(col))) copyInto(in / row->at(col), staged / row->at(col));
    }
    merged.save((staged / kTableFile).string());
    report.rows = merged.rows().size();

    json references = json::object();
    for (const auto& [hash, r] : refs) {
      const fs::path dir = fs::path(sources[r.source].path) / "reference";
      for (const char* ext : {".pfm", ".png", ".exr", ".json"})
        if (fs::exists(dir / (hash + ext))) copyInto(dir / (hash + ext), staged / "reference" / (hash + ext));
      const json& m = sources[r.source].manifest;
      if (m.contains("references") && m["references"].contains(hash)) references[hash] = m["references"][hash];
    }

    // The manifest: the first source's description (what plot.py reads), every source kept.
    json manifest = sources.front().manifest;
    manifest.erase("sources");
    json list = json::array(), runs = json::array(), scenes = json::object(), engines = json::object();
    std::set<std::string> machines, commits;
    for (std::size_t si = 0; si < sources.size(); ++si) {
      const Source& s = sources[si];
      const std::string tag = "source-" + std::to_string(si + 1);
      if (s.manifest.value("generator", "") == "rtbench merge" && s.manifest.contains("sources")) {
        for (const json& inner : s.manifest["sources"]) list.push_back(inner);
      } else {
        list.push_back(sourceEntry(s, keptPerSource[si]));
      }
      if (s.manifest.contains("runs"))
        for (json r : s.manifest["runs"]) {
          r["source"] = s.path;
          runs.push_back(r);
        }
      for (const char* part : {"scenes", "engines"}) {
        json& into = std::string(part) == "scenes" ? scenes : engines;
        if (s.manifest.contains(part) && s.manifest[part].is_object())
          for (const auto& [k, v] : s.manifest[part].items())
            if (!into.contains(k) || (v.is_object() && v.value("built", false) && v.contains("device"))) into[k] = v;
      }
      if (s.manifest.contains("gpu") && !manifest.contains("gpu")) manifest["gpu"] = s.manifest["gpu"];
      std::error_code ec;
      for (const fs::directory_entry& e : fs::directory_iterator(fs::path(s.path) / "gbench", ec))
        if (e.is_regular_file()) copyInto(e.path(), staged / "gbench" / tag / e.path().filename());
    }
    for (const json& e : list) {
      if (!e.value("machine", "").empty()) machines.insert(e.value("machine", ""));
      if (!e.value("commit", "").empty()) commits.insert(e.value("commit", ""));
    }
    auto joined = [](const std::set<std::string>& v) {
      std::string s;
      for (const std::string& x : v) s += (s.empty() ? "" : " + ") + x;
      return s;
    };
    if (!machines.empty()) manifest["machine"] = joined(machines);
    if (!commits.empty()) manifest["git_commit"] = joined(commits);
    manifest["generator"] = "rtbench merge";
    manifest["merged"] = utcNow();
    manifest["sources"] = list;
    manifest["runs"] = runs;
    manifest["scenes"] = scenes;
    manifest["engines"] = engines;
    manifest["references"] = references;

    // Shards: of each partition size N seen, which shards are absent, and which of the present
    // shards' points have no row.
    std::map<std::uint32_t, std::set<std::uint32_t>> present;
    std::set<std::string> expected;
    for (const json& e : list)
      if (e.contains("shard") && e["shard"].is_object()) {
        present[e["shard"].value("count", 0u)].insert(e["shard"].value("index", 0u));
        for (const json& k : e["shard"].value("keys", json::array())) expected.insert(k.get<std::string>());
      }
    for (const auto& [n, have] : present)
      for (std::uint32_t k = 1; k <= n; ++k)
        if (!have.count(k)) report.missingShards.push_back(std::to_string(k) + "/" + std::to_string(n));
    std::set<std::string> recorded;
    for (const Row& r : merged.rows()) recorded.insert(settingsKeyOf(r.at("key")));
    for (const std::string& k : expected)
      if (!recorded.count(k)) report.missingPoints.push_back(k);
    manifest["missing"] = {{"shards", report.missingShards}, {"points", report.missingPoints}};
    manifest["merge"] = {{"duplicates", report.duplicates}, {"conflicts_kept_newest", report.conflictsResolved}};
    writeFileAtomic((staged / kManifestFile).string(), manifest.dump(2) + "\n");
    publish(staged, out);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(staged, ec);
    throw;
  }
  return report;
}

int runMergeCommand(int argc, char** argv) {
  CLI::App app{"rtbench merge: one results folder from those of several shards or machines"};
  MergeOptions opt;
  app.add_option("out", opt.outDir, "Merged results folder (new, or an earlier merge, which is replaced)")->required();
  app.add_option("inputs", opt.inputs, "Results folders to merge")->required()->check(CLI::ExistingDirectory);
  app.add_flag("--keep-newest", opt.keepNewest, "On a conflict keep the newest measurement instead of refusing");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    const MergeReport r = mergeResults(opt);
    std::cout << "rtbench merge: " << r.rows << " points from " << opt.inputs.size() << " folder(s) in " << opt.outDir
              << " (" << r.duplicates << " duplicate row(s) dropped"
              << (r.conflictsResolved ? ", " + std::to_string(r.conflictsResolved) + " conflict(s) kept newest" : "")
              << ")\n";
    if (!r.missingShards.empty())
      std::cout << "rtbench merge: missing shards: " << joinSome(r.missingShards, 100) << "\n";
    if (!r.missingPoints.empty())
      std::cout << "rtbench merge: " << r.missingPoints.size()
                << " point(s) of the present shards have no row: " << joinSome(r.missingPoints) << "\n";
    return 0;
  } catch (const Error& e) {
    std::cerr << "rtbench merge: " << e.what() << "\n";
    return 1;
  } catch (const fs::filesystem_error& e) {
    std::cerr << "rtbench merge: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace rtb::bench
