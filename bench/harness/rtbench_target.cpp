// The target search (rtbench_target.h): the error model, the fit ladder and the refinement. Knows
// nothing of rendering; runTargetCommand (rtbench_target_command.cpp) gives it a measurer.
#include "rtbench_target.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rtb::bench {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Least squares of y = a + b*x over the points; one point (or equal x): a = 0, b = y/x.
void fitLine(const std::vector<std::pair<double, double>>& pts, double& a, double& b) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& [x, y] : pts) sx += x, sy += y, sxx += x * x, sxy += x * y;
  const double n = double(pts.size()), det = n * sxx - sx * sx;
  if (pts.size() < 2 || std::abs(det) < 1e-12 * std::max(1.0, sxx * n)) {
    a = 0, b = sx > 0 ? sy / sx : 0;
    return;
  }
  b = (n * sxy - sx * sy) / det;
  a = (sy - b * sx) / n;
}

}  // namespace

void TargetModel::fit(const std::map<TargetSetting, TargetSample>& measured) {
  std::map<std::uint32_t, std::vector<std::pair<double, double>>> err, time;
  std::map<std::uint32_t, int> atFour;  // renders of 4 spp or more per depth
  for (const auto& [s, m] : measured) atFour[s.depth] += m.ok && s.spp >= 4;
  for (const auto& [s, m] : measured) {
    if (!m.ok) continue;
    // The error of 1 spp falls slower than 1/sqrt(spp) from there (a few bright paths dominate it),
    // so a depth with two renders of 4 spp or more fits its error on those only.
    if (s.spp < 4 && atFour[s.depth] >= 2) {
      time[s.depth].push_back({double(s.spp), m.seconds});
      continue;
    }
    err[s.depth].push_back({1.0 / s.spp, m.error * m.error});
    time[s.depth].push_back({double(s.spp), m.seconds});
  }
  m_depths.clear();
  for (const auto& [d, pts] : err) {
    Depth& f = m_depths[d];
    fitLine(pts, f.bias2, f.noise);
    // Noise and bias are both non-negative; a fit that says otherwise is noise in the estimate.
    if (f.noise < 0) f.noise = 0, f.bias2 = pts.front().second;
    if (f.bias2 < 0) f.bias2 = 0;
    fitLine(time[d], f.fixed, f.perSpp);
    if (f.perSpp <= 0) f.fixed = 0, f.perSpp = time[d].front().second / time[d].front().first;
    if (f.fixed < 0) f.fixed = 0;
  }
  // The growth per level of the two deepest fitted depths, at spp 4 (never below 1).
  m_depthGrowth = 1.5;
  if (m_depths.size() >= 2) {
    auto last = std::prev(m_depths.end()), prev = std::prev(last);
    const double t1 = prev->second.fixed + 4 * prev->second.perSpp, t2 = last->second.fixed + 4 * last->second.perSpp;
    if (t1 > 0) m_depthGrowth = std::max(1.0, std::pow(t2 / t1, 1.0 / double(last->first - prev->first)));
  }
}

// The fitted depth at or below `depth` nearest to it (or the shallowest), and how many levels of
// growth lie between (only beyond the deepest fitted one).
const TargetModel::Depth& TargetModel::at(std::uint32_t depth, double& growth) const {
  auto it = m_depths.upper_bound(depth);
  if (it == m_depths.begin()) {
    growth = 1;
    return it->second;
  }
  --it;
  growth = std::next(it) == m_depths.end() ? std::pow(m_depthGrowth, double(depth - it->first)) : 1.0;
  return it->second;
}

double TargetModel::error(TargetSetting s) const {
  if (m_depths.empty()) return kInf;
  double growth = 1;
  const Depth& f = at(s.depth, growth);
  return std::sqrt(f.bias2 + f.noise / s.spp);
}

double TargetModel::noise(std::uint32_t depth) const {
  if (m_depths.empty()) return 0;
  double growth = 1;
  return at(depth, growth).noise;
}

double TargetModel::seconds(TargetSetting s) const {
  if (m_depths.empty()) return 0;
  double growth = 1;
  const Depth& f = at(s.depth, growth);
  return (f.fixed + f.perSpp * s.spp) * growth;
}

namespace {

// The search's state: what is measured and what that excludes.
class Search {
 public:
  Search(const TargetSpace& space, double target, const TargetMeasurer& measure, TargetResult& r)
      : m_space(space), m_target(target), m_measure(measure), m_r(r) {}
  void fitLadder();
  bool refineBatch(std::size_t batchSize);
  bool measureNeighbours();
  void finish();

