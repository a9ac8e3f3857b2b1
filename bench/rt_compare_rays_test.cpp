// rt-compare --rays and the trace commands rt-compare prints, end to end: rt-naive --trace-pixel
// writes the trees, rt-compare names the first difference (exit 2, idiff's FAILURE), and bad input is
// one line (exit 4).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code = -1;
  std::string out, err;
};

class RtCompareRays : public testing::Test {
 protected:
  void SetUp() override {
    m_dir = fs::temp_directory_path() /
            ("rtb_rays_" + std::string(testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
             std::to_string(::getpid()));
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
  }
  void TearDown() override { fs::remove_all(m_dir); }
  std::string p(const std::string& name) const { return (m_dir / name).string(); }
  std::string read(const std::string& name) const {
    std::ifstream f(p(name), std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
  }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(p(name), std::ios::binary) << text;
  }
  Outcome run(const std::string& cmd) const {
    const int status = std::system(("bash -c '" + cmd + " >" + p(".out") + " 2>" + p(".err") + "'").c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read(".out"), read(".err")};
  }
  static int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }
  fs::path m_dir;
};

const std::string kRender = " -q --scene pen-glass --width 32 --height 24 --spp 1 --depth 4";

TEST_F(RtCompareRays, SameTreesExitZeroAndTheFirstDifferenceIsAFailure) {
  ASSERT_EQ(run(std::string(RTB_NAIVE_BIN) + kRender + " --trace-pixel 16,12").code, 0);
  write("a.jsonl", read(".out"));
  ASSERT_EQ(run(std::string(RTB_NAIVE_BIN) + kRender + " --trace-pixel 16,12,0").code, 0);
  write("b.jsonl", read(".out"));
  ASSERT_GT(lines(read("a.jsonl")), 2);
  Outcome r = run(std::string(RT_COMPARE_EXE) + " --rays " + p("a.jsonl") + " " + p("b.jsonl"));
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("same ray tree: " + std::to_string(lines(read("a.jsonl"))) + " rays"), std::string::npos)
      << r.out;

  // The second ray's t moved by 1%: named, with its size; forgiven by a tolerance of 2%.
  std::string b = read("b.jsonl");
  const std::size_t second = b.find('\n') + 1, t = b.find("\"t\":", second) + 4, end = b.find(',', t);
  const double tOld = std::stod(b.substr(t, end - t));
  b.replace(t, end - t, std::to_string(tOld * 1.01));
  write("b.jsonl", b);
  r = run(std::string(RT_COMPARE_EXE) + " --rays " + p("a.jsonl") + " " + p("b.jsonl"));
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.out.find("first difference at ray 1 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(": t "), std::string::npos) << r.out;
  r = run(std::string(RT_COMPARE_EXE) + " --rays " + p("a.jsonl") + " " + p("b.jsonl") + " --tolerance 0.02");
  EXPECT_EQ(r.code, 0) << r.out << r.err;
}

TEST_F(RtCompareRays, BadInputIsOneErrorLine) {
  ASSERT_EQ(run(std::string(RTB_NAIVE_BIN) + kRender + " --trace-pixel 0,0").code, 0);
  write("a.jsonl", read(".out"));
  write("bad.jsonl", read(".out") + "{\"sample\": 0, \"ray\": oops}\n");
  for (const std::string& args : {p("a.jsonl") + " " + p("bad.jsonl"), p("a.jsonl") + " " + p("missing.jsonl"),
                                  p("a.jsonl") + " " + p("a.jsonl") + " --heatmap " + p("h.png")}) {
    const Outcome r = run(std::string(RT_COMPARE_EXE) + " --rays " + args);
    EXPECT_EQ(r.code, 4) << args << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
  }
  EXPECT_NE(
      run(std::string(RT_COMPARE_EXE) + " --rays " + p("a.jsonl") + " " + p("bad.jsonl")).err.find("bad.jsonl:2: "),
      std::string::npos);
}

TEST_F(RtCompareRays, BadTracePixelAndCostImageFlagsAreOneErrorLine) {
  for (const std::string& flags :
       {std::string(" --trace-pixel 32,0"), std::string(" --trace-pixel 0,24"), std::string(" --trace-pixel 1,1,1"),
        std::string(" --trace-pixel 1"), " --trace-pixel 1,1 --out " + p("x.pfm"), " --cost-image " + p("c.png"),
        " --cost-image " + p("no/such/c.pfm")}) {
    const Outcome r = run(std::string(RTB_NAIVE_BIN) + kRender + flags);
    EXPECT_EQ(r.code, 1) << flags << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1) << flags << ": " << r.err;
    EXPECT_EQ(r.out, "") << flags;
  }
  EXPECT_FALSE(fs::exists(p("x.pfm")));
}

// rt-compare of two images prints the worst pixel and, given the renders' --stats, the exact
// commands that trace it (pbrt's "restart at the failing pixel").
TEST_F(RtCompareRays, ImagesGiveTheWorstPixelAndTheCommandsThatTraceIt) {
  ASSERT_EQ(run(std::string(RTB_NAIVE_BIN) + kRender + " --out " + p("a.pfm") + " --stats " + p("a.json")).code, 0);
  ASSERT_EQ(run(std::string(RTB_NAIVE_BIN) + " -q --scene pen-glass --width 32 --height 24 --spp 1 --depth 1 --out " +
                p("b.pfm") + " --stats " + p("b.json"))
                .code,
            0);
  const Outcome r = run(std::string(RT_COMPARE_EXE) + " " + p("a.pfm") + " " + p("b.pfm") + " --stats " + p("a.json") +
                        " " + p("b.json"));
  ASSERT_EQ(r.code, 2) << r.err;  // the images differ: idiff's FAILURE
  const std::size_t at = r.out.find("worst pixel (");
  ASSERT_NE(at, std::string::npos) << r.out;
  const std::string xy = r.out.substr(at + 13, r.out.find(')', at) - at - 13);  // "X, Y"
  const std::string pixel = xy.substr(0, xy.find(',')) + "," + xy.substr(xy.find(' ') + 1);
  EXPECT_NE(r.out.find("rt-naive --scene pen-glass --width 32 --height 24 --spp 1 --depth 4 --bias 0.001 --seed 0 "
                       "--offset bias --trace-pixel " +
                       pixel + " > a.jsonl"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("--depth 1 --bias 0.001 --seed 0 --offset bias --trace-pixel " + pixel + " > b.jsonl"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("rt-compare --rays a.jsonl b.jsonl"), std::string::npos);
}

}  // namespace
