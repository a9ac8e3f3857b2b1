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
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtbench_manifest.h"
#include "rtbench_output.h"
#include "rtbench_run.h"
#include "rtbench_shard.h"
#include "rtbench_table.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr std::uint64_t kMaxFileBytes = std::uint64_t(4) << 30;
constexpr const char* kLockFile = ".rtbench.lock";

struct Source {
  std::string path;  // as given: messages and the manifest
  fs::path root;     // canonical: every file read from the folder must lie under it
  ResultTable table;
  json manifest = json::object();
  json shard;  // shard.json, or null
};

bool isWithin(const fs::path& p, const fs::path& root) {
  return std::mismatch(root.begin(), root.end(), p.begin(), p.end()).first == root.end();
}

// A file a results folder names (a CSV column, a folder entry) is untrusted: it must be a relative
// path without "..", and, every symlink followed, lie inside the folder; else a crafted folder could
// make the merge read, or write (the copy goes to the same relative path in OUT), anywhere.
// Returns the resolved path.
fs::path fileInside(const Source& s, const std::string& rel, const std::string& what) {
  const std::string where = s.path + ": " + what + " '" + rel + "'";
  fs::path real;
  if (const std::string problem = pathInsideProblem(s.root, rel, real); !problem.empty())
    throw Error(where + " " + problem);
  std::error_code ec;
  if (fs::exists(real, ec) && !fs::is_regular_file(real, ec)) throw Error(where + " is not a regular file");
  return real;
}

json readJsonInside(const Source& s, const std::string& rel) {
  const fs::path p = fileInside(s, rel, "file");
  if (!fs::exists(p)) return nullptr;
  try {
    return json::parse(readRegularFile(p.string(), std::uint64_t(1) << 28));
  } catch (const json::exception&) {
    throw Error(s.path + "/" + rel + ": not valid JSON");
  }
}

// Copies by hand: std::filesystem::copy_file reports any failure of its fallback copy as EIO, so a
// full disk read "Input/output error".
void copyInto(const fs::path& from, const fs::path& to) {
  const std::string bytes = readRegularFile(from.string(), kMaxFileBytes);
  fs::create_directories(to.parent_path());
  const int fd = ::open(to.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(to.string() + ": cannot create file: " + std::strerror(errno));
  std::size_t done = 0;
  int err = 0;
  while (done < bytes.size() && !err) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      err = n < 0 ? errno : ENOSPC;
    else
      done += std::size_t(n);
  }
  if (::close(fd) != 0 && !err) err = errno;
  if (err) throw Error(to.string() + ": write failed: " + std::strerror(err));
}

