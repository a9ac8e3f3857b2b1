// Live progress of a render for the engine CLIs: samples done, rays/s and the time left, updated
// after every sample pass (GPU: every submit) and during long passes. On a terminal one line is
// rewritten in place (\r); elsewhere (a log) whole lines are written, further apart.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "rtb/render.h"

namespace rtb {

class ProgressReport {
 public:
  // Seconds between updates: a terminal's line and a log's lines.
  static constexpr double kTerminalInterval = 0.25, kLogInterval = 5.0;

  // `write` receives the text to print as is (stderr in the CLIs, a string in the tests).
  ProgressReport(std::string program, std::uint32_t spp, bool terminal, std::function<void(const std::string&)> write);

  // A report from the engine at `now` seconds since the render started. Prints when the interval
  // has passed since the last print (a terminal also prints the first report at once) or when the
  // render is done; returns whether it printed.
  bool update(const RenderProgress& p, double now);
  // Ends the terminal's line (a newline after the last \r update); nothing on a log.
  void finish();

  // The text of one update, e.g. "rt-naive: 12/100000 spp (0.0%), 3.21 Mrays/s, 1.5 s elapsed,
  // about 2.1 h left".
  std::string line(const RenderProgress& p, double now) const;

 private:
  std::string m_program;
  std::uint32_t m_spp;
  bool m_terminal;
  std::function<void(const std::string&)> m_write;
  double m_lastPrint = -1;
  std::size_t m_lastWidth = 0;
  bool m_open = false;  // a terminal line waits for its newline
};

}  // namespace rtb