 private:
  void run(const std::vector<TargetSetting>& batch);
  bool passes(const TargetSample& m) const { return m.ok && m.error <= m_target; }
  bool fails(const TargetSample& m) const { return m.ok && m.error > m_target; }
  bool excluded(TargetSetting s) const;
  bool deeperCannotWin(std::uint32_t d) const;
  struct Pick {
    TargetSetting s;
    double score;  // predicted passes: their predicted seconds; others: see pickAt (lower first)
    bool predictedPass;
  };
  std::size_t pickAt(std::uint32_t d, double best, std::vector<Pick>& picks) const;
  double bestSeconds() const;
  // The spp range [lo, hi] of depth d's candidates (lo > hi: none).
  void candidateRange(std::uint32_t d, double best, std::uint32_t& lo, std::uint32_t& hi) const;
  TargetModel depthModel(std::uint32_t d) const;

  const TargetSpace& m_space;
  double m_target;
  const TargetMeasurer& m_measure;
  TargetResult& m_r;
  std::map<TargetSetting, TargetSample> m_measured;
  TargetModel m_model;
};

// Settings the model predicts over the budget are recorded as skipped without being measured.
void Search::run(const std::vector<TargetSetting>& batch) {
  std::vector<TargetSetting> affordable;
  for (const TargetSetting& s : batch)
    if (m_space.maxSeconds <= 0 || m_model.empty() || m_model.seconds(s) <= m_space.maxSeconds)
      affordable.push_back(s);
    else
      m_measured[s] = TargetSample{}, m_r.measured.push_back({s, TargetSample{}}), ++m_r.overBudget;
  if (affordable.empty()) return;
  const std::vector<TargetSample> samples = m_measure(affordable);
  ++m_r.batches;
  for (std::size_t i = 0; i < affordable.size(); ++i) {
    const TargetSample m = i < samples.size() ? samples[i] : TargetSample{};
    m_measured[affordable[i]] = m;
    m_r.measured.push_back({affordable[i], m});
  }
  m_model.fit(m_measured);
}

// Passing settings are ranked by their depth's fitted time (linear in spp over all its renders),
// not by their own render's: one noisy timing must not make spp 14 look cheaper than spp 10.
double Search::bestSeconds() const {
  double best = kInf;
  for (const auto& [s, m] : m_measured)
    if (passes(m)) best = std::min(best, m_model.seconds(s));
  return best;
}

// A failure at (d, s) excludes every setting of no more depth and spp, and at a flat depth every
// depth (they share its error); a pass at (d, s) excludes those of no less depth and spp (they
// cost more and are not better answers).
bool Search::excluded(TargetSetting s) const {
  for (const auto& [t, m] : m_measured) {
    if (t == s) return true;
    const bool flat = m_r.flatFrom && t.depth >= *m_r.flatFrom;
    if (fails(m) && s.spp <= t.spp && (s.depth <= t.depth || flat)) return true;
    if (passes(m) && s.spp >= t.spp && s.depth >= t.depth) return true;
  }
  return false;
}

void Search::fitLadder() {
  // Not 1 spp: its error falls slower than 1/sqrt(spp) from there (a few bright paths dominate it),
  // and a fit on 1 and 4 takes that for bias, so the search would probe every depth at its top spp.
  const std::uint32_t lowSpp = std::min<std::uint32_t>(4, m_space.maxSpp),
                      highSpp = std::min<std::uint32_t>(16, m_space.maxSpp);
  std::vector<double> errorAtHigh;
  for (std::uint32_t d = 0; d <= m_space.maxDepth;) {
    const std::uint32_t last = std::min(m_space.maxDepth, d == 0 ? 3u : d + 1);
    std::vector<TargetSetting> batch;
    for (std::uint32_t k = d; k <= last; ++k) {
      batch.push_back({k, lowSpp});
      if (highSpp != lowSpp) batch.push_back({k, highSpp});
    }
    run(batch);
    for (std::uint32_t k = d; k <= last; ++k) {
      const TargetSample& m = m_measured[{k, highSpp}];
      errorAtHigh.push_back(m.ok ? m.error : kInf);
    }
    d = last + 1;
    const std::size_t n = errorAtHigh.size();
    auto flatStep = [&](std::size_t i) {
      return std::isfinite(errorAtHigh[i]) &&
             std::abs(errorAtHigh[i - 1] - errorAtHigh[i]) <= 0.01 * errorAtHigh[i - 1];
    };
    if (n >= 3 && flatStep(n - 1) && flatStep(n - 2)) {
      m_r.flatFrom = std::uint32_t(n - 1);
      return;
    }
    if (d <= m_space.maxDepth && m_model.seconds({d, lowSpp}) > bestSeconds()) return;
    if (d <= m_space.maxDepth && deeperCannotWin(d)) return;
  }
}

// Even with no bias left, depth d needs the spp at which the noise alone meets the target; where
// that is predicted to cost well over (1.5x) the cheapest predicted pass of the fitted depths,
// deeper levels (dearer still) are left to the refinement, which measures them only if cheaper.
bool Search::deeperCannotWin(std::uint32_t d) const {
  double cheapest = kInf;
  for (std::uint32_t k = 0; k < d; ++k)
    for (std::uint32_t spp = 1; spp <= m_space.maxSpp; ++spp)
      if (m_model.error({k, spp}) <= m_target) {
        cheapest = std::min(cheapest, m_model.seconds({k, spp}));
        break;
      }
  const double noiseOnly = std::ceil(m_model.noise(d - 1) / (m_target * m_target));
  const std::uint32_t spp = std::uint32_t(std::clamp(noiseOnly, 1.0, double(m_space.maxSpp)));
  return std::isfinite(cheapest) && m_model.seconds({d, spp}) > 1.5 * cheapest;
}

void Search::candidateRange(std::uint32_t d, double best, std::uint32_t& lo, std::uint32_t& hi) const {
  lo = 1, hi = m_space.maxSpp;
  for (const auto& [t, m] : m_measured) {
    const bool flat = m_r.flatFrom && t.depth >= *m_r.flatFrom;
    if (fails(m) && (d <= t.depth || flat)) lo = std::max(lo, t.spp + 1);
    if (passes(m) && d >= t.depth) hi = std::min(hi, t.spp - 1);
  }
  while (hi >= lo && m_model.seconds({d, hi}) >= best) --hi;
}

// The model refitted to depth d's own measurements where it has two or more spp (the global fit
// beyond them).
TargetModel Search::depthModel(std::uint32_t d) const {
  std::map<TargetSetting, TargetSample> own;
  for (const auto& [t, m] : m_measured)
    if (t.depth == d && m.ok) own[t] = m;
  if (own.size() < 2) return m_model;
  TargetModel local;
  local.fit(own);
  return local;
}

// The answer's neighbours (depth, spp-1) and (depth-1, spp) that no measured failure excludes,
// measured now (a noisy timing can predict them dearer than the answer); false when there are none.
bool Search::measureNeighbours() {
  std::optional<TargetSetting> answer;
  double best = kInf;
  for (const auto& [t, m] : m_measured)
    if (passes(m) && m_model.seconds(t) < best) answer = t, best = m_model.seconds(t);
  if (!answer) return false;
  std::vector<TargetSetting> batch;
  for (const TargetSetting n :
       {TargetSetting{answer->depth, answer->spp - 1}, TargetSetting{answer->depth - 1, answer->spp}}) {
    if (n.spp < 1 || n.depth > answer->depth || m_measured.count(n)) continue;
    bool failed = false;
    for (const auto& [t, m] : m_measured) {
      const bool flat = m_r.flatFrom && t.depth >= *m_r.flatFrom;
      failed = failed || (fails(m) && n.spp <= t.spp && (n.depth <= t.depth || flat));
    }
    if (!failed) batch.push_back(n);
  }
  run(batch);
  return !batch.empty();
}

// One batch of the refinement; false when no candidate is left.
// Depth d's pick, if it has candidates (returns how many): the model's cheapest predicted pass, the
// middle of the range after several misses, or the top of the range where none is predicted to pass.
std::size_t Search::pickAt(std::uint32_t d, double best, std::vector<Pick>& picks) const {
  std::uint32_t lo, hi;
  candidateRange(d, best, lo, hi);
  if (lo > hi) return 0;
  std::vector<std::uint32_t> open;
  for (std::uint32_t s = lo; s <= hi; ++s)
    if (!excluded({d, s})) open.push_back(s);
  if (open.empty()) return 0;
  const TargetModel model = depthModel(d);
  std::size_t seen = 0;
  for (const auto& [t, m] : m_measured) seen += t.depth == d;
  // Several misses at this depth: the model is not to be trusted here, so halve the range.
  if (seen >= 4) {
    const std::uint32_t s = open[open.size() / 2];
    picks.push_back({{d, s}, m_model.seconds({d, s}), true});
    return open.size();
  }
  auto pass = std::find_if(open.begin(), open.end(), [&](std::uint32_t s) { return model.error({d, s}) <= m_target; });
  if (pass != open.end()) {
    picks.push_back({{d, *pass}, m_model.seconds({d, *pass}), true});
    return open.size();
  }
  const TargetSetting top{d, open.back()};
  // Before anything passes: the lowest predicted error first (the likeliest first pass). After: the
  // most settings its failure would exclude first (a deep failure excludes every shallower depth,
  // which many shallow probes, each cheaper, would take longer to).
  if (!std::isfinite(best)) {
    picks.push_back({top, model.error(top), false});
    return open.size();
  }
  std::size_t covers = 0;
  for (std::uint32_t d2 = 0; d2 <= m_space.maxDepth; ++d2)
    if (d2 <= d || (m_r.flatFrom && d >= *m_r.flatFrom)) covers += top.spp;
  picks.push_back({top, -double(covers), false});
  return open.size();
}

bool Search::refineBatch(std::size_t batchSize) {
  const double best = bestSeconds();
  std::vector<Pick> picks;
  std::size_t candidates = 0;
  for (std::uint32_t d = 0; d <= m_space.maxDepth; ++d) candidates += pickAt(d, best, picks);
  if (candidates == 0) return false;
  if (picks.empty()) {
    m_r.note = "the model predicts no setting reaches the target";
    return false;
  }
  std::stable_sort(picks.begin(), picks.end(), [](const Pick& a, const Pick& b) {
    return a.predictedPass != b.predictedPass ? a.predictedPass : a.score < b.score;
  });
  // Before anything passes, a setting predicted to fail is measured only when none is predicted to pass
  // (then one, to show the target out of reach): it costs the most spp of its depth.
  const bool onlyPasses = !std::isfinite(best) && picks.front().predictedPass;
  std::vector<TargetSetting> batch;
  for (std::size_t i = 0; i < picks.size() && batch.size() < batchSize; ++i) {
    if (!picks[i].predictedPass && (onlyPasses || !std::isfinite(best)) && !batch.empty()) break;
    // A predicted pass well dearer than the batch's first is wasted if that one passes: left for a
    // later batch, which measures it only if the first failed.
    if (picks[i].predictedPass && !batch.empty() && picks[i].score > 1.25 * picks.front().score) continue;
    batch.push_back(picks[i].s);
  }
  run(batch);
  return true;
}

void Search::finish() {
  for (const auto& [s, m] : m_measured)
    if (passes(m) && (!m_r.answer || m_model.seconds(s) < m_model.seconds(*m_r.answer)))
      m_r.answer = s, m_r.answerSample = m;
  if (!m_r.answer) return;
  const TargetSetting a = *m_r.answer;
  // The nearest failure that excludes (d, s-1), resp. (d-1, s): the least depth, then spp.
  auto nearest = [&](TargetSetting want) {
    std::optional<TargetSetting> found;
    for (const auto& [t, m] : m_measured) {
      const bool flat = m_r.flatFrom && t.depth >= *m_r.flatFrom;
      if (fails(m) && want.spp <= t.spp && (want.depth <= t.depth || flat) && (!found || t < *found)) found = t;
    }
    return found;
  };
  if (a.spp > 1) m_r.failingSpp = nearest({a.depth, a.spp - 1});
  if (a.depth > 0) m_r.failingDepth = nearest({a.depth - 1, a.spp});
}

}  // namespace

TargetResult searchTarget(const TargetSpace& space, double target, const TargetMeasurer& measure, std::size_t batchSize,
                          std::size_t maxRenders) {
  TargetResult r;
  Search search(space, target, measure, r);
  search.fitLadder();
  bool open = true;
  while (open && r.measured.size() < maxRenders) {
    open = search.refineBatch(std::max<std::size_t>(1, batchSize));
    // Both sides of the answer measured, whatever the time model says of them.
    if (!open && r.note.empty()) open = search.measureNeighbours();
  }
  r.certified = !open && r.note.empty();
  if (open) r.note = "stopped after " + std::to_string(r.measured.size()) + " renders with candidates left";
  search.finish();
  return r;
}

}  // namespace rtb::bench
