#include "vk_pipeline_cache.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "rtb/error.h"

namespace rtb::vk {

std::string pipelineCacheDir() {
  if (const char* d = std::getenv("RTB_PIPELINE_CACHE_DIR")) return std::strcmp(d, "off") ? d : "";
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/rtbench";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/rtbench";
  return "";
}

std::string pipelineCacheHeaderProblem(const void* data, std::size_t size, std::uint32_t vendorID,
                                       std::uint32_t deviceID, const std::uint8_t (&uuid)[VK_UUID_SIZE]) {
  VkPipelineCacheHeaderVersionOne h;
  static_assert(sizeof h == 32, "the Vulkan spec's header is 32 bytes");
  if (size < sizeof h) return "shorter than a pipeline cache header (" + std::to_string(size) + " bytes)";
  std::memcpy(&h, data, sizeof h);
  if (h.headerSize < sizeof h || h.headerSize > size) return "header size " + std::to_string(h.headerSize) + " invalid";
  if (h.headerVersion != VK_PIPELINE_CACHE_HEADER_VERSION_ONE)
    return "header version " + std::to_string(int(h.headerVersion)) + ", not 1";
  if (h.vendorID != vendorID || h.deviceID != deviceID) return "written for another device";
  if (std::memcmp(h.pipelineCacheUUID, uuid, VK_UUID_SIZE) != 0) return "written by another driver build";
  return "";
}

std::uint64_t spirvHash(std::uint64_t h, const std::uint32_t* words, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i)
    for (int b = 0; b < 4; ++b) h = (h ^ ((words[i] >> (8 * b)) & 0xffu)) * 1099511628211ull;
  return h;
}

namespace {

std::vector<char> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

PipelineCacheFile::PipelineCacheFile(Context& ctx, std::uint64_t shaderHash, const std::string& dir)
    : m_device(ctx.device) {
  VkPhysicalDeviceProperties p;
  vkGetPhysicalDeviceProperties(ctx.physical, &p);
  std::vector<char> data;
  if (!dir.empty()) {
    char name[96];
    std::snprintf(name, sizeof name, "/pipelines-%08x-%08x-%08x-%016llx.bin", p.vendorID, p.deviceID, p.driverVersion,
                  static_cast<unsigned long long>(shaderHash));
    std::string uuid;
    for (std::uint8_t b : p.pipelineCacheUUID) uuid += "0123456789abcdef"[b >> 4], uuid += "0123456789abcdef"[b & 15];
    m_path = dir + "/" + uuid + name;
    data = readFile(m_path);
    if (!data.empty()) {
      const std::string why =
          pipelineCacheHeaderProblem(data.data(), data.size(), p.vendorID, p.deviceID, p.pipelineCacheUUID);
      if (!why.empty()) {
        m_warning = "ignoring pipeline cache " + m_path + ": " + why;
        data.clear();
      }
    }
  }
  VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  ci.initialDataSize = data.size();
  ci.pInitialData = data.empty() ? nullptr : data.data();
  RTB_VK(vkCreatePipelineCache(m_device, &ci, nullptr, &m_cache));
  m_loaded = !data.empty();
}

PipelineCacheFile::~PipelineCacheFile() {
  if (m_cache) vkDestroyPipelineCache(m_device, m_cache, nullptr);
}

void PipelineCacheFile::save() {
  if (m_path.empty()) return;
  std::size_t size = 0;
  RTB_VK(vkGetPipelineCacheData(m_device, m_cache, &size, nullptr));
  std::vector<char> data(size);
  RTB_VK(vkGetPipelineCacheData(m_device, m_cache, &size, data.data()));
  data.resize(size);
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(m_path).parent_path(), ec);
  const std::string tmp = m_path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(data.data(), std::streamsize(data.size()));
    if (!out.good()) ec = std::make_error_code(std::errc::io_error);
  }
  if (!ec) fs::rename(tmp, m_path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    m_warning = "could not write pipeline cache " + m_path;
  }
}

}  // namespace rtb::vk
