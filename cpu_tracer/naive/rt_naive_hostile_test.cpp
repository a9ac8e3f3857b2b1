// rt-naive against hostile files and faults, second round (docs/robustness.md, the rows
// after the first table): special files as outputs, FIFOs as inputs, failed runs that must leave
// every output untouched, memory while parsing, the coordinate limit. Each test runs the CLI as a
// subprocess and checks its exit code, its one error line and what it left on disk.
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "test/engine_test_helpers.h"
#include "naive/naive_engine.h"
#include "rtb/error.h"
#include "rtb/image.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code = -1;      // exit status, or 128 + signal
  std::string err;    // stderr
  long maxRssKb = 0;  // peak resident memory of the command
};

// Runs `cmd` under bash with stderr captured; peak memory from wait4's rusage.
Outcome runCmd(const std::string& cmd, const fs::path& errFile) {
  Outcome r;
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(errFile.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 2);
    const int devnull = ::open("/dev/null", O_RDWR);
    ::dup2(devnull, 0);
    ::execl("/bin/bash", "bash", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  struct rusage ru {};
  ::wait4(pid, &status, 0, &ru);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.maxRssKb = ru.ru_maxrss;
  std::ifstream f(errFile);
  r.err.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return r;
}

class Hostile : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    m_dir =
        fs::temp_directory_path() / ("rtb_hostile2_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
  }
  void TearDown() override { fs::remove_all(m_dir); }
  std::string p(const std::string& name) const { return (m_dir / name).string(); }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(p(name), std::ios::binary) << text;
  }
  std::string read(const std::string& name) const {
    std::ifstream f(p(name), std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  // `timeout` bounds a hang (a FIFO opened for reading blocks forever): 124 is the timeout.
  Outcome naive(const std::string& args, int timeoutSeconds = 60) const {
    return runCmd("timeout " + std::to_string(timeoutSeconds) + " " + RTB_NAIVE_BIN + " --quiet " + args,
                  m_dir / ".stderr");
  }
  static int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }
  bool isCharDevice(const std::string& name) const {
    struct stat st {};
    return ::stat(p(name).c_str(), &st) == 0 && S_ISCHR(st.st_mode);
  }
  bool isFifo(const std::string& name) const {
    struct stat st {};
    return ::stat(p(name).c_str(), &st) == 0 && S_ISFIFO(st.st_mode);
  }
  // A character device node in the test folder (root can make one; the real /dev is never used, so
  // that a regression replaces only this node).
  bool makeDevice(const std::string& name, unsigned major, unsigned minor) const {
    return ::mknod(p(name).c_str(), S_IFCHR | 0666, ::makedev(major, minor)) == 0;
  }
  fs::path m_dir;
};

const char* kQuad = "1 4 0 1 2 3  0 0 0 1 0 0 1 1 0 0 1 0  0 0 1 0 0 1 0 0 1 0 0 1  0 0 1 0 1 1 0 1";
const char* kSmall = " --width 8 --height 6 --depth 1";

std::string scene(const std::string& mesh,
                  const std::string& camera = R"("eye": [0.5, 0.5, 3], "target": [0.5, 0.5, 0])",
                  const std::string& meshExtra = "", const std::string& material = "{}",
                  const std::string& extra = "") {
  return R"({"camera": {)" + camera + R"(}, "materials": {"m": )" + material + R"(}, "meshes": [{"file": ")" + mesh +
         R"(", "material": "m")" + meshExtra + "}]" + extra + "}";
}

