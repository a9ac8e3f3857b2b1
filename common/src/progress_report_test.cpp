// The CLIs' live progress (rtb/progress_report.h) on a made-up clock: what it prints and how often.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "rtb/progress_report.h"

namespace rtb {
namespace {

struct Capture {
  std::vector<std::string> writes;
  ProgressReport report(bool terminal, std::uint32_t spp) {
    return ProgressReport("rt-test", spp, terminal, [this](const std::string& s) { writes.push_back(s); });
  }
};

TEST(ProgressReport, LineHasSamplesRateAndTimeLeft) {
  Capture c;
  const ProgressReport r = c.report(true, 100);
  const std::string line = r.line(RenderProgress{0.25, 25, 5'000'000, 2.0}, 2.0);
  EXPECT_EQ(line, "rt-test: 25/100 spp (25.0%), 2.50 Mrays/s, 2.0 s elapsed, about 6 s left");
  // No rays counted (rt-vulkan --no-count-rays): no rate rather than 0 Mrays/s.
  EXPECT_EQ(r.line(RenderProgress{1.0, 100, 0, 8.0}, 8.0), "rt-test: 100/100 spp (100.0%), 8.0 s elapsed, done");
}

TEST(ProgressReport, TerminalRewritesOneLineAtMostFourTimesASecond) {
  Capture c;
  ProgressReport r = c.report(true, 1000);
  EXPECT_TRUE(r.update({0.001, 1, 100, 0.01}, 0.01));   // the first report at once
  EXPECT_FALSE(r.update({0.002, 2, 200, 0.02}, 0.02));  // too soon
  EXPECT_FALSE(r.update({0.1, 100, 2000, 0.2}, 0.2));
  EXPECT_TRUE(r.update({0.3, 300, 6000, 0.3}, 0.3));
  EXPECT_TRUE(r.update({1.0, 1000, 20000, 0.31}, 0.31));  // the end always
  r.finish();
  ASSERT_EQ(c.writes.size(), 4u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(c.writes[i].front(), '\r') << c.writes[i];
    EXPECT_EQ(c.writes[i].find('\n'), std::string::npos) << c.writes[i];
  }
  EXPECT_NE(c.writes[1].find("300/1000 spp"), std::string::npos) << c.writes[1];
  EXPECT_NE(c.writes[2].find("1000/1000 spp (100.0%)"), std::string::npos) << c.writes[2];
  EXPECT_EQ(c.writes[3], "\n");
}

TEST(ProgressReport, ShorterLinesAreBlankedToTheEnd) {
  Capture c;
  ProgressReport r = c.report(true, 10);
  r.update({0.5, 5, 1'000'000'000, 0.5}, 300.0);  // "about 5.0 min left": long
  r.update({1.0, 10, 2'000'000'000, 1.0}, 600.0);
  ASSERT_EQ(c.writes.size(), 2u);
  EXPECT_GE(c.writes[1].size(), c.writes[0].size());
}

TEST(ProgressReport, LogGetsWholeLinesFiveSecondsApartAndNothingForShortRenders) {
  Capture quick;
  ProgressReport q = quick.report(false, 10);
  EXPECT_FALSE(q.update({0.5, 5, 100, 1.0}, 1.0));
  EXPECT_FALSE(q.update({1.0, 10, 200, 2.0}, 2.0));
  q.finish();
  EXPECT_TRUE(quick.writes.empty());

  Capture c;
  ProgressReport r = c.report(false, 100);
  EXPECT_FALSE(r.update({0.1, 10, 100, 1.0}, 1.0));
  EXPECT_TRUE(r.update({0.5, 50, 500, 5.5}, 5.5));
  EXPECT_FALSE(r.update({0.6, 60, 600, 7.0}, 7.0));
  EXPECT_TRUE(r.update({1.0, 100, 1000, 9.0}, 9.0));  // the end, having started
  r.finish();
  ASSERT_EQ(c.writes.size(), 2u);
  EXPECT_EQ(c.writes[0], "rt-test: 50/100 spp (50.0%), 0.09 krays/s, 5.5 s elapsed, about 6 s left\n");
  EXPECT_EQ(c.writes[1].back(), '\n');
  EXPECT_EQ(c.writes[1].find('\r'), std::string::npos);
}

}  // namespace
}  // namespace rtb
