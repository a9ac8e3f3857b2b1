// `rtbench target`: the cheapest (depth, spp) per engine whose error against the reference is at
// most a target, found by a model-guided search rather than a grid. The search (searchTarget) only
// sees a measurer, so a test drives it with a synthetic error surface; runTargetCommand measures by
// running ordinary sweeps into one results folder, so every render it takes is a row like a sweep's.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace rtb::bench {

struct TargetSetting {
  std::uint32_t depth = 0, spp = 1;
  auto operator<=>(const TargetSetting&) const = default;
};

// One measured setting: its error (lower is better; PSNR is turned into 10^(-psnr/20) by the
// caller) and the seconds of one render. ok false: skipped or failed (neither passes nor fails).
struct TargetSample {
  bool ok = false;
  double error = 0, seconds = 0;
};

// The search space: depth 0..maxDepth x spp 1..maxSpp.
// maxSeconds > 0: a setting the time model predicts to take longer a render is not measured (it
// is recorded as skipped), so the sweeps that measure need no pilot renders of their own.
struct TargetSpace {
  std::uint32_t maxDepth = 16, maxSpp = 64;
  double maxSeconds = 0;
};

// Measures a batch of settings (one sweep each call), returning one sample per setting, in order.
using TargetMeasurer = std::function<std::vector<TargetSample>(const std::vector<TargetSetting>&)>;

// The error model fitted per depth: error^2 = bias^2 + noise/spp (noise falls as 1/sqrt(spp)) and
// seconds = fixed + perSpp*spp (time linear in spp). Depths beyond the deepest fitted one keep its
// bias and noise (the bias has stopped falling there) and their time grows by `depthGrowth` a level.
class TargetModel {
 public:
  void fit(const std::map<TargetSetting, TargetSample>& measured);
  double error(TargetSetting s) const;
  double seconds(TargetSetting s) const;
  double noise(std::uint32_t depth) const;  // the fitted noise (error^2 at spp 1 less the bias^2)
  bool empty() const { return m_depths.empty(); }

 private:
  struct Depth {
    double bias2 = 0, noise = 0, fixed = 0, perSpp = 0;
  };
  const Depth& at(std::uint32_t depth, double& growth) const;
  std::map<std::uint32_t, Depth> m_depths;
  double m_depthGrowth = 1.5;
};

struct TargetResult {
  // The cheapest measured passing setting, by its depth's fitted time (the model's, from every
  // render at that depth), which one noisy render's timing does not reorder.
  std::optional<TargetSetting> answer;
  TargetSample answerSample;
  // Every setting measured, in the order measured, and its sample.
  std::vector<std::pair<TargetSetting, TargetSample>> measured;
  // The measured failures next to the answer: (depth, spp-1) and (depth-1, spp) or the settings
  // that dominate them (same or more depth and spp); absent where the space ends (spp 1, depth 0).
  std::optional<TargetSetting> failingSpp, failingDepth;
  // Depth from which the fit found the bias flat (deeper depths are taken to have its error).
  std::optional<std::uint32_t> flatFrom;
  int batches = 0;
  int overBudget = 0;      // settings not measured: predicted over TargetSpace::maxSeconds
  bool certified = false;  // every setting predicted cheaper than the answer is excluded by a failure
  std::string note;        // why the search stopped without an answer or certificate
};

// The search: (1) fit: spp 4 and 16 at depths 0, 1, 2, ... until the error at spp 16 stops falling
// (two levels within 1%), the next level's spp-4 render is predicted to cost more than a passing
// one measured, or the next level, even without bias, is predicted to cost 1.5x the cheapest
// predicted pass; (2) refine: every unmeasured setting predicted cheaper than the best passing one,
// and not excluded by a measured failure at the same or more depth and spp (or one at a flat depth,
// whose error deeper levels share), is a candidate; each batch measures, per depth, the model's
// cheapest predicted-passing spp (refitted with that depth's measurements) or, where the model
// predicts none passes, a probe at the top of the depth's range (before any pass the one of lowest
// predicted error; after, the one whose failure would exclude the most settings). Settings the
// time model puts over space.maxSeconds are recorded as skipped, not measured. It stops when no
// candidate is left (certified) or after maxRenders.
TargetResult searchTarget(const TargetSpace& space, double target, const TargetMeasurer& measure,
                          std::size_t batchSize = 3, std::size_t maxRenders = 400);

// `rtbench target ...` (argv[0] is "target") and `rtbench --target-error E ...`: parses the flags,
// searches every engine, prints the answer and writes target.json to the folder. Exit code: 0, 1
// (an engine failed or nothing reaches the target), 2 (usage).
int runTargetCommand(int argc, char** argv, const std::string& self);

}  // namespace rtb::bench
