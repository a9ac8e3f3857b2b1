// rt-compare as a script uses it: idiff's thresholds and exit codes, the PSNR convention it
// prints, FLIP, the heatmap's fixed scale and colour bar, --version.
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtb/image.h"

namespace rtb {
namespace {

namespace fs = std::filesystem;

class RtCompareCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    m_dir = fs::temp_directory_path() / ("rtb_compare_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
    // a and b differ in one pixel of 16 by 0.01; c is a's size doubled.
    Image a(4, 4), b(4, 4), c(8, 4);
    for (float& v : a.rgb) v = 0.5f;
    b = a;
    b.rgb[0] = 0.51f;
    writeImage(a, p("a.pfm"));
    writeImage(b, p("b.pfm"));
    writeImage(c, p("c.pfm"));
  }
  void TearDown() override { fs::remove_all(m_dir); }
  std::string p(const std::string& name) const { return (m_dir / name).string(); }
  int compare(const std::string& args) {
    const int status =
        std::system((std::string(RT_COMPARE_EXE) + " " + args + " >" + p("out") + " 2>" + p("err")).c_str());
    std::ifstream o(p("out")), e(p("err"));
    m_out.assign(std::istreambuf_iterator<char>(o), std::istreambuf_iterator<char>());
    m_err.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  fs::path m_dir;
  std::string m_out, m_err;
};

TEST_F(RtCompareCli, ExitCodesAreIdiffs) {
  EXPECT_EQ(compare(p("a.pfm") + " " + p("a.pfm")), 0) << m_out;
  EXPECT_NE(m_out.find("PASS"), std::string::npos) << m_out;
  // idiff's defaults: any pixel over 1e-6 fails.
  EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm")), 2) << m_out;
  EXPECT_NE(m_out.find("FAILURE"), std::string::npos) << m_out;
  // Under -fail but over -warn, in idiff's one-dash spelling.
  EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " -fail 0.02 -warn 0.005"), 1) << m_out << m_err;
  EXPECT_NE(m_out.find("WARNING"), std::string::npos) << m_out;
  EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " --fail 0.02 --warn 0.02"), 0) << m_out << m_err;
  // One pixel of 16 is 6.25 %: allowed by --failpercent 10, not by 5.
  EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " --fail 0.001 --failpercent 10 --warn 1"), 0) << m_out;
  EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " --fail 0.001 --failpercent 5 --warn 1"), 2) << m_out;
  // --hardfail: any pixel over it fails, whatever the percentage.
  EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " --fail 0.001 --failpercent 50 --hardfail 0.005 --warn 1"), 2);
  EXPECT_EQ(compare(p("a.pfm") + " " + p("c.pfm")), 3) << m_err;
  EXPECT_NE(m_err.find("is 4x4 but"), std::string::npos) << m_err;
  EXPECT_EQ(compare(p("a.pfm") + " " + p("missing.pfm")), 4);
  EXPECT_NE(m_err.find("missing.pfm"), std::string::npos) << m_err;
  EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " --fail -1"), 4);
  EXPECT_NE(m_err.find("--fail"), std::string::npos) << m_err;
}

TEST_F(RtCompareCli, PrintsThePsnrConventionAndOffersIdiffs) {
  // Peak 3 in both: idiff's PSNR is 20 log10(3) = 9.54 dB above the peak-1 value.
  Image a(2, 1), b(2, 1);
  a.rgb = {3, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f};
  b = a;
  b.rgb[1] = 0.6f;
  writeImage(a, p("hi_a.pfm"));
  writeImage(b, p("hi_b.pfm"));
  compare(p("hi_a.pfm") + " " + p("hi_b.pfm") + " --json " + p("one.json"));
  EXPECT_NE(m_out.find("(peak 1; --psnr-peak max for idiff's)"), std::string::npos) << m_out;
  compare(p("hi_a.pfm") + " " + p("hi_b.pfm") + " --psnr-peak max --json " + p("max.json"));
  EXPECT_NE(m_out.find("(peak 3, idiff's convention)"), std::string::npos) << m_out;
  const auto one = nlohmann::json::parse(std::ifstream(p("one.json"))),
             max = nlohmann::json::parse(std::ifstream(p("max.json")));
  EXPECT_NEAR(max["psnr"].get<double>() - one["psnr"].get<double>(), 20 * std::log10(3.0), 1e-6);
  EXPECT_EQ(max["psnr_peak"].get<double>(), 3.0);
  EXPECT_GT(one["flip"].get<double>(), 0.0);
  EXPECT_EQ(one["verdict"], "FAILURE");
  EXPECT_EQ(one["exit_code"], 2);
}