// --crop: a bad window is one line and exit 2, before any output is touched; a good one writes the
// window's image and names the window in --stats.
TEST_F(Hostile, CropWindowsAreCheckedAndNamed) {
  write("keep.pfm", "old");
  for (const char* bad : {"0,9,0,6", "0,8,0,7", "3,3,0,6", "4,2,0,1", "1,2,3", "a,b,c,d", "0,1,0,1,"}) {
    const Outcome r = naive(std::string(kSmall) + " --crop " + bad + " --out " + p("keep.pfm"));
    EXPECT_EQ(r.code, 2) << bad << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("--crop"), std::string::npos) << r.err;
    EXPECT_EQ(read("keep.pfm"), "old") << bad;
  }
  const Outcome ok = naive(std::string(kSmall) + " --crop 2,7,1,4 --out " + p("c.pfm") + " --stats " + p("c.json"));
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_EQ(readImage(p("c.pfm")).width, 5u);
  EXPECT_EQ(readImage(p("c.pfm")).height, 3u);
  const std::string stats = read("c.json");
  EXPECT_NE(stats.find("\"image_width\": 5"), std::string::npos) << stats;
  EXPECT_NE(stats.find("\"full_width\": 8"), std::string::npos) << stats;
  EXPECT_NE(stats.find("\"primary\": 15"), std::string::npos) << stats;  // 5x3 pixels, 1 spp
}

