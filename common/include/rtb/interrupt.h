// Ctrl-C (SIGINT) and SIGTERM during a render: the first asks the render to stop once the sample
// pass in flight is complete, so that the CLI can write what it has (a partial image, stats marked
// partial); a second ends the process at once with exit status 128 + signal.
#pragma once

#include <string>

namespace rtb {

class InterruptGuard {
 public:
  // Installs the handlers until destruction; `program` prefixes the messages they print.
  explicit InterruptGuard(const std::string& program);
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

  // The first signal received while installed (SIGINT, SIGTERM), or 0.
  static int received();
};

}  // namespace rtb