TEST_F(RtCompareCli, OutputsThatAreOneFileOrAnInputAreRefusedBeforeWriting) {
  std::ofstream(p("same.json")) << "keep";
  fs::create_symlink(p("same.json"), p("link.pfm"));
  fs::create_hard_link(p("same.json"), p("hard.pfm"));
  for (const std::string& heatmap : {"same.json", "link.pfm", "hard.pfm"}) {
    EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " --heatmap " + p(heatmap) + " --json " + p("same.json")), 4)
        << heatmap;
    EXPECT_NE(m_err.find("are the same file"), std::string::npos) << m_err;
  }
  EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " --heatmap " + p("b.pfm")), 4);
  EXPECT_NE(m_err.find("input " + p("b.pfm") + " and --heatmap"), std::string::npos) << m_err;
  std::ifstream in(p("same.json"));
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "keep");
  EXPECT_EQ(readImage(p("b.pfm")).rgb[0], 0.51f);
  EXPECT_EQ(compare(p("a.pfm") + " " + p("a.pfm")), 0) << m_err;  // one image against itself is fine
}

TEST_F(RtCompareCli, HeatmapHasAFixedScaleAndAColourBar) {
  // a vs b differ by 0.01: on the default fixed scale (0.05) that pixel is far from red; with
  // --scale auto it is the pair's maximum, so red.
  ASSERT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " --heatmap " + p("fixed.pfm")), 2) << m_err;
  EXPECT_NE(m_out.find("from 0 (black, left) to 0.05 (red, right)"), std::string::npos) << m_out;
  compare(p("a.pfm") + " " + p("b.pfm") + " --scale auto --heatmap " + p("auto.pfm"));
  EXPECT_NE(m_out.find("(auto: this pair's largest difference)"), std::string::npos) << m_out;
  const Image fixed = readImage(p("fixed.pfm")), automatic = readImage(p("auto.pfm"));
  EXPECT_GT(fixed.height, 4u);  // the colour bar below the 4x4 map
  EXPECT_EQ(fixed.width, 4u);
  EXPECT_EQ(automatic.at(0, 0), glm::vec3(1, 0, 0));
  EXPECT_LT(fixed.at(0, 0).x, 0.01f);  // 0.01 / 0.05 = 0.2 of the ramp: blue, no red
  EXPECT_GT(fixed.at(0, 0).z, 0.5f);
  EXPECT_EQ(fixed.at(1, 0), glm::vec3(0));  // equal pixels stay black
  // The bar runs black (left) to red (right).
  EXPECT_EQ(fixed.at(0, 6), glm::vec3(0));
  EXPECT_EQ(fixed.at(3, 6), glm::vec3(1, 0, 0));
  EXPECT_EQ(compare(p("a.pfm") + " " + p("b.pfm") + " --scale zero --heatmap " + p("x.pfm")), 4);
  EXPECT_NE(m_err.find("--scale zero"), std::string::npos) << m_err;
}

TEST_F(RtCompareCli, VersionNamesTheCommit) {
  EXPECT_EQ(compare("--version"), 0);
  EXPECT_NE(m_out.find("rt-compare (rtbench 0.1.0, commit "), std::string::npos) << m_out;
}

}  // namespace
}  // namespace rtb
