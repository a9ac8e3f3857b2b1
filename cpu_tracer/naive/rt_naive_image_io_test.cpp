// rt-naive's image outputs as a user meets them: OpenImageIO loaded only for its formats, the
// provenance in EXR and PNG files, --srgb on a float format, a missing OpenImageIO plugin.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "rtb/image.h"

namespace rtb {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code = -1;
  std::string err;
};

class CliImages : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    m_dir =
        fs::temp_directory_path() / ("rtb_cli_images_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
  }
  void TearDown() override { fs::remove_all(m_dir); }
  std::string p(const std::string& name) const { return (m_dir / name).string(); }
  // rt-naive on a tiny render; `env` prefixes the command (VAR=value ...).
  Outcome naive(const std::string& args, const std::string& env = "") const {
    const std::string cmd =
        env + " timeout 60 " + RTB_NAIVE_BIN + " --width 8 --height 6 " + args + " 2>" + p(".stderr");
    Outcome r;
    const int status = std::system(cmd.c_str());
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::ifstream f(p(".stderr"));
    r.err.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    return r;
  }
  fs::path m_dir;
};

std::string attribute(const std::vector<ImageAttribute>& all, const std::string& name) {
  for (const ImageAttribute& a : all)
    if (a.name == name) return a.text();
  return "<absent>";
}

// The dynamic linker's own record (LD_DEBUG=files) of what the process loaded.
TEST_F(CliImages, PfmOutputNeverLoadsOpenImageIO) {
#ifdef RTB_OIIO_LINKED
  GTEST_SKIP() << "this sanitizer build links OpenImageIO in (common/CMakeLists.txt)";
#endif
  const Outcome pfm = naive("--quiet --out " + p("a.pfm"), "LD_DEBUG=files");
  ASSERT_EQ(pfm.code, 0) << pfm.err;
  EXPECT_EQ(pfm.err.find("libOpenImageIO"), std::string::npos);
  EXPECT_EQ(pfm.err.find("librtb_oiio"), std::string::npos);
#ifdef RTB_WITH_OIIO
  const Outcome exr = naive("--quiet --out " + p("a.exr"), "LD_DEBUG=files");
  ASSERT_EQ(exr.code, 0) << exr.err;
  EXPECT_NE(exr.err.find("librtb_oiio"), std::string::npos);
  EXPECT_NE(exr.err.find("libOpenImageIO"), std::string::npos);
#endif
}

#ifdef RTB_WITH_OIIO
TEST_F(CliImages, ExrAndPngCarryTheRenderSettings) {
  for (const char* name : {"a.exr", "a.png"}) {
    const Outcome o = naive("--quiet --scene pen-glass --spp 2 --depth 3 --seed 7 --bias 0.002 --out " + p(name));
    ASSERT_EQ(o.code, 0) << o.err;
    const std::vector<ImageAttribute> a = readImageAttributes(p(name));
    EXPECT_EQ(attribute(a, "rtb:engine"), "naive") << name;
    EXPECT_EQ(attribute(a, "rtb:program"), "rt-naive") << name;
    EXPECT_EQ(attribute(a, "rtb:scene"), "pen-glass") << name;
    EXPECT_EQ(attribute(a, "rtb:spp"), "2") << name;
    EXPECT_EQ(attribute(a, "rtb:max_depth"), "3") << name;
    EXPECT_EQ(attribute(a, "rtb:seed"), "7") << name;
    EXPECT_EQ(attribute(a, "rtb:bias"), "0.002") << name;
    EXPECT_EQ(attribute(a, "rtb:width"), "8") << name;
    EXPECT_NE(attribute(a, "rtb:commit"), "<absent>") << name;
    EXPECT_NE(attribute(a, "rtb:render_seconds"), "<absent>") << name;
  }
}

TEST_F(CliImages, SrgbOnAFloatFormatWarns) {
  const Outcome exr = naive("--srgb --quiet --out " + p("a.exr"));
  ASSERT_EQ(exr.code, 0) << exr.err;
  EXPECT_NE(exr.err.find("warning: --srgb has no effect on " + p("a.exr")), std::string::npos) << exr.err;
  const Outcome png = naive("--srgb --quiet --out " + p("a.png"));
  ASSERT_EQ(png.code, 0) << png.err;
  EXPECT_EQ(png.err.find("--srgb"), std::string::npos) << png.err;
}

TEST_F(CliImages, MissingPluginIsNamedAndPfmStillWorks) {
#ifdef RTB_OIIO_LINKED
  GTEST_SKIP() << "this sanitizer build links OpenImageIO in (common/CMakeLists.txt)";
#endif
  const std::string env = "RTB_OIIO_PLUGIN=" + p("nowhere/librtb_oiio.so");
  const Outcome exr = naive("--quiet --out " + p("a.exr"), env);
  EXPECT_EQ(exr.code, 1);
  EXPECT_NE(exr.err.find("librtb_oiio.so did not load"), std::string::npos) << exr.err;
  EXPECT_NE(exr.err.find(p("nowhere/librtb_oiio.so") + " (missing)"), std::string::npos) << exr.err;
  EXPECT_FALSE(fs::exists(p("a.exr")));
  const Outcome pfm = naive("--quiet --out " + p("a.pfm"), env);
  EXPECT_EQ(pfm.code, 0) << pfm.err;
}

// A plugin path that is a symlink loop is named with the reason, not a raw filesystem exception.
TEST_F(CliImages, PluginPathInASymlinkLoopIsNamedWithTheReason) {
#ifdef RTB_OIIO_LINKED
  GTEST_SKIP() << "this sanitizer build links OpenImageIO in (common/CMakeLists.txt)";
#endif
  fs::create_symlink(p("loop.so"), p("loop.so"));
  const Outcome exr = naive("--quiet --out " + p("a.exr"), "RTB_OIIO_PLUGIN=" + p("loop.so"));
  EXPECT_EQ(exr.code, 1);
  EXPECT_NE(exr.err.find("librtb_oiio.so did not load: tried " + p("loop.so") + " (Too many levels of symbolic links)"),
            std::string::npos)
      << exr.err;
  EXPECT_EQ(exr.err.find("filesystem error"), std::string::npos) << exr.err;
  EXPECT_FALSE(fs::exists(p("a.exr")));
}
#endif

}  // namespace
}  // namespace rtb
