#include "rtb/files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "rtb/error.h"
#include "rtb/output_paths.h"

namespace rtb {
namespace {

std::string errnoText(int e) { return std::strerror(e); }

// What a non-regular file is, for messages.
std::string kindOf(mode_t m) {
  if (S_ISDIR(m)) return "a folder";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

// Short, so that any name the file system accepts still has room for its temporary ("." + ".tmp"
// + 8 characters would not fit beside a 250-character name).
std::string tempNameIn(const std::filesystem::path& dir) {
  static const char kDigits[] = "0123456789abcdefghijklmnopqrstuvwxyz";
  std::random_device rd;
  std::string name = ".tmp.";
  for (int k = 0; k < 8; ++k) name.push_back(kDigits[rd() % 36]);
  return (dir / name).string();
}

void writeAll(int fd, const std::string& bytes, const std::string& path) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error(path + ": write failed: " + errnoText(n < 0 ? errno : ENOSPC));
    done += std::size_t(n);
  }
}

}  // namespace

std::string readRegularFile(const std::string& path, std::uint64_t maxBytes, bool text, const MemoryBudget* budget) {
  if (path.empty()) throw Error("empty file name");
  if (path.find('\0') != std::string::npos) throw Error("file name contains a NUL character");
  // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer, forever.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) throw Error(path + ": cannot open file: " + errnoText(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw Error(path + ": cannot read file: " + errnoText(errno));
  if (!S_ISREG(st.st_mode)) throw Error(path + ": is " + kindOf(st.st_mode) + ", not a regular file");
  const std::uint64_t size = std::uint64_t(st.st_size);
  if (size > maxBytes)
    throw Error(path + ": file is " + std::to_string(size) + " bytes, over the limit of " + std::to_string(maxBytes));
  if (budget) budget->check(size, path + " (" + std::to_string(size) + " bytes)");
  std::string data;
  // Chunked, so a NUL is found before a huge (sparse) file is read whole. The whole size is reserved
  // only after the first chunk passed (under AddressSanitizer a reservation costs shadow memory).
  constexpr std::size_t kChunk = std::size_t(1) << 20;
  data.reserve(std::min<std::uint64_t>(size, kChunk));
  std::string chunk(std::min<std::uint64_t>(std::max<std::uint64_t>(size, 1), kChunk), '\0');
  while (data.size() < size) {
    const std::size_t want = std::min<std::size_t>(chunk.size(), std::size_t(size - data.size()));
    const ssize_t n = ::read(fd, chunk.data(), want);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw Error(path + ": read failed: " + errnoText(errno));
    if (n == 0) throw Error(path + ": read failed: the file shrank while being read");
    if (text) {
      const void* nul = std::memchr(chunk.data(), '\0', std::size_t(n));
      if (nul)
        throw Error(path + ": not a text file (NUL byte at offset " +
                    std::to_string(data.size() + std::size_t(static_cast<const char*>(nul) - chunk.data())) + ")");
    }
    data.append(chunk.data(), std::size_t(n));
    if (data.capacity() < size) data.reserve(size);
  }
  return data;
}

std::string readTextFile(const std::string& path, std::uint64_t maxBytes, const MemoryBudget& budget) {
  return readRegularFile(path, maxBytes, true, &budget);
}

namespace {
// MiB, or bytes below one MiB (a limit of 0.1 MiB is not "0 MiB").
std::string sizeText(std::uint64_t b, bool roundUp) {
  if (b < (1 << 20)) return std::to_string(b) + " bytes";
  return std::to_string(roundUp ? (b + (1 << 20) - 1) >> 20 : b >> 20) + " MiB";
}
}  // namespace

void MemoryBudget::check(std::uint64_t need, const std::string& what) const {
  const std::uint64_t lim = limit();
  if (need <= lim) return;
  if (!bytes)
    throw Error(what + " needs about " + sizeText(need, true) + ", more than the " + sizeText(lim, false) +
                " available");
  // What is left of a limit is named with the limit the user gave, not as if it were that limit.
  const std::string left = total && total != bytes ? sizeText(lim, false) + " left of the " : "";
  throw Error(what + " needs about " + sizeText(need, true) + ", more than the " + left +
              sizeText(total ? total : bytes, false) + " allowed by --max-memory");
}

MemoryBudget MemoryBudget::minus(std::uint64_t used) const {
  if (!bytes) return {};
  return {bytes > used ? bytes - used : 1, total ? total : bytes};
}

void checkOutputPath(const std::string& path, const std::string& what) {
  if (path.empty()) throw Error(what + ": empty file name");
  if (path.find('\0') != std::string::npos) throw Error(what + ": file name contains a NUL character");
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    if (S_ISDIR(st.st_mode)) throw Error(what + ": is a folder, not a file");
    return;  // a device or FIFO: written directly
  }
  const std::filesystem::path p(path);
  const std::filesystem::path dir = p.parent_path().empty() ? std::filesystem::path(".") : p.parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) throw Error(what + ": folder '" + dir.string() + "' does not exist");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw Error(what + ": cannot write in folder '" + dir.string() + "': " + errnoText(errno));
  const std::string name = p.filename().string();
  if (name.empty() || name == "." || name == "..") throw Error(what + ": names a folder, not a file");
  const long nameMax = ::pathconf(dir.c_str(), _PC_NAME_MAX);
  const std::size_t limit = nameMax > 0 ? std::size_t(nameMax) : std::size_t(NAME_MAX);
  if (name.size() > limit)
    throw Error(what + ": file name is " + std::to_string(name.size()) + " bytes, over the " + std::to_string(limit) +
                " this file system allows");
}

