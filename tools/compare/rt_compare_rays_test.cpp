// rt-compare --rays and the trace commands rt-compare prints, end to end: rt-naive --trace-pixel
// writes the trees, rt-compare names the first difference (exit 2, idiff's FAILURE), and bad input is
// one line (exit 4).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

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
  // A malformed value, or flags that exclude each other, is a command-line error (2); a pixel outside
  // this scene's image, or an unusable output, an error of the run (1).
  for (const std::string& flags :
       {std::string(" --trace-pixel 32,0"), std::string(" --trace-pixel 0,24"), std::string(" --trace-pixel 1,1,1"),
        std::string(" --trace-pixel 1"), " --trace-pixel 1,1 --out " + p("x.pfm"), " --cost-image " + p("c.png"),
        " --cost-image " + p("no/such/c.pfm")}) {
    const Outcome r = run(std::string(RTB_NAIVE_BIN) + kRender + flags);
    const bool usage = flags == " --trace-pixel 1" || flags.find("--out") != std::string::npos;
    EXPECT_EQ(r.code, usage ? 2 : 1) << flags << ": " << r.err;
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

// Two empty traces (both --trace-pixel commands failed) are not "the same ray tree: 0 rays": every
// sample traces its primary ray, so an empty file is an error.
TEST_F(RtCompareRays, EmptyTracesAreAnErrorNotTheSameTree) {
  write("a.jsonl", "");
  write("b.jsonl", "");
  const Outcome r = run(std::string(RT_COMPARE_EXE) + " --rays " + p("a.jsonl") + " " + p("b.jsonl"));
  EXPECT_EQ(r.code, 4) << r.out << r.err;
  EXPECT_NE(r.err.find(p("a.jsonl") + ": no rays (an empty trace"), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_EQ(r.out.find("same"), std::string::npos) << r.out;
  // A NaN tolerance would make every float differ: refused like a negative one.
  const Outcome nan =
      run(std::string(RT_COMPARE_EXE) + " --rays " + p("a.jsonl") + " " + p("b.jsonl") + " --tolerance nan");
  EXPECT_EQ(nan.code, 4) << nan.err;
  EXPECT_NE(nan.err.find("--tolerance"), std::string::npos) << nan.err;
}

// The trace commands repeat the render's --min-weight (its --stats records it: without it the trace
// followed 30 rays where the render traced 13) and quote paths the shell would split.
TEST_F(RtCompareRays, TraceCommandsRepeatTheMinWeightAndQuotePaths) {
  const std::string render = " -q --scene pen-glass --width 32 --height 24 --spp 1 --depth 6";
  ASSERT_EQ(
      run(std::string(RTB_NAIVE_BIN) + render + " --min-weight 0.25 --out " + p("a.pfm") + " --stats " + p("a.json"))
          .code,
      0);
  ASSERT_EQ(run(std::string(RTB_NAIVE_BIN) + render + " --out " + p("b.pfm") + " --stats " + p("b.json")).code, 0);
  const Outcome r = run(std::string(RT_COMPARE_EXE) + " " + p("a.pfm") + " " + p("b.pfm") + " --stats " + p("a.json") +
                        " " + p("b.json"));
  ASSERT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.out.find("--offset bias --min-weight 0.25 --trace-pixel "), std::string::npos) << r.out;
  const std::size_t bEnd = r.out.find(" > b.jsonl"), bStart = r.out.rfind('\n', bEnd);
  EXPECT_EQ(r.out.substr(bStart, bEnd - bStart).find("--min-weight"), std::string::npos) << r.out;
  // The command, run as printed, traces what the pruned render traced: fewer rays than without it.
  const std::size_t at = r.out.find("rt-naive ");
  std::string cmd = r.out.substr(at, r.out.find(" > a.jsonl", at) - at);
  ASSERT_EQ(run(std::string(RTB_NAIVE_BIN) + cmd.substr(8) + " -q").code, 0) << cmd;
  const int pruned = lines(read(".out"));
  const std::string plain = cmd.replace(cmd.find(" --min-weight 0.25"), 18, "");
  ASSERT_EQ(run(std::string(RTB_NAIVE_BIN) + plain.substr(8) + " -q").code, 0) << plain;
  EXPECT_LT(pruned, lines(read(".out"))) << cmd;
  nlohmann::json stats = nlohmann::json::parse(read("a.json"));
  EXPECT_EQ(stats["settings"]["min_weight"], 0.25);
}

// An image compared with itself passes, Inf and NaN included (they compared as FAILURE).
TEST_F(RtCompareRays, IdenticalImagesHoldingInfAndNanPass) {
  const float v[6] = {1.0f,          std::numeric_limits<float>::infinity(),
                      std::nanf(""), -std::numeric_limits<float>::infinity(),
                      0.5f,          0.25f};
  std::string pfm = "PF\n2 1\n-1.0\n";
  pfm.append(reinterpret_cast<const char*>(v), sizeof v);
  write("x.pfm", pfm);
  write("y.pfm", pfm);
  const Outcome same = run(std::string(RT_COMPARE_EXE) + " " + p("x.pfm") + " " + p("y.pfm") + " --no-flip");
  EXPECT_EQ(same.code, 0) << same.out << same.err;
  EXPECT_NE(same.out.find("PASS"), std::string::npos) << same.out;
  // Where they differ (an Inf against a finite value) it is still a failure.
  float w[6];
  std::copy(v, v + 6, w);
  w[1] = 2.0f;
  std::string other = "PF\n2 1\n-1.0\n";
  other.append(reinterpret_cast<const char*>(w), sizeof w);
  write("z.pfm", other);
  EXPECT_EQ(run(std::string(RT_COMPARE_EXE) + " " + p("x.pfm") + " " + p("z.pfm") + " --no-flip").code, 2);
}

}  // namespace
