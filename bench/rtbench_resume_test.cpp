#include "rtbench_resume.h"

#include <gtest/gtest.h>

namespace rtb::bench {
namespace {

SweepPoint point(std::uint32_t depth) {
  SweepPoint p;
  p.scene = "cornell", p.engine = "naive", p.width = 16, p.height = 12, p.maxDepth = depth, p.machine = "m1";
  return p;
}

Row rowOf(const SweepPoint& p, const std::string& status = "ok", const std::string& code = "v1",
          const std::string& sceneHash = "s1") {
  return {{"key", p.key()}, {"status", status}, {"code_version", code}, {"machine", p.machine}, {"scene_hash", sceneHash}};
}

const std::map<std::string, std::string> kHashes = {{"cornell", "s1"}};

TEST(RtbenchResume, RowsOfThisBuildMachineAndSceneAreKept) {
  const std::vector<SweepPoint> points = {point(0), point(1)};
  ResultTable t;
  for (const SweepPoint& p : points) t.upsert(rowOf(p));
  const StaleRows stale = findStaleRows(t, points, kHashes, "v1", "m1");
  EXPECT_TRUE(stale.keys.empty());
  EXPECT_EQ(stale.summary(), "");
}

TEST(RtbenchResume, OtherCodeMachineOrSceneContentMakeARowStaleAndSayHow) {
  const std::vector<SweepPoint> points = {point(0), point(1), point(2)};
  ResultTable t;
  t.upsert(rowOf(points[0], "ok", "v0"));
  t.upsert(rowOf(points[1], "ok", "v1", "s0"));
  t.upsert(rowOf(points[2]));
  const StaleRows stale = findStaleRows(t, points, kHashes, "v1", "m1");
  EXPECT_EQ(stale.keys, (std::vector<std::string>{points[0].key(), points[1].key()}));
  ASSERT_EQ(stale.what.size(), 2u);
  EXPECT_EQ(stale.what[0], "code version v0 (this build: v1)");
  EXPECT_EQ(stale.what[1], "scene content of cornell s0 (now: s1)");
  // A scene that did not load (no hash) is not compared.
  EXPECT_EQ(findStaleRows(t, points, {{"cornell", ""}}, "v1", "m1").keys.size(), 1u);
  EXPECT_EQ(findStaleRows(t, points, kHashes, "v1", "m2").keys.size(), 3u);
}

TEST(RtbenchResume, OtherReferenceSettingsOfAPointOfThisSweepAreStale) {
  SweepPoint withRef = point(0);
  withRef.reference = RenderSettings{};
  withRef.reference->spp = 64;
  ResultTable t;
  t.upsert(rowOf(point(0)));  // the same settings, recorded without a reference
  const StaleRows stale = findStaleRows(t, {withRef}, kHashes, "v1", "m1");
  ASSERT_EQ(stale.keys.size(), 1u);
  EXPECT_EQ(stale.what.at(0).rfind("reference settings none (this run: ", 0), 0u) << stale.what.at(0);
}

TEST(RtbenchResume, TheSummaryNamesThreeWaysAndCountsTheRest) {
  StaleRows s;
  s.what = {"a", "b", "c", "d", "e"};
  EXPECT_EQ(s.summary(), "a; b; c; and 2 more");
}

TEST(RtbenchResume, PointsWithoutAnOkRowAreToRun) {
  const std::vector<SweepPoint> points = {point(0), point(1), point(2)};
  ResultTable t;
  t.upsert(rowOf(points[0]));
  t.upsert(rowOf(points[1], "error"));
  EXPECT_EQ(pointsToRun(t, points), (std::vector<std::size_t>{1, 2}));
}

TEST(RtbenchResume, ListedStatusTellsTodoStaleAndTheRowsOwn) {
  const Row ok = rowOf(point(0)), skipped = rowOf(point(0), "skipped"), old = rowOf(point(0), "ok", "v0");
  EXPECT_EQ(listedStatus(nullptr, "v1"), "todo");
  EXPECT_EQ(listedStatus(&ok, "v1"), "ok");
  EXPECT_EQ(listedStatus(&skipped, "v1"), "skipped");
  EXPECT_EQ(listedStatus(&old, "v1"), "stale");
}

}  // namespace
}  // namespace rtb::bench