void checkDistinctOutputs(const std::vector<std::pair<std::string, std::string>>& outputs) {
  struct Target {
    std::string what;
    std::filesystem::path real;
    bool exists = false;
    struct stat st {};
  };
  std::vector<Target> seen;
  for (const auto& [flag, path] : outputs) {
    if (path.empty()) continue;
    Target t{flag + " " + path, {}, false, {}};
    t.exists = ::stat(path.c_str(), &t.st) == 0;
    if (t.exists && !S_ISREG(t.st.st_mode)) continue;
    std::error_code ec;
    t.real = std::filesystem::weakly_canonical(std::filesystem::absolute(path), ec);
    for (const Target& o : seen)
      if (t.real == o.real || (t.exists && o.exists && t.st.st_dev == o.st.st_dev && t.st.st_ino == o.st.st_ino))
        throw Error(o.what + " and " + t.what + " are the same file; each output needs its own");
    seen.push_back(t);
  }
}

namespace {
// Where an output's bytes go: through a symlink to the file it names (the link is kept), else the
// path itself.
std::string writeTarget(const std::string& path) {
  std::filesystem::path p = path;
  // Link by link (a dangling one names the file to create); 40 is the kernel's own limit.
  for (int hops = 0; hops < 40; ++hops) {
    struct stat lst {};
    if (::lstat(p.c_str(), &lst) != 0 || !S_ISLNK(lst.st_mode)) return p.string();
    std::error_code ec;
    const std::filesystem::path to = std::filesystem::read_symlink(p, ec);
    if (ec) throw Error(path + ": cannot read the symlink: " + ec.message());
    p = to.is_absolute() ? to : p.parent_path() / to;
  }
  throw Error(path + ": too many levels of symbolic links");
}
}  // namespace

StagedFile::StagedFile(std::string path, std::string bytes) : m_path(std::move(path)) {
  struct stat st {};
  if (::stat(m_path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    if (S_ISDIR(st.st_mode)) throw Error(m_path + ": is a folder, not a file");
    m_direct = true;
    m_bytes = std::move(bytes);
    return;
  }
  const std::filesystem::path dir = std::filesystem::path(writeTarget(m_path)).parent_path();
  const std::string tmp = tempNameIn(dir.empty() ? std::filesystem::path(".") : dir);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(m_path + ": cannot create file: " + errnoText(errno));
  try {
    writeAll(fd, bytes, m_path);
    if (::fsync(fd) != 0) throw Error(m_path + ": write failed: " + errnoText(errno));
  } catch (...) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw Error(m_path + ": write failed: " + errnoText(e));
  }
  m_tmp = tmp;
}

StagedFile::StagedFile(StagedFile&& o) noexcept
    : m_path(std::move(o.m_path)), m_tmp(std::move(o.m_tmp)), m_bytes(std::move(o.m_bytes)), m_direct(o.m_direct) {
  o.m_tmp.clear();
  o.m_direct = false;
}

StagedFile::~StagedFile() {
  if (!m_tmp.empty()) ::unlink(m_tmp.c_str());
}

void StagedFile::commit() {
  if (m_direct) {
    // O_NONBLOCK for the open only: a FIFO nobody reads fails with ENXIO instead of waiting.
    const int fd = ::open(m_path.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
      const int e = errno;
      if (e == ENXIO) throw Error(m_path + ": a FIFO with no reader");
      throw Error(m_path + ": cannot open for writing: " + errnoText(e));
    }
    try {
      const int flags = ::fcntl(fd, F_GETFL);
      if (flags >= 0) ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
      writeAll(fd, m_bytes, m_path);
    } catch (...) {
      ::close(fd);
      throw;
    }
    if (::close(fd) != 0) throw Error(m_path + ": write failed: " + errnoText(errno));
    m_direct = false;
    return;
  }
  if (m_tmp.empty()) return;  // committed already
  if (::rename(m_tmp.c_str(), writeTarget(m_path).c_str()) != 0) {
    const int e = errno;
    ::unlink(m_tmp.c_str());
    m_tmp.clear();
    throw Error(m_path + ": cannot rename into place: " + errnoText(e));
  }
  m_tmp.clear();
}

void commitAll(std::vector<StagedFile>& files) {
  for (StagedFile& f : files)
    if (f.direct()) f.commit();
  for (StagedFile& f : files) f.commit();
}

void writeFileAtomic(const std::string& path, const std::string& bytes) { StagedFile(path, bytes).commit(); }

}  // namespace rtb
