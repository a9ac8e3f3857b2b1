#include "rtb/error.h"

#include <cstdio>
#include <cstdlib>

namespace rtb {

void checkFailed(const char* expr, const char* file, int line) {
  std::fprintf(stderr, "internal error: check failed: %s (%s:%d)\n", expr, file, line);
  std::abort();
}

}  // namespace rtb
