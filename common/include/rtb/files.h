// Reading inputs and writing outputs safely: inputs must be regular files (a FIFO or device would
// block or never end), outputs appear complete or not at all, and several outputs of one run can be
// committed together after everything else succeeded.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rtb/host.h"  // availableMemoryBytes

namespace rtb {

// How much host memory a piece of work may take: a --max-memory limit, or (bytes == 0) what is
// available when checked. Loaders check their estimate (from the file size and the counts in the
// header) before allocating.
struct MemoryBudget {
  std::uint64_t bytes = 0;
  std::uint64_t total = 0;  // the --max-memory this is what is left of (0: bytes itself), for messages
  std::uint64_t limit() const { return bytes ? bytes : availableMemoryBytes(); }
  // Throws rtb::Error "WHAT needs about N MiB, more than the M MiB allowed by --max-memory" (or
  // "available") when need exceeds the budget.
  void check(std::uint64_t need, const std::string& what) const;
  // What is left after `used` bytes (at least 1 byte, so an explicit limit never turns into "none").
  MemoryBudget minus(std::uint64_t used) const;
};

// The whole of a regular file. Refuses folders, FIFOs, devices and sockets before reading (the
// open never blocks), files over maxBytes and, with a budget, files larger than it, with one
// rtb::Error line naming the path. With text = true a NUL byte is refused as soon as it is read
// (binary data, e.g. a sparse file), so such a file costs at most one read chunk of memory.
std::string readRegularFile(const std::string& path, std::uint64_t maxBytes, bool text = false,
                            const MemoryBudget* budget = nullptr);
std::string readTextFile(const std::string& path, std::uint64_t maxBytes, const MemoryBudget& budget = {});

// Throws rtb::Error unless `path` can be written as an output: not empty, not a folder, in a folder
// that exists and is writable, with a name the file system accepts. `what` names it in the message
// (e.g. "--out x.pfm"). Run before any work so a bad output path does not waste a render.
void checkOutputPath(const std::string& path, const std::string& what);

// One output written in two steps. The constructor writes the bytes to a temporary file beside the
// target (fsync'ed); commit() renames it over the target. A target that exists and is not a
// regular file (/dev/null, a FIFO, /dev/full) is never replaced: commit() writes into it directly
// and reports its write errors. A symlink is written through: the file it names is replaced, the
// link kept. Destroying an uncommitted StagedFile removes its temporary file.
class StagedFile {
 public:
  StagedFile(std::string path, std::string bytes);
  StagedFile(StagedFile&& other) noexcept;
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;
  StagedFile& operator=(StagedFile&&) = delete;
  ~StagedFile();
  void commit();
  bool direct() const { return m_direct; }
  const std::string& path() const { return m_path; }

 private:
  std::string m_path, m_tmp, m_bytes;  // m_bytes kept only for direct targets
  bool m_direct = false;
};

// Commits staged outputs: direct targets first (their write errors still leave every regular
// target untouched), then the renames.
void commitAll(std::vector<StagedFile>& files);

// Atomically replace `path` with `bytes` (or write a non-regular target directly, as above).
void writeFileAtomic(const std::string& path, const std::string& bytes);

}  // namespace rtb