// Columns that say what was measured (beyond the key) and with which code: two rows of one key
// that differ here are two different measurements. Empty means unknown (e.g. a failed point).
std::vector<std::string> identityColumns() {
  return {"scene",     "scene_hash", "triangles",  "engine", "width",       "height",   "spp",
          "max_depth", "offset",     "bias",       "seed",   "threads",     "ref_hash", "ref_engine",
          "ref_spp",   "ref_depth",  "rays_total", "commit", "code_version"};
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

std::string joinSome(const std::vector<std::string>& items, std::size_t most = 5) {
  std::string out;
  for (std::size_t i = 0; i < items.size() && i < most; ++i) out += (i ? "; " : "") + items[i];
  if (items.size() > most) out += "; and " + std::to_string(items.size() - most) + " more";
  return out;
}

// The manifest's record of one source folder (a merged input contributes its own sources).
json sourceEntry(const Source& s, std::size_t kept) {
  const json& m = s.manifest;
  json e;
  e["path"] = s.path;
  e["node"] = m.contains("host") && m["host"].is_object() ? m["host"].value("hostname", "") : "";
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

// OUT and the inputs by their real paths (symlinks followed): OUT may be none of the inputs, nor
// inside one, nor hold one, since replacing OUT would delete or alter an input; no input twice.
fs::path checkFolders(const MergeOptions& opt, std::vector<fs::path>& roots) {
  std::error_code ec;
  fs::path out = fs::weakly_canonical(fs::absolute(opt.outDir), ec);
  if (!ec && out.filename().empty()) out = out.parent_path();  // "new/": the staging folder is named after it
  if (ec || out == out.root_path()) throw Error(opt.outDir + ": not usable as the merged folder");
  for (const std::string& in : opt.inputs) {
    const fs::path root = fs::canonical(in, ec);
    if (ec || !fs::is_directory(root)) throw Error(in + ": not a folder");
    if (root == out) throw Error(in + ": is OUT itself; merge into a new folder (an earlier merge can be an input)");
    if (isWithin(root, out)) throw Error(in + ": is inside OUT " + opt.outDir + ", which the merge replaces");
    if (isWithin(out, root)) throw Error(opt.outDir + ": is inside the input " + in + ", which a merge never alters");
    if (std::find(roots.begin(), roots.end(), root) != roots.end()) throw Error(in + ": given twice");
    roots.push_back(root);
  }
  return out;
}

// Holds OUT's lock (the one rtbench runs take) for the whole merge; OUT is created for it when new,
// and removed again when the merge is refused.
class OutLock {
 public:
  explicit OutLock(const fs::path& out) : m_out(out) {
    std::error_code ec;
    if (!fs::exists(out, ec)) m_created = fs::create_directories(out);
    if (!fs::is_directory(out, ec)) throw Error(out.string() + ": exists and is not a folder; choose another OUT");
    try {
      m_fd = lockOutputFolder(out);
    } catch (const Error&) {
      throw Error(out.string() + ": another rtbench merge or run is writing this folder; wait for it");
    }
  }
  ~OutLock() {
    if (m_fd < 0) return;
    if (m_created && !m_published) {
      std::error_code ec;
      fs::remove(m_out / kLockFile, ec);
      fs::remove(m_out, ec);
    }
    ::close(m_fd);
  }
  void published() { m_published = true; }

 private:
  fs::path m_out;
  int m_fd = -1;
  bool m_created = false, m_published = false;
};

// OUT must be new (empty but for the lock) or an earlier merge.
void checkOutReplaceable(const fs::path& out) {
  for (const fs::directory_entry& e : fs::directory_iterator(out))
    if (e.path().filename() != kLockFile) {
      json m;
      try {
        m = json::parse(readRegularFile((out / kManifestFile).string(), std::uint64_t(1) << 28));
      } catch (const std::exception&) {
      }
      if (!m.is_object() || m.value("generator", "") != "rtbench merge")
        throw Error(out.string() + ": exists and was not written by rtbench merge; choose another OUT");
      return;
    }
}

Source loadSource(const std::string& in, const fs::path& root) {
  Source s;
  s.path = in;
  s.root = root;
  const fs::path table = fileInside(s, kTableFile, "table");
  if (!fs::exists(table)) throw Error(in + ": not an rtbench results folder (no " + std::string(kTableFile) + ")");
  s.table.load(table.string());
  s.manifest = readJsonInside(s, kManifestFile);
  if (!s.manifest.is_object()) s.manifest = json::object();
  s.shard = readJsonInside(s, kShardFile);
  if (!s.shard.is_null()) {
    const json& j = s.shard;
    const bool ok = j.is_object() && j.contains("index") && j["index"].is_number_integer() && j.contains("count") &&
                    j["count"].is_number_integer() && j.value("index", 0) >= 1 &&
                    j.value("index", 0) <= j.value("count", 0) && j.contains("keys") && j["keys"].is_array() &&
                    std::all_of(j["keys"].begin(), j["keys"].end(), [](const json& k) { return k.is_string(); });
    if (!ok) throw Error(in + "/" + kShardFile + ": not a shard record (index, count, keys)");
    const std::set<std::string> keys(j["keys"].begin(), j["keys"].end());
    for (const Row& r : s.table.rows())
      if (!keys.count(settingsKeyOf(r.at("key"))))
        throw Error(in + ": row " + r.at("key") + " is not a point of its shard " + j.value("shard", "?") + " (" +
                    kShardFile + ")");
  }
  return s;
}

// The shard records of the sources (a merged input's own sources included), by partition size:
// shards of one size must come from one partition (one sweep, one plan), else the report of missing
// shards and points would compare points of different partitions.
void checkPartitions(const std::vector<Source>& sources) {
  struct Seen {
    std::string path, id, partition;
    std::map<std::string, std::uint32_t> keyShard;
  };
  std::map<std::uint32_t, Seen> bySize;
  auto check = [&](const std::string& path, const json& sh) {
    if (!sh.is_object()) return;
    const std::uint32_t n = sh.value("count", 0u), k = sh.value("index", 0u);
    const std::string id = sh.value("partition_id", ""), partition = sh.value("partition", "");
    auto [it, first] = bySize.try_emplace(n, Seen{path, id, partition, {}});
    Seen& seen = it->second;
    std::string clash;
    if (!first && ((!id.empty() && !seen.id.empty() && id != seen.id) || partition != seen.partition))
      clash = "a " + (partition.empty() ? std::string("?") : partition) + " partition vs a " + seen.partition + " one";
    for (const json& key : sh.value("keys", json::array())) {
      auto [at, added] = seen.keyShard.emplace(key.get<std::string>(), k);
      if (clash.empty() && !added && at->second != k)
        clash = "point " + at->first + " in shard " + std::to_string(at->second) + " and " + std::to_string(k);
    }
    if (!clash.empty())
      throw Error("shards of different partitions of " + std::to_string(n) + ": " + path + " (shard " +
                  std::to_string(k) + "/" + std::to_string(n) + ") and " + seen.path + " (" + clash +
                  "); run every shard of one sweep with the same --plan");
  };
  for (const Source& s : sources) {
    if (s.manifest.value("generator", "") == "rtbench merge" && s.manifest.contains("sources") &&
        s.manifest["sources"].is_array()) {
      for (const json& inner : s.manifest["sources"])
        if (inner.is_object()) check(s.path + ": " + inner.value("path", "?"), inner.value("shard", json()));
    }
    check(s.path, s.shard);
  }
}

// Rows of two code versions are two benchmarks (the harness never mixes them in one folder).
void checkCodeVersions(const std::vector<Source>& sources) {
  std::map<std::string, std::string> where;  // code version -> first input with it
  for (const Source& s : sources)
    for (const Row& r : s.table.rows())
      if (!r.at("code_version").empty()) where.emplace(r.at("code_version"), s.path);
  if (where.size() < 2) return;
  std::vector<std::string> items;
  for (const auto& [v, p] : where) items.push_back(v + " (" + p + ")");
  throw Error("inputs measured with different code versions: " + joinSome(items) +
              "; merge the folders of each code version separately");
}

// The row of each key to keep (keys in first-seen order); conflicts are named all at once.
struct Chosen {
  std::vector<std::string> order;
  std::map<std::string, std::pair<std::size_t, const Row*>> rows;
  std::vector<std::string> conflicts;
};

Chosen chooseRows(const std::vector<Source>& sources, bool keepNewest, MergeReport& report) {
  Chosen c;
  for (std::size_t si = 0; si < sources.size(); ++si)
    for (const Row& r : sources[si].table.rows()) {
      const std::string& key = r.at("key");
      auto it = c.rows.find(key);
      if (it == c.rows.end()) {
        c.rows[key] = {si, &r};
        c.order.push_back(key);
        continue;
      }
      const Row& old = *it->second.second;
      const std::vector<std::string> diff = differences(old, r);
      const bool newer = r.at("timestamp") >= old.at("timestamp");
      if (!diff.empty()) {
        if (!keepNewest) {
          c.conflicts.push_back(key + " (" + sources[it->second.first].path + " vs " + sources[si].path + ": " +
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
  return c;
}

struct Ref {
  std::size_t source;
  std::string bytes, rendered;
};

// References by content hash: one hash, one image.
std::map<std::string, Ref> chooseReferences(const std::vector<Source>& sources, bool keepNewest, MergeReport& report,
                                            std::vector<std::string>& refConflicts) {
  std::map<std::string, Ref> refs;
  for (std::size_t si = 0; si < sources.size(); ++si) {
    const Source& s = sources[si];
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(s.root / "reference", ec)) {
      const std::string name = e.path().filename().string();
      if (e.path().extension() != ".pfm" || name.front() == '.') continue;
      const std::string hash = e.path().stem().string();
      const fs::path file = fileInside(s, "reference/" + name, "reference image");
      const json sidecar = readJsonInside(s, "reference/" + hash + ".json");
      Ref r{si, readRegularFile(file.string(), kMaxFileBytes),
            sidecar.is_object() ? sidecar.value("rendered", "") : ""};
      auto it = refs.find(hash);
      if (it == refs.end()) {
        refs.emplace(hash, std::move(r));
      } else if (it->second.bytes != r.bytes) {
        if (!keepNewest) {
          refConflicts.push_back("reference " + hash + " (" + sources[it->second.source].path + " vs " + s.path + ")");
        } else {
          ++report.conflictsResolved;
          if (r.rendered >= it->second.rendered) it->second = std::move(r);
        }
      }
    }
  }
  return refs;
}

// Copies `rel` of source s into the staged folder, when the source has it (checked inside first).
void copyFromSource(const Source& s, const std::string& rel, const std::string& what, const fs::path& staged) {
  const fs::path from = fileInside(s, rel, what);
  if (fs::exists(from)) copyInto(from, staged / fs::path(rel).lexically_normal());
}

// The merged table and the rows' files: the image (and its sRGB sibling of the same stem) and the
// heatmaps.
std::map<std::size_t, std::size_t> stageRows(const std::vector<Source>& sources, const Chosen& chosen,
                                             const fs::path& staged, MergeReport& report) {
  ResultTable merged;
  std::map<std::size_t, std::size_t> keptPerSource;
  for (const std::string& key : chosen.order) {
    const auto& [si, row] = chosen.rows.at(key);
    merged.upsert(*row);
    keptPerSource[si]++;
    const Source& s = sources[si];
    if (!row->at("image").empty()) {
      const fs::path image = row->at("image");
      fileInside(s, row->at("image"), "image");
      for (const char* ext : {".exr", ".png", ".pfm", ".ppm"})
        copyFromSource(s, (image.parent_path() / (image.stem().string() + ext)).string(), "image", staged);
    }
    for (const char* col : {"heatmap_ref", "heatmap_naive"})
      if (!row->at(col).empty()) copyFromSource(s, row->at(col), col, staged);
  }
  merged.save((staged / kTableFile).string());
  report.rows = merged.rows().size();
  return keptPerSource;
}

// Of each partition size N seen, the shards absent, and the present shards' points with no row.
void reportMissing(const json& list, const fs::path& staged, MergeReport& report) {
  std::map<std::uint32_t, std::set<std::uint32_t>> present;
  std::set<std::string> expected;
  for (const json& e : list)
    if (e.contains("shard") && e["shard"].is_object()) {
      present[e["shard"].value("count", 0u)].insert(e["shard"].value("index", 0u));
      for (const json& k : e["shard"].value("keys", json::array()))
        if (k.is_string()) expected.insert(k.get<std::string>());
    }
  for (const auto& [n, have] : present)
    for (std::uint32_t k = 1; k <= n; ++k)
      if (!have.count(k)) report.missingShards.push_back(std::to_string(k) + "/" + std::to_string(n));
  ResultTable merged;
  merged.load((staged / kTableFile).string());
  std::set<std::string> recorded;
  for (const Row& r : merged.rows()) recorded.insert(settingsKeyOf(r.at("key")));
  for (const std::string& k : expected)
    if (!recorded.count(k)) report.missingPoints.push_back(k);
}

std::string joinedSet(const std::set<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : " + ") + x;
  return s;
}

// The manifest: the first source's description (what plot.py reads), every source kept; the
// sources' gbench files are staged on the way.
json mergedManifest(const std::vector<Source>& sources, const std::map<std::size_t, std::size_t>& kept,
                    const json& references, const fs::path& staged) {
  json manifest = sources.front().manifest;
  manifest.erase("sources");
  json list = json::array(), runs = json::array(), scenes = json::object(), engines = json::object();
  for (std::size_t si = 0; si < sources.size(); ++si) {
    const Source& s = sources[si];
    if (s.manifest.value("generator", "") == "rtbench merge" && s.manifest.contains("sources") &&
        s.manifest["sources"].is_array()) {
      for (const json& inner : s.manifest["sources"]) list.push_back(inner);
    } else {
      list.push_back(sourceEntry(s, kept.count(si) ? kept.at(si) : 0));
    }
    if (s.manifest.contains("runs") && s.manifest["runs"].is_array())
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
    for (const fs::directory_entry& e : fs::directory_iterator(s.root / "gbench", ec)) {
      const std::string name = e.path().filename().string();
      if (!fs::is_regular_file(fileInside(s, "gbench/" + name, "gbench file"))) continue;
      copyInto(e.path(), staged / "gbench" / ("source-" + std::to_string(si + 1)) / name);
    }
  }
  std::set<std::string> machines, commits;
  for (const json& e : list) {
    if (!e.is_object()) continue;
    if (!e.value("machine", "").empty()) machines.insert(e.value("machine", ""));
    if (!e.value("commit", "").empty()) commits.insert(e.value("commit", ""));
  }
  if (!machines.empty()) manifest["machine"] = joinedSet(machines);
  if (!commits.empty()) manifest["git_commit"] = joinedSet(commits);
  manifest["generator"] = "rtbench merge";
  manifest["merged"] = utcNow();
  manifest["sources"] = list;
  manifest["runs"] = runs;
  manifest["scenes"] = scenes;
  manifest["engines"] = engines;
  manifest["references"] = references;
  return manifest;
}

// Replaces OUT by `staged` in one step (a rename exchange). The lock file is hard-linked into the
// staged folder first, so the lock this merge holds moves with it: a merge waiting on OUT's lock
// finds it taken before and after the exchange.
void publish(const fs::path& staged, const fs::path& out) {
  fs::create_hard_link(out / kLockFile, staged / kLockFile);
  if (::renameat2(AT_FDCWD, staged.c_str(), AT_FDCWD, out.c_str(), RENAME_EXCHANGE) != 0)
    throw Error(out.string() + ": cannot replace it with the merged folder: " + std::strerror(errno));
  fs::remove_all(staged);  // now the previous merge
}

void throwConflicts(const std::vector<std::string>& conflicts, const std::vector<std::string>& refConflicts) {
  std::string msg = "merge refused: ";
  if (!conflicts.empty())
    msg +=
        std::to_string(conflicts.size()) + " point(s) measured with different settings or code: " + joinSome(conflicts);
  if (!refConflicts.empty())
    msg += std::string(conflicts.empty() ? "" : "; ") + std::to_string(refConflicts.size()) +
           " reference image(s) with one hash and different pixels: " + joinSome(refConflicts);
  throw Error(msg + "; pass --keep-newest to keep the newest of each");
}

}  // namespace

MergeReport mergeResults(const MergeOptions& opt) {
  if (opt.inputs.empty()) throw Error("merge: no input folders");
  std::vector<fs::path> roots;
  const fs::path out = checkFolders(opt, roots);
  OutLock lock(out);
  checkOutReplaceable(out);

  std::vector<Source> sources;
  for (std::size_t i = 0; i < opt.inputs.size(); ++i) sources.push_back(loadSource(opt.inputs[i], roots[i]));
  checkPartitions(sources);
  checkCodeVersions(sources);
  MergeReport report;
  const Chosen chosen = chooseRows(sources, opt.keepNewest, report);
  std::vector<std::string> refConflicts;
  const std::map<std::string, Ref> refs = chooseReferences(sources, opt.keepNewest, report, refConflicts);
  if (!chosen.conflicts.empty() || !refConflicts.empty()) throwConflicts(chosen.conflicts, refConflicts);

  // Stage the merged folder beside OUT (same file system, so the final rename is atomic).
  const fs::path staged = out.parent_path() / ("." + out.filename().string() + ".merge-" + std::to_string(::getpid()));
  fs::remove_all(staged);
  fs::create_directories(staged);
  try {
    const auto kept = stageRows(sources, chosen, staged, report);
    json references = json::object();
    for (const auto& [hash, r] : refs) {
      const Source& s = sources[r.source];
      for (const char* ext : {".pfm", ".png", ".exr", ".json"})
        copyFromSource(s, "reference/" + hash + ext, "reference file", staged);
      const json& m = s.manifest;
      if (m.contains("references") && m["references"].is_object() && m["references"].contains(hash))
        references[hash] = m["references"][hash];
    }
    json manifest = mergedManifest(sources, kept, references, staged);
    reportMissing(manifest["sources"], staged, report);
    manifest["missing"] = {{"shards", report.missingShards}, {"points", report.missingPoints}};
    manifest["merge"] = {{"duplicates", report.duplicates}, {"conflicts_kept_newest", report.conflictsResolved}};
    writeFileAtomic((staged / kManifestFile).string(), manifest.dump(2) + "\n");
    if (!opt.waitBeforePublish.empty()) waitForPath(opt.waitBeforePublish);
    publish(staged, out);
    lock.published();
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
  app.add_option("--wait-before-publish", opt.waitBeforePublish,
                 "Testing: wait for this file before replacing OUT (the lock is held)");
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
