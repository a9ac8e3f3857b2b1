// The engine's own VkPipelineCache on disk, so that a new rt-vulkan process creates its pipelines
// from the last process's driver binaries instead of compiling them again. One file per
// (device pipeline-cache UUID, driver version, hash of the engine's SPIR-V): another device, driver
// or shader build never reads it. A file whose header (VkPipelineCacheHeaderVersionOne) does not
// name this device, or that is shorter than its header, is ignored with a warning and replaced,
// never passed to the driver; files are written to a temporary name and renamed (atomic).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "vk_context.h"

namespace rtb::vk {

// The directory: RTB_PIPELINE_CACHE_DIR ("off" or empty: no cache), else $XDG_CACHE_HOME/rtbench,
// else $HOME/.cache/rtbench; "" when there is none.
std::string pipelineCacheDir();

// Why `data` (a cache file's bytes) is not a pipeline cache of this device: empty when it is.
std::string pipelineCacheHeaderProblem(const void* data, std::size_t size, std::uint32_t vendorID,
                                       std::uint32_t deviceID, const std::uint8_t (&uuid)[VK_UUID_SIZE]);

class PipelineCacheFile {
 public:
  // Opens (or starts) the cache of `ctx`'s device for shaders hashing to `shaderHash`, in `dir`
  // ("" : an in-memory cache only). A file that fails the header check is ignored (warning()).
  PipelineCacheFile(Context& ctx, std::uint64_t shaderHash, const std::string& dir);
  ~PipelineCacheFile();
  PipelineCacheFile(const PipelineCacheFile&) = delete;
  PipelineCacheFile& operator=(const PipelineCacheFile&) = delete;

  VkPipelineCache get() const { return m_cache; }
  // Writes the cache's data to the file (temporary name, then rename); a failure to write is a
  // warning, never an error: the render does not depend on it.
  void save();
  const std::string& path() const { return m_path; }
  bool loaded() const { return m_loaded; }                  // the file was there and accepted
  const std::string& warning() const { return m_warning; }  // why a file was ignored or not written

 private:
  VkDevice m_device = VK_NULL_HANDLE;
  VkPipelineCache m_cache = VK_NULL_HANDLE;
  std::string m_path, m_warning;
  bool m_loaded = false;
};

// FNV-1a 64 over SPIR-V words (the shader hash of the cache key).
std::uint64_t spirvHash(std::uint64_t h, const std::uint32_t* words, std::size_t count);
inline constexpr std::uint64_t kSpirvHashSeed = 1469598103934665603ull;

}  // namespace rtb::vk
