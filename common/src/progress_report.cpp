#include "rtb/progress_report.h"

#include <cstdio>
#include <utility>

#include "rtb/cost_estimate.h"

namespace rtb {

ProgressReport::ProgressReport(std::string program, std::uint32_t spp, bool terminal,
                               std::function<void(const std::string&)> write)
    : m_program(std::move(program)), m_spp(spp), m_terminal(terminal), m_write(std::move(write)) {}

std::string ProgressReport::line(const RenderProgress& p, double now) const {
  char buf[256];
  int n = std::snprintf(buf, sizeof buf, "%s: %u/%u spp (%.1f%%)", m_program.c_str(), p.samplesDone, m_spp,
                        p.fraction * 100.0);
  std::string s(buf, std::size_t(n));
  if (p.rays > 0 && p.seconds > 0) {
    // krays/s below 0.1 Mrays/s (the naive engine on a large scene), where "0.00 Mrays/s" says nothing.
    const double rate = double(p.rays) / p.seconds;
    if (rate >= 1e5)
      std::snprintf(buf, sizeof buf, ", %.2f Mrays/s", rate / 1e6);
    else
      std::snprintf(buf, sizeof buf, ", %.2f krays/s", rate / 1e3);
    s += buf;
  }
  std::snprintf(buf, sizeof buf, ", %.1f s elapsed", now);
  s += buf;
  // The rest at the rate so far: the wall time per unit of work, not the engine's own clock.
  if (p.fraction >= 1)
    s += ", done";
  else if (p.fraction > 0)
    s += ", about " + roughDuration(now * (1 - p.fraction) / p.fraction) + " left";
  return s;
}

bool ProgressReport::update(const RenderProgress& p, double now) {
  const bool done = p.fraction >= 1;
  const double interval = m_terminal ? kTerminalInterval : kLogInterval;
  const bool due = m_lastPrint < 0 ? (m_terminal || now >= interval) : now - m_lastPrint >= interval;
  // A log gets the end only when it got progress before (a short render prints no progress at all).
  if (!(due || (done && (m_terminal || m_lastPrint >= 0)))) return false;
  m_lastPrint = now;
  std::string s = line(p, now);
  if (m_terminal) {
    // Spaces over what is left of a longer previous line: no terminal control codes in captures.
    const std::size_t width = s.size();
    if (width < m_lastWidth) s.append(m_lastWidth - width, ' ');
    m_lastWidth = width;
    m_write("\r" + s);
    m_open = true;
  } else {
    m_write(s + "\n");
  }
  return true;
}

void ProgressReport::finish() {
  if (m_open) m_write("\n");
  m_open = false;
}

}  // namespace rtb
