// `rtbench merge OUT IN...`: one results folder from the folders of several shards or machines.
// Rows are de-duplicated by point key, reference images merged by content hash, and every source's
// manifest kept (OUT/manifest.json "sources": node, shard, commit, start, end), so plot.py and the
// README are drawn from the merged folder as from any other.
#pragma once

#include <string>
#include <vector>

namespace rtb::bench {

struct MergeOptions {
  std::string outDir;
  std::vector<std::string> inputs;
  // Conflicts (a point measured with different settings or code versions; one reference hash with
  // different bytes) keep the newest measurement instead of refusing the merge.
  bool keepNewest = false;
  std::string waitBeforePublish;  // testing: waitForPath(this) before OUT is replaced, the lock held
};

struct MergeReport {
  std::size_t rows = 0;                    // rows in the merged table
  std::size_t duplicates = 0;              // rows dropped as repeats of an identical point
  std::size_t conflictsResolved = 0;       // with keepNewest
  std::vector<std::string> missingShards;  // "K/N" of partitions some of whose shards are absent
  std::vector<std::string> missingPoints;  // keys of present shards with no row
};

// Merges the inputs into OUT, written to a temporary folder beside it and moved into place, so
// OUT is the previous merge or the new one, never a mix; OUT's lock (.rtbench.lock) is held
// throughout. The inputs are untrusted and never altered: every file they name must lie inside
// them (symlinks followed); OUT may not be an input, inside one or hold one (an earlier merge is
// merged like any other folder into a new OUT; its sources are kept). Throws rtb::Error with one
// line: an input that is not a results folder, a path leading out of its folder, OUT existing and
// not written by a merge or locked, shards of different partitions or rows outside their shard,
// inputs of different code versions, or conflicts (named) without keepNewest.
MergeReport mergeResults(const MergeOptions& options);

// The subcommand; argv[0] is "merge". Returns the exit code (2: malformed command line, 1: error).
int runMergeCommand(int argc, char** argv);

}  // namespace rtb::bench
