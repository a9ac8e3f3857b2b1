#include "rtbench_output.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <thread>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/metrics.h"
#include "rtb/provenance.h"

namespace rtb::bench {

namespace fs = std::filesystem;

namespace {

// Every recorded point is already in the CSV (written by temp file and rename), so an interrupt
// has nothing to flush, like SIGKILL: the handler only says so, and whether there is a CSV yet
// (access() is async-signal-safe).
char g_tablePath[4096] = "";
char g_interruptMessage[4600] = "rtbench: interrupted\n";
char g_nothingMessage[512] = "rtbench: interrupted\n";
extern "C" void onInterrupt(int sig) {
  const char* m = ::access(g_tablePath, F_OK) == 0 ? g_interruptMessage : g_nothingMessage;
  const ssize_t n = ::write(2, m, std::strlen(m));
  (void)n;
  ::_exit(128 + sig);
}

}  // namespace

void createOutputFolders(const fs::path& out) {
  for (const char* d : kOutputFolders) {
    std::error_code ec;
    fs::create_directories(out / d, ec);
    if (ec)
      throw Error("--out " + out.string() + ": cannot create folder '" + (out / d).string() + "': " + ec.message());
    // create_directories succeeds on an existing folder it cannot write in: say so before any work.
    if (::access((out / d).c_str(), W_OK | X_OK) != 0)
      throw Error("--out " + out.string() + ": cannot write in folder '" + (out / d).string() +
                  "': " + std::strerror(errno));
  }
}

int lockOutputFolder(const fs::path& out) {
  const fs::path lock = out / ".rtbench.lock";
  const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(lock.string() + ": cannot create the lock file: " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    throw Error(out.string() + ": another rtbench is writing this folder; wait for it or choose another --out");
  }
  return fd;
}

// Never results (each run's Google Benchmark JSON is complete after every point and is kept).
int removeStaleTempFiles(const fs::path& out) {
  int removed = 0;
  for (const char* d : kOutputFolders) {
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(out / d, ec)) {
      const std::string name = e.path().filename().string();
      const bool temp = name.size() > 1 && name[0] == '.' && name.find(".tmp") != std::string::npos;
      if (temp && e.is_regular_file() && fs::remove(e.path(), ec)) ++removed;
    }
  }
  return removed;
}

std::string pathInsideProblem(const fs::path& root, const std::string& rel, fs::path& resolved) {
  const fs::path p(rel);
  if (p.is_absolute()) return "is an absolute path; a results folder names its files relative to itself";
  for (const fs::path& part : p)
    if (part == "..") return "climbs out of the folder with '..'";
  std::error_code ec;
  resolved = fs::weakly_canonical(root / p, ec);
  if (ec || std::mismatch(root.begin(), root.end(), resolved.begin(), resolved.end()).first != root.end())
    return "leads outside the folder (through a symlink)";
  return "";
}

void waitForPath(const std::string& path) {
  writeFileAtomic(path + ".waiting", "");
  while (!fs::exists(path)) std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

void installInterruptHandlers(const fs::path& table) {
  std::snprintf(g_tablePath, sizeof g_tablePath, "%s", table.c_str());
  std::snprintf(g_interruptMessage, sizeof g_interruptMessage,
                "\nrtbench: interrupted; finished points are in %s; run the same command again to continue\n",
                table.c_str());
  std::snprintf(g_nothingMessage, sizeof g_nothingMessage,
                "\nrtbench: interrupted before any point was recorded; run the same command again to start\n");
  struct sigaction sa {};
  sa.sa_handler = onInterrupt;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

bool readImageMatching(const fs::path& file, const std::string& checksum, Image& image) {
  image = Image();
  try {
    image = readImage(file.string());
  } catch (const Error&) {
  }
  return imageChecksum(image) == checksum;
}

std::string ImageWriter::writeRender(const Image& image, const SweepPoint& point, const RenderResult& run) const {
  const std::string stem = point.fileStem();
  WriteOptions linear;
  linear.attributes = renderProvenance("rtbench", point.scene, point.settings(), run);
  std::erase_if(linear.attributes,
                [](const ImageAttribute& a) { return a.name.ends_with("_seconds") || a.name == "rtb:rays_total"; });
  linear.attributes.push_back({"rtb:point", point.key()});
  const std::string rel = std::string("images/") + stem + (m_haveOiio ? ".exr" : ".pfm");
  writeImage(image, (m_out / rel).string(), linear);
  WriteOptions srgb = linear;
  srgb.srgb = true;
  writeImage(image, (m_out / ("images/" + stem + (m_haveOiio ? ".png" : ".ppm"))).string(), srgb);
  return rel;
}

std::string ImageWriter::writeHeatmap(const Image& a, const Image& b, const std::string& stem) const {
  const std::string rel = "heatmaps/" + stem + (m_haveOiio ? ".png" : ".ppm");
  writeImage(diffHeatmap(a, b, m_heatmapMax), (m_out / rel).string());
  return rel;
}

}  // namespace rtb::bench
