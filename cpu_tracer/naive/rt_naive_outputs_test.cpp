// rt-naive's outputs against hostile paths and signals, third round: outputs that are one file
// (names, symlinks, hard links), a symlinked output, Ctrl-C twice while the outputs are committed,
// and the provenance of the cost image. Each test runs the CLI as a subprocess.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtb/image.h"

namespace rtb {
namespace {

namespace fs = std::filesystem;

class Outputs : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    m_dir = fs::temp_directory_path() / ("rtb_outputs_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
  }
  void TearDown() override { fs::remove_all(m_dir); }
  std::string p(const std::string& name) const { return (m_dir / name).string(); }
  void write(const std::string& name, const std::string& text) const { std::ofstream(p(name)) << text; }
  std::string read(const std::string& name) const {
    std::ifstream f(p(name), std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  // A tiny render with `args`; returns the exit status, stderr in m_err.
  int naive(const std::string& args, const std::string& env = "") {
    const std::string cmd = env + " " + RTB_NAIVE_BIN + " --quiet --scene mirror-box --width 8 --height 6 --spp 1 " +
                            "--depth 1 --no-estimate " + args + " 2>" + p(".err");
    const int status = std::system(cmd.c_str());
    std::ifstream e(p(".err"));
    m_err.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  fs::path m_dir;
  std::string m_err;
};

TEST_F(Outputs, OutputsThatAreOneFileAreRefusedBeforeRendering) {
  write("same.pfm", "keep");
  fs::create_symlink(p("same.pfm"), p("link.pfm"));
  fs::create_hard_link(p("same.pfm"), p("hard.pfm"));
  const std::string cases[] = {
      "--out same.pfm --cost-image same.pfm", "--stats same.pfm --cost-image same.pfm",
      "--out same.pfm --stats same.pfm",      "--out link.pfm --stats same.pfm",
      "--out hard.pfm --cost-image same.pfm", "--out ./x/../same.pfm --stats same.pfm",
  };
  fs::create_directories(m_dir / "x");
  for (const std::string& c : cases) {
    std::string args;
    for (std::size_t i = 0; i < c.size();) {  // the file names into the test folder
      const std::size_t sp = c.find(' ', i), end = sp == std::string::npos ? c.size() : sp;
      const std::string word = c.substr(i, end - i);
      args += (word.rfind("--", 0) == 0 ? word : p(word)) + " ";
      i = end + 1;
    }
    EXPECT_EQ(naive(args), 1) << c << ": " << m_err;
    EXPECT_NE(m_err.find("are the same file"), std::string::npos) << c << ": " << m_err;
    EXPECT_EQ(read("same.pfm"), "keep") << c;
  }
  EXPECT_EQ(naive("--out " + p("a.pfm") + " --stats " + p("a.json") + " --cost-image " + p("c.pfm")), 0) << m_err;
}

TEST_F(Outputs, ASymlinkedOutputIsWrittenThroughAndTheLinkKept) {
  fs::create_directories(m_dir / "real");
  write("real/image.pfm", "old");
  fs::create_symlink("real/image.pfm", p("link.pfm"));
  fs::create_symlink("real/new.json", p("dangling.json"));
  ASSERT_EQ(naive("--out " + p("link.pfm") + " --stats " + p("dangling.json")), 0) << m_err;
  EXPECT_TRUE(fs::is_symlink(p("link.pfm")));
  EXPECT_TRUE(fs::is_symlink(p("dangling.json")));
  EXPECT_EQ(readImage(p("real/image.pfm")).width, 8u);
  EXPECT_EQ(nlohmann::json::parse(read("real/new.json")).at("settings").at("width"), 8);
}

// Two SIGINTs at each step of staging and committing three outputs (3 stagings, 3 renames): the
// outputs are all new, no temp file is left, and the exit says what was written.
TEST_F(Outputs, CtrlCTwiceWhileCommittingLeavesEveryOutputNew) {
  for (int step = 0; step < 6; ++step) {
    SCOPED_TRACE("step " + std::to_string(step));
    for (const char* f : {"o.pfm", "c.pfm", "s.json"}) write(f, "OLD");
    const int code = naive("--out " + p("o.pfm") + " --cost-image " + p("c.pfm") + " --stats " + p("s.json"),
                           "RTB_TEST_SIGNAL_AT_COMMIT_STEP=" + std::to_string(step));
    EXPECT_EQ(code, 130) << m_err;
    EXPECT_NE(m_err.find("SIGINT: stopped at 1 of 1 spp; wrote "), std::string::npos) << m_err;
    EXPECT_EQ(m_err.find("nothing written"), std::string::npos) << m_err;
    for (const char* f : {"o.pfm", "c.pfm", "s.json"}) EXPECT_NE(read(f), "OLD") << f;
    EXPECT_EQ(nlohmann::json::parse(read("s.json")).at("partial"), false);
    for (const fs::directory_entry& e : fs::directory_iterator(m_dir))
      EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  }
}

TEST_F(Outputs, TheCostImageCarriesTheRendersProvenanceAndHowMuchItHolds) {
  if (!imageFormatSupported("x.exr")) GTEST_SKIP() << "no OpenImageIO in this build";
  ASSERT_EQ(naive("--out " + p("o.exr") + " --cost-image " + p("c.exr")), 0) << m_err;
  for (const char* f : {"o.exr", "c.exr"}) {
    SCOPED_TRACE(f);
    std::map<std::string, std::string> a;
    for (const ImageAttribute& x : readImageAttributes(p(f))) a[x.name] = x.text();
    EXPECT_EQ(a["rtb:scene"], "mirror-box");
    EXPECT_EQ(a["rtb:spp"], "1");
    EXPECT_EQ(a["rtb:spp_reached"], "1");
    EXPECT_EQ(a["rtb:partial"], "false");
    EXPECT_EQ(a["rtb:engine"].empty(), false);
  }
  std::map<std::string, std::string> c;
  for (const ImageAttribute& x : readImageAttributes(p("c.exr"))) c[x.name] = x.text();
  EXPECT_EQ(c["rtb:content"], "cost per pixel: R rays traced, G microseconds");
}

}  // namespace
}  // namespace rtb