// Item 1: /dev/null, /dev/full and a FIFO as outputs are written through, never replaced.
TEST_F(Hostile, SpecialFileOutputsAreWrittenNotReplaced) {
  if (!makeDevice("null", 1, 3) || !makeDevice("full", 1, 7)) GTEST_SKIP() << "mknod needs root";
  Outcome r = naive("--scene still-life" + std::string(kSmall) + " --stats " + p("null") + " --out " + p("null.pfm"));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(isCharDevice("null")) << "--stats replaced the device node with a regular file";
  EXPECT_TRUE(fs::is_regular_file(p("null.pfm")));

  r = naive("--scene still-life" + std::string(kSmall) + " --stats " + p("full") + " --out " + p("full.pfm"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_TRUE(isCharDevice("full")) << "--stats replaced the device node with a regular file";
  EXPECT_FALSE(fs::exists(p("full.pfm"))) << "the image was committed although --stats failed";

  // A FIFO with a reader receives the image; one without a reader is an error, not a hang.
  ASSERT_EQ(::mkfifo(p("f.ppm").c_str(), 0644), 0);
  r = runCmd("timeout 20 cat " + p("f.ppm") + " > " + p("got") + " & timeout 60 " + RTB_NAIVE_BIN +
                 " --quiet --scene still-life" + kSmall + " --out " + p("f.ppm") + "; s=$?; wait; exit $s",
             m_dir / ".stderr");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(isFifo("f.ppm")) << "--out replaced the FIFO with a regular file";
  EXPECT_EQ(read("got").substr(0, 9), "P6\n8 6\n25") << "the FIFO's reader did not get the image";
  r = naive("--scene still-life" + std::string(kSmall) + " --out " + p("f.ppm"), 20);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("no reader"), std::string::npos) << r.err;
  EXPECT_TRUE(isFifo("f.ppm"));
  for (const auto& e : fs::directory_iterator(m_dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "temporary left: " << e.path();
}

// Item 2: a scene, mesh or mesh-in-a-scene that is a FIFO is refused at once (it used to block in
// open() forever; `timeout` turns that into exit 124).
TEST_F(Hostile, FifoInputsAreRefusedWithoutWaiting) {
  for (const char* f : {"s.json", "m.geo", "m.obj", "in.geo"}) ASSERT_EQ(::mkfifo(p(f).c_str(), 0644), 0);
  write("uses-fifo.json", scene("in.geo"));
  for (const char* spec : {"s.json", "m.geo", "m.obj", "uses-fifo.json"}) {
    const Outcome r = naive("--scene " + p(spec) + kSmall + " --out " + p("o.pfm"), 10);
    EXPECT_EQ(r.code, 1) << spec << ": " << r.err;
    EXPECT_NE(r.err.find("a FIFO, not a regular file"), std::string::npos) << spec << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1) << spec << ": " << r.err;
    EXPECT_FALSE(fs::exists(p("o.pfm")));
  }
}

// Item 3 (and 7): the camera and transformed geometry are held to the coordinate limit, like vertices.
TEST_F(Hostile, FarCamerasAndStretchingTransformsAreRefused) {
  write("quad.geo", kQuad);
  write("far-camera.json", scene("quad.geo", R"("eye": [0.5, 0.5, 2e18], "target": [0.5, 0.5, 0])"));
  write("far-matrix.json", scene("quad.geo", R"("camera_to_world": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5e12,1])"));
  write("stretch.json", scene("quad.geo", R"("eye": [0.5, 0.5, 3], "target": [0.5, 0.5, 0])",
                              R"(, "transform": [1e20,0,0,0, 0,1e20,0,0, 0,0,1,0, 0,0,0,1])"));
  write("far-light.json", scene("quad.geo", R"("eye": [0.5, 0.5, 3], "target": [0.5, 0.5, 0])", "", "{}",
                                R"(, "lights": [{"type": "point", "position": [0, 0, 1e13]}])"));
  write("beyond.geo", "1 3 0 1 2  0 0 0 5e12 0 0 0 5e12 0  0 0 1 0 0 1 0 0 1  0 0 1 0 0 1");
  const struct {
    const char* file;
    const char* expect;
  } rows[] = {
      {"far-camera.json", "camera position is beyond +-1e12"},
      {"far-matrix.json", "camera position is beyond +-1e12"},
      {"stretch.json", "beyond +-1e12 once transformed to world space"},
      {"far-light.json", "position is beyond +-1e12"},
      {"beyond.geo", "is beyond +-1e12"},
  };
  for (const auto& row : rows) {
    const Outcome r = naive("--scene " + p(row.file) + kSmall + " --out " + p("o.pfm"));
    EXPECT_EQ(r.code, 1) << row.file << ": " << r.err;
    EXPECT_NE(r.err.find(row.expect), std::string::npos) << row.file << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1) << row.file << ": " << r.err;
    EXPECT_FALSE(fs::exists(p("o.pfm"))) << row.file;
  }
}

// Item 5: a run that fails (non-finite image, an output that cannot be written) changes no output;
// output paths are checked before rendering. Item 8: a legal 250-character name is written.
TEST_F(Hostile, FailedRunsLeaveEveryOutputUntouched) {
  write("quad.geo", kQuad);
  write("hot.json",
        scene("quad.geo", R"("eye": [0.5, 0.5, 3], "target": [0.5, 0.5, 0])", "", R"({"albedo": [3e38, 3e38, 3e38]})",
              R"(, "lights": [{"direction": [0, 0, -1], "intensity": 3e38}])"));
  write("keep.pfm", "old image");
  write("keep.json", "old stats");
  Outcome r = naive("--scene " + p("hot.json") + kSmall + " --out " + p("keep.pfm") + " --stats " + p("keep.json"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("non-finite"), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_EQ(read("keep.pfm"), "old image");
  EXPECT_EQ(read("keep.json"), "old stats");

  // --stats into a folder: refused before rendering, the image untouched.
  fs::create_directories(p("statsdir"));
  r = naive("--scene still-life" + std::string(kSmall) + " --out " + p("keep.pfm") + " --stats " + p("statsdir"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("--stats"), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_EQ(read("keep.pfm"), "old image");

  const std::string longName = std::string(246, 'n') + ".pfm";  // 250 bytes: legal on ext4 and tmpfs
  r = naive("--scene still-life" + std::string(kSmall) + " --out " + p(longName));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(p(longName)));
  r = naive("--scene still-life" + std::string(kSmall) + " --out " + p(std::string(300, 'n') + ".pfm"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("file name is 304 bytes"), std::string::npos) << r.err;
}

// Item 6: parsing stays within --max-memory: the estimate from the file size and the header's
// counts is refused before the memory is taken. Peak memory is measured (wait4), so a loader that
// allocated first and refused later fails here even though its message is right.
TEST_F(Hostile, ParsingMemoryIsBoundedByTheBudget) {
  // 250k triangles of .geo text, about 17 MB (over the 12 MiB allowed), and an OBJ of 1M faces in
  // 8 MB (under it, but its triangles are not).
  {
    std::ofstream f(p("big.geo"));
    const int n = 250000;
    f << n << "\n";
    for (int k = 0; k < n; ++k) f << "3 ";
    f << "\n";
    for (int k = 0; k < n; ++k) f << 3 * k << " " << 3 * k + 1 << " " << 3 * k + 2 << " ";
    f << "\n";
    for (int k = 0; k < 3 * n; ++k) f << k % 7 << " 0 " << k % 5 << " ";
    for (int k = 0; k < 3 * n; ++k) f << "0 0 1 ";
    for (int k = 0; k < 3 * n; ++k) f << "0 0 ";
  }
  {
    std::ofstream f(p("big.obj"));
    for (int k = 0; k < 3; ++k) f << "v " << k << " 0 " << (k == 2) << "\n";
    for (int k = 0; k < 1000000; ++k) f << "f 1 2 3\n";
  }
  const Outcome base = naive("--scene still-life --width 4 --height 3 --depth 0 --out " + p("o.pfm"));
  ASSERT_EQ(base.code, 0) << base.err;
  for (const char* mesh : {"big.geo", "big.obj"}) {
    const Outcome r = naive("--scene " + p(mesh) + kSmall + " --max-memory 12 --out " + p("x.pfm"));
    EXPECT_EQ(r.code, 1) << mesh << ": " << r.err;
    EXPECT_NE(r.err.find("allowed by --max-memory"), std::string::npos) << mesh << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1) << mesh << ": " << r.err;
    EXPECT_LT(r.maxRssKb, base.maxRssKb + 24 * 1024)
        << mesh << ": peak " << r.maxRssKb << " KiB, a tiny render took " << base.maxRssKb << " KiB";
  }
  // Trailing data after the mesh is refused, not ignored.
  write("trailing.geo", std::string(kQuad) + " 1 2 3 4");
  Outcome r = naive("--scene " + p("trailing.geo") + kSmall + " --out " + p("x.pfm"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("4 tokens after the mesh"), std::string::npos) << r.err;
  // A sparse 1 GiB .geo (all NUL bytes, no disk used) is refused after one read chunk.
  {
    std::ofstream(p("sparse.geo")) << "";
    fs::resize_file(p("sparse.geo"), std::uintmax_t(1) << 30);
  }
  r = naive("--scene " + p("sparse.geo") + kSmall + " --out " + p("x.pfm"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("NUL byte at offset 0"), std::string::npos) << r.err;
  EXPECT_LT(r.maxRssKb, base.maxRssKb + 24 * 1024) << "peak " << r.maxRssKb << " KiB";
  EXPECT_FALSE(fs::exists(p("x.pfm")));
}

// Item 8 through the CLI: what used to be accepted, wrapped or misreported.
TEST_F(Hostile, LenientInputsAreRefusedNamingTheProblem) {
  write("quad.geo", kQuad);
  write("nan.obj", "v nan 0 -1\nv 1 0 -1\nv 0 1 -1\nf 1 2 3\n");
  write("wrap.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4294967298\n");
  write("huge-index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n");
  write("minus5.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -5\n");
  write("nul.geo", std::string("1 3 0 1 2 0 0 0 1 0 0 0 1 0 0 0 1 0 0 1 0 0 1 0 0 1 0 0") + std::string(1, '\0') + "1");
  write("nul-path.json", scene("quad.geo\\u0000.geo"));
  write("dup.json",
        R"({"camera": {"eye": [0, 1, 5], "target": [0, 0, 0], "fov": 30, "fov": 40}, "materials": {"m": {}},)"
        R"( "meshes": [{"file": "quad.geo", "material": "m"}]})");
  fs::create_directories(p("folder.geo"));
  const struct {
    std::string args;
    const char* expect;
  } rows[] = {
      {"--scene " + p("nan.obj"), "vertex x must be finite"},
      {"--scene " + p("wrap.obj"), "vertex index 4294967298 out of range (3 vertices)"},
      {"--scene " + p("huge-index.obj"), "is not an integer that fits"},
      {"--scene " + p("minus5.obj"), "vertex index -5 out of range (3 vertices)"},
      {"--scene " + p("nul.geo"), "NUL byte at offset 55"},
      {"--scene " + p("nul-path.json"), "contains a NUL character"},
      {"--scene " + p("dup.json"), "duplicate key 'fov'"},
      {"--scene " + p("folder.geo"), "is a folder, not a regular file"},
      {"--scene " + p("quad.geo") + " --max-memory 1e-7", "allowed by --max-memory"},
  };
  for (const auto& row : rows) {
    const Outcome r = naive(row.args + kSmall + " --out " + p("o.pfm"));
    EXPECT_EQ(r.code, 1) << row.args << ": " << r.err;
    EXPECT_NE(r.err.find(row.expect), std::string::npos) << row.args << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1) << row.args << ": " << r.err;
    EXPECT_FALSE(fs::exists(p("o.pfm"))) << row.args;
  }
}

// Item 7: up to the limit the float engine draws what the double engine draws (the limit holds in
// float), and just beyond it the scene is refused (the old limit, 1e18, let float miss squares
// the double engine drew).
TEST(CoordinateLimit, FloatNaiveDrawsWhatDoubleDrawsAtTheLimit) {
  for (const float scale : {1e6f, 1e12f, 1.1e12f}) {
    SCOPED_TRACE(scale);
    const Scene s = squareAtScale(scale);  // the camera at the far side: every difference is ~scale
    if (scale > kMaxCoordinate) {
      // Beyond it the scene is refused (float misses this square from L = 4e12: 8 L^3 > 3.4e38).
      EXPECT_THROW(validateScene(s, "limit"), Error);
      continue;
    }
    validateScene(s, "limit");
    const FlatScene flat = flatten(s);
    RenderSettings st;
    st.width = 16, st.height = 12, st.maxDepth = 0;
    std::size_t lit[2] = {0, 0};
    for (int dbl = 0; dbl < 2; ++dbl) {
      EngineOptions o;
      o.doublePrecision = dbl == 1;
      lit[dbl] = squarePixels(renderWith(*makeNaiveEngine(o), flat, st).image);
    }
    EXPECT_GT(lit[1], 0u);
    EXPECT_EQ(lit[0], lit[1]) << "float drew " << lit[0] << " pixels, double " << lit[1];
  }
}

}  // namespace
}  // namespace rtb

namespace rtb {
namespace {

// Third round. --trace-pixel keeps one record per ray, and a tree through mirrors or glass grows
// with depth and spp (mirror-box at depth 64 and 20000 spp: 772 MB under --max-memory 100): the
// trace warns when the scene's bound exceeds what the budget holds, and stops with one error there.
TEST_F(Hostile, TracePixelIsBoundedByTheMemoryBudget) {
  const Outcome r = naive(
      "--scene mirror-box --width 8 --height 6 --depth 64 --spp 20000 --max-memory 100 "
      "--trace-pixel 4,3 > " +
      p("tree.jsonl"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("warning: --trace-pixel: the scene allows up to"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("error: --trace-pixel: the ray tree passed 163840 rays"), std::string::npos) << r.err;
#if !defined(__SANITIZE_ADDRESS__)
  // Under AddressSanitizer the child's RSS holds the shadow memory and the quarantine of freed blocks
  // (256 MiB by default), so peak memory says nothing of the budget there.
  EXPECT_LT(r.maxRssKb, 250 * 1024) << "peak memory";
#endif
  EXPECT_EQ(read("tree.jsonl"), "");  // nothing half-written
  // One sample of it fits, with no warning.
  const Outcome one = naive(
      "--scene mirror-box --width 8 --height 6 --depth 64 --spp 20000 --max-memory 100 "
      "--trace-pixel 4,3,7 > " +
      p("one.jsonl"));
  EXPECT_EQ(one.code, 0) << one.err;
  EXPECT_EQ(one.err, "");
  EXPECT_GT(lines(read("one.jsonl")), 64);
}

// A malformed flag value is a command-line error (2), like CLI11's own: "1,2," was accepted as 1,2.
TEST_F(Hostile, MalformedTracePixelValuesAreCommandLineErrors) {
  for (const char* v : {"1,2,", "1,2,3,", "1;2", "x"}) {
    const Outcome r = naive("--scene mirror-box --width 8 --height 6 --trace-pixel '" + std::string(v) + "'");
    EXPECT_EQ(r.code, 2) << v << ": " << r.err;
    EXPECT_NE(r.err.find("expected X,Y or X,Y,SAMPLE"), std::string::npos) << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
  }
  const Outcome both = naive("--scene mirror-box --trace-pixel 1,2 --out " + p("x.pfm"));
  EXPECT_EQ(both.code, 2) << both.err;
}

}  // namespace
}  // namespace rtb
