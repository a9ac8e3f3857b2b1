#include "rtb/interrupt.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>

namespace rtb {
namespace {

volatile sig_atomic_t g_signal = 0;
// The messages are built before any signal: a handler may only call async-signal-safe functions.
char g_first[256], g_second[256];
std::size_t g_firstLength = 0, g_secondLength = 0;
struct sigaction g_oldInt, g_oldTerm;

void onSignal(int sig) {
  if (g_signal != 0) {
    [[maybe_unused]] const ssize_t n = ::write(2, g_second, g_secondLength);
    ::_exit(128 + sig);
  }
  g_signal = sig;
  [[maybe_unused]] const ssize_t n = ::write(2, g_first, g_firstLength);
}

std::size_t copyMessage(char* dst, const std::string& text) {
  const std::size_t n = std::min(text.size(), std::size_t(255));
  std::memcpy(dst, text.data(), n);
  return n;
}

}  // namespace

InterruptGuard::InterruptGuard(const std::string& program) {
  // A leading newline: a terminal's progress line is still open.
  g_firstLength = copyMessage(g_first, "\n" + program + ": interrupted: finishing the sample pass in flight, then " +
                                           "writing what is done (interrupt again to quit at once)\n");
  g_secondLength = copyMessage(g_second, "\n" + program + ": interrupted again: quitting, nothing written\n");
  g_signal = 0;
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGINT, &sa, &g_oldInt);
  ::sigaction(SIGTERM, &sa, &g_oldTerm);
}

InterruptGuard::~InterruptGuard() {
  ::sigaction(SIGINT, &g_oldInt, nullptr);
  ::sigaction(SIGTERM, &g_oldTerm, nullptr);
}

int InterruptGuard::received() { return g_signal; }

}  // namespace rtb
