// The target search on a synthetic error surface with the structure of a render's error: a bias
// that falls with depth and stops (flat from depth 7), noise falling as 1/sqrt(spp), time linear in
// spp and 1.5x a depth level. The exact answers were found by scanning the whole grid.
#include "rtbench_target.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

namespace rtb::bench {
namespace {

double surfaceError(TargetSetting s) {
  const double bias = 0.004 + 0.3 * std::pow(0.55, std::min<std::uint32_t>(s.depth, 7));
  return std::sqrt(bias * bias + 0.0025 / s.spp);
}
double surfaceSeconds(TargetSetting s) { return (0.01 + 0.02 * s.spp) * std::pow(1.5, s.depth); }

struct Surface {
  std::set<TargetSetting> asked;
  std::size_t repeats = 0;
  TargetMeasurer measurer() {
    return [this](const std::vector<TargetSetting>& batch) {
      std::vector<TargetSample> out;
      for (const TargetSetting& s : batch) {
        repeats += !asked.insert(s).second;
        out.push_back({true, surfaceError(s), surfaceSeconds(s)});
      }
      return out;
    };
  }
};

// The grid's own answer, to show the hard-coded ones are the surface's.
std::optional<TargetSetting> gridAnswer(const TargetSpace& space, double target) {
  std::optional<TargetSetting> best;
  for (std::uint32_t d = 0; d <= space.maxDepth; ++d)
    for (std::uint32_t s = 1; s <= space.maxSpp; ++s)
      if (surfaceError({d, s}) <= target && (!best || surfaceSeconds({d, s}) < surfaceSeconds(*best)))
        best = TargetSetting{d, s};
  return best;
}

TEST(TargetSearch, FindsTheGridsCheapestSettingAtAFractionOfItsRenders) {
  const TargetSpace space{16, 64};
  const struct {
    double target;
    TargetSetting answer;
  } cases[] = {{0.02, {6, 11}}, {0.03, {5, 5}}, {0.015, {7, 17}}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.target);
    ASSERT_EQ(gridAnswer(space, c.target), std::optional<TargetSetting>(c.answer));
    Surface surface;
    const TargetResult r = searchTarget(space, c.target, surface.measurer());
    ASSERT_TRUE(r.answer);
    EXPECT_EQ(*r.answer, c.answer);
    EXPECT_DOUBLE_EQ(r.answerSample.error, surfaceError(c.answer));
    EXPECT_TRUE(r.certified) << r.note;
    EXPECT_EQ(surface.repeats, 0u);  // no setting measured twice
    EXPECT_LT(r.measured.size(), 17u * 64u / 20u);
    // The certificate next to the answer: one spp less fails, one depth less fails.
    ASSERT_TRUE(r.failingSpp);
    ASSERT_TRUE(r.failingDepth);
    EXPECT_GT(surfaceError(*r.failingSpp), c.target);
    EXPECT_GE(r.failingSpp->spp, c.answer.spp - 1);
    EXPECT_GT(surfaceError(*r.failingDepth), c.target);
    EXPECT_GE(r.failingDepth->spp, c.answer.spp);
  }
}

TEST(TargetSearch, FitFindsWhereTheBiasStopsFalling) {
  Surface surface;
  const TargetResult r = searchTarget({16, 64}, 0.02, surface.measurer());
  ASSERT_TRUE(r.flatFrom);
  // Depths 7, 8 and 9 have the same error at spp 4: flat from the last of them.
  EXPECT_EQ(*r.flatFrom, 9u);
  for (const auto& [s, m] : r.measured) EXPECT_LE(s.depth, 9u);  // nothing deeper is rendered
}

TEST(TargetSearch, FitStopsWhereDeeperLevelsCannotWinThoughTheBiasStillFalls) {
  // The bias falls at every level, so the fit never sees it flat; the noise alone needs spp 3 at
  // 0.03, and from depth 8 on that costs more than 1.5x the cheapest predicted pass (depth 5, spp 4).
  auto error = [](TargetSetting s) {
    const double bias = 0.3 * std::pow(0.55, s.depth);
    return std::sqrt(bias * bias + 0.0025 / s.spp);
  };
  std::optional<TargetSetting> grid;
  for (std::uint32_t d = 0; d <= 16; ++d)
    for (std::uint32_t s = 1; s <= 64; ++s)
      if (error({d, s}) <= 0.03 && (!grid || surfaceSeconds({d, s}) < surfaceSeconds(*grid)))
        grid = TargetSetting{d, s};
  ASSERT_EQ(grid, std::optional<TargetSetting>(TargetSetting{5, 4}));
  const TargetResult r = searchTarget({16, 64}, 0.03, [&](const std::vector<TargetSetting>& batch) {
    std::vector<TargetSample> out;
    for (const TargetSetting& s : batch) out.push_back({true, error(s), surfaceSeconds(s)});
    return out;
  });
  EXPECT_EQ(r.answer, grid);
  EXPECT_FALSE(r.flatFrom);
  EXPECT_TRUE(r.certified) << r.note;
  std::uint32_t deepest = 0;
  for (const auto& [s, m] : r.measured) deepest = std::max(deepest, s.depth);
  EXPECT_EQ(deepest, 7u);  // the fit's last batch (depths 6 and 7); nothing deeper is rendered
}

TEST(TargetSearch, AnUnreachableTargetHasNoAnswer) {
  Surface surface;
  const TargetResult r = searchTarget({16, 64}, 0.01, surface.measurer());
  EXPECT_FALSE(r.answer);
  EXPECT_FALSE(r.failingSpp);
  EXPECT_LT(r.measured.size(), 40u);
}

TEST(TargetSearch, SkippedSettingsNeitherPassNorFail) {
  // Every setting of spp above 5 is skipped (over a budget): the answer is the cheapest of the rest.
  const TargetSpace space{16, 64};
  std::optional<TargetSetting> expected;
  for (std::uint32_t d = 0; d <= 16; ++d)
    for (std::uint32_t s = 1; s <= 5; ++s)
      if (surfaceError({d, s}) <= 0.025 && (!expected || surfaceSeconds({d, s}) < surfaceSeconds(*expected)))
        expected = TargetSetting{d, s};
  ASSERT_EQ(expected, std::optional<TargetSetting>(TargetSetting{7, 5}));
  const TargetResult r = searchTarget(space, 0.025, [](const std::vector<TargetSetting>& batch) {
    std::vector<TargetSample> out;
    for (const TargetSetting& s : batch)
      out.push_back(s.spp > 5 ? TargetSample{} : TargetSample{true, surfaceError(s), surfaceSeconds(s)});
    return out;
  });
  ASSERT_TRUE(r.answer);
  EXPECT_EQ(*r.answer, *expected);
}

TEST(TargetSearch, SettingsPredictedOverTheBudgetAreNotMeasured) {
  // A budget just over the answer of 0.02 (depth 6, spp 11), under what the search measures without
  // one: the time model (exact on this surface once a depth has two renders) keeps every measured
  // render within it, and the answer stays.
  TargetSpace space{16, 64};
  space.maxSeconds = 1.1 * surfaceSeconds({6, 11});
  {
    Surface unlimited;
    searchTarget({16, 64}, 0.02, unlimited.measurer());
    double dearest = 0;
    for (const TargetSetting& s : unlimited.asked) dearest = std::max(dearest, surfaceSeconds(s));
    ASSERT_GT(dearest, space.maxSeconds);
  }
  std::optional<TargetSetting> expected;
  for (std::uint32_t d = 0; d <= 16; ++d)
    for (std::uint32_t s = 1; s <= 64; ++s)
      if (surfaceSeconds({d, s}) <= space.maxSeconds && surfaceError({d, s}) <= 0.02 &&
          (!expected || surfaceSeconds({d, s}) < surfaceSeconds(*expected)))
        expected = TargetSetting{d, s};
  ASSERT_EQ(expected, std::optional<TargetSetting>(TargetSetting{6, 11}));
  Surface surface;
  const TargetResult r = searchTarget(space, 0.02, surface.measurer());
  ASSERT_TRUE(r.answer);
  EXPECT_EQ(*r.answer, *expected);
  EXPECT_GT(r.overBudget, 0);
  for (const TargetSetting& s : surface.asked)
    EXPECT_LE(surfaceSeconds(s), space.maxSeconds * 1.001);  // the fit rounds
}

TEST(TargetSearch, NoisyErrorsStillGiveAMeasuredPassAndStop) {
  // Each setting's error off by up to +-4% (a fixed pseudo-random draw per setting): monotonicity
  // breaks locally, as it does between real renders of neighbouring spp.
  auto noisy = [](TargetSetting s) {
    std::uint32_t h = (s.depth * 73856093u) ^ (s.spp * 19349663u);
    h = (h ^ (h >> 13)) * 0x5bd1e995u;
    return surfaceError(s) * (1 + 0.04 * (double(h % 2001) / 1000 - 1));
  };
  std::set<TargetSetting> asked;
  std::size_t repeats = 0;
  const TargetResult r = searchTarget({16, 64}, 0.02, [&](const std::vector<TargetSetting>& batch) {
    std::vector<TargetSample> out;
    for (const TargetSetting& s : batch) {
      repeats += !asked.insert(s).second;
      out.push_back({true, noisy(s), surfaceSeconds(s)});
    }
    return out;
  });
  ASSERT_TRUE(r.answer);
  EXPECT_LE(noisy(*r.answer), 0.02);
  EXPECT_EQ(repeats, 0u);
  EXPECT_TRUE(r.certified) << r.note;
  EXPECT_LT(r.measured.size(), 17u * 64u / 10u);
  // The noisy grid's own cheapest passing setting, found by scanning it.
  std::optional<TargetSetting> grid;
  for (std::uint32_t d = 0; d <= 16; ++d)
    for (std::uint32_t s = 1; s <= 64; ++s)
      if (noisy({d, s}) <= 0.02 && (!grid || surfaceSeconds({d, s}) < surfaceSeconds(*grid)))
        grid = TargetSetting{d, s};
  EXPECT_EQ(r.answer, grid);
}

}  // namespace
}  // namespace rtb::bench
