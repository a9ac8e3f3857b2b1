// The one error type for user mistakes (bad scene file, bad flag, unusable device): its message is
// a single line naming what was wrong; front ends print it and exit non-zero.
#pragma once

#include <stdexcept>
#include <string>

namespace rtb {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// Programming errors (broken invariants) abort with file and line; never used for user input.
[[noreturn]] void checkFailed(const char* expr, const char* file, int line);
#define RTB_CHECK(expr) ((expr) ? (void)0 : ::rtb::checkFailed(#expr, __FILE__, __LINE__))

}  // namespace rtb
