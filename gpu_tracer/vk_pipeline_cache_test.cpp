// The pipeline cache's header check (the Vulkan spec's VkPipelineCacheHeaderVersionOne) and its
// round trip through a file on the first device there is.
#include "vk_pipeline_cache.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include "rtb/error.h"

namespace rtb::vk {
namespace {

constexpr std::uint8_t kUuid[VK_UUID_SIZE] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};

std::vector<std::uint8_t> header(std::uint32_t vendor, std::uint32_t device, const std::uint8_t (&uuid)[VK_UUID_SIZE],
                                 std::size_t extra = 64) {
  VkPipelineCacheHeaderVersionOne h{};
  h.headerSize = sizeof h;
  h.headerVersion = VK_PIPELINE_CACHE_HEADER_VERSION_ONE;
  h.vendorID = vendor, h.deviceID = device;
  std::memcpy(h.pipelineCacheUUID, uuid, VK_UUID_SIZE);
  std::vector<std::uint8_t> v(sizeof h + extra, 0xab);
  std::memcpy(v.data(), &h, sizeof h);
  return v;
}

TEST(PipelineCacheHeader, AcceptsThisDevicesHeader) {
  const auto v = header(0x10de, 0x2330, kUuid);
  EXPECT_EQ(pipelineCacheHeaderProblem(v.data(), v.size(), 0x10de, 0x2330, kUuid), "");
}

TEST(PipelineCacheHeader, RejectsTruncatedForeignAndCorrupt) {
  const auto v = header(0x10de, 0x2330, kUuid);
  EXPECT_NE(pipelineCacheHeaderProblem(v.data(), 31, 0x10de, 0x2330, kUuid), "");        // truncated header
  EXPECT_NE(pipelineCacheHeaderProblem(v.data(), v.size(), 0x1002, 0x2330, kUuid), "");  // another vendor
  EXPECT_NE(pipelineCacheHeaderProblem(v.data(), v.size(), 0x10de, 0x2331, kUuid), "");  // another device
  std::uint8_t other[VK_UUID_SIZE] = {};
  EXPECT_NE(pipelineCacheHeaderProblem(v.data(), v.size(), 0x10de, 0x2330, other), "");  // another driver
  auto bad = v;
  bad[4] = 2;  // header version
  EXPECT_NE(pipelineCacheHeaderProblem(bad.data(), bad.size(), 0x10de, 0x2330, kUuid), "");
  bad = v;
  bad[0] = 200;  // header size beyond the file
  EXPECT_NE(pipelineCacheHeaderProblem(bad.data(), 100, 0x10de, 0x2330, kUuid), "");
  std::vector<std::uint8_t> junk(4096, 0x5a);
  EXPECT_NE(pipelineCacheHeaderProblem(junk.data(), junk.size(), 0x10de, 0x2330, kUuid), "");
}

TEST(PipelineCacheFile, RoundTripsAndIgnoresACorruptFile) {
  std::unique_ptr<Context> ctx;
  try {
    ctx = std::make_unique<Context>(-1);
  } catch (const Error& e) {
    GTEST_SKIP() << "no Vulkan device: " << e.what();
  }
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("rtb_pipeline_cache_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  std::string path;
  {
    PipelineCacheFile c(*ctx, 42, dir.string());
    EXPECT_FALSE(c.loaded());
    EXPECT_EQ(c.warning(), "");
    c.save();
    path = c.path();
    EXPECT_TRUE(fs::exists(path)) << path;
    EXPECT_GE(fs::file_size(path), 32u);
  }
  {
    PipelineCacheFile c(*ctx, 42, dir.string());
    EXPECT_TRUE(c.loaded());
    EXPECT_EQ(c.warning(), "");
  }
  {
    PipelineCacheFile other(*ctx, 43, dir.string());  // another shader build: another file
    EXPECT_NE(other.path(), path);
    EXPECT_FALSE(other.loaded());
  }
  for (const std::size_t size : {std::size_t(7), std::size_t(4096)}) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << std::string(size, 'x');
    PipelineCacheFile c(*ctx, 42, dir.string());
    EXPECT_FALSE(c.loaded());
    EXPECT_NE(c.warning().find("ignoring pipeline cache"), std::string::npos) << c.warning();
    c.save();  // replaced by a valid one
    PipelineCacheFile again(*ctx, 42, dir.string());
    EXPECT_TRUE(again.loaded());
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rtb::vk
