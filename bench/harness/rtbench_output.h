// An rtbench output folder: its subfolders, the lock that keeps it to one rtbench at a time, the
// temp files a kill leaves behind, the interrupt handlers, and the images and heatmaps written
// into it.
#pragma once

#include <filesystem>
#include <string>

#include "rtb/image.h"
#include "rtb/render.h"
#include "rtbench_sweep.h"

namespace rtb::bench {

// The output folder and its subfolders ("" is the folder itself).
inline constexpr const char* kOutputFolders[] = {"", "images", "heatmaps", "reference", "gbench"};

// Creates the folder and its subfolders. Throws rtb::Error naming --out and the folder when one
// cannot be created or written in.
void createOutputFolders(const std::filesystem::path& out);

// Takes the folder's advisory lock, held until the process exits (the kernel drops it however the
// process dies). Returns its file descriptor; throws rtb::Error when another rtbench holds it.
int lockOutputFolder(const std::filesystem::path& out);

// Removes the temp files of writes a kill cut off (".NAME.tmpN" beside their target, in the folder
// and its subfolders); returns how many. Only safe under the folder lock.
int removeStaleTempFiles(const std::filesystem::path& out);

// A path a results folder names (a CSV column: image, heatmap_ref, ...) is untrusted input: it must
// be relative, without "..", and lead, every symlink followed, inside the folder `root` (given
// canonical). Returns what is wrong with it ("" when nothing; then `resolved` is the real path).
std::string pathInsideProblem(const std::filesystem::path& root, const std::string& rel,
                              std::filesystem::path& resolved);

// Testing: creates path + ".waiting", then waits until `path` exists (so that a test can let
// another run go first at exactly that moment).
void waitForPath(const std::string& path);

// SIGINT and SIGTERM end the process at once with 128 + signal, after one line naming `table`.
void installInterruptHandlers(const std::filesystem::path& table);

// Reads `file` into `image`; false when it is unreadable or its imageChecksum differs from
// `checksum` (then `image` is whatever could be read, or empty).
bool readImageMatching(const std::filesystem::path& file, const std::string& checksum, Image& image);

// Where a point's images go, in the formats this build writes (EXR/PNG with OpenImageIO, else
// PFM/PPM).
class ImageWriter {
 public:
  ImageWriter(std::filesystem::path out, bool haveOiio, double heatmapMax)
      : m_out(std::move(out)), m_haveOiio(haveOiio), m_heatmapMax(heatmapMax) {}
  // The point's linear and sRGB image with their provenance (no timings: the row has them);
  // returns the linear one's path relative to the folder.
  std::string writeRender(const Image& image, const SweepPoint& point, const RenderResult& run) const;
  // The difference heatmap of a against b, as heatmaps/<stem>; returns its relative path.
  std::string writeHeatmap(const Image& a, const Image& b, const std::string& stem) const;
  bool haveOiio() const { return m_haveOiio; }

 private:
  std::filesystem::path m_out;
  bool m_haveOiio;
  double m_heatmapMax;
};

}  // namespace rtb::bench
