#!/usr/bin/env python3
"""long_functions.py: exact lengths and names on a small source holding its traps."""
import os
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import long_functions  # noqa: E402

SOURCE = r'''#include <x>
#define BLOCK { int a; }
namespace rtb {
struct Point : Base {
  Point(int a) : x_{a}, y_(a) {
    z_ = "}";
  }
  int get() const { return x_; }
};
// a comment with a brace {
int Point::twice(int v) {
  auto f = [](int w) {
    return w * 2;
  };
  const char c = '{';
  if (v > 0) {
    return f(v);
  }
  return 0;
}
const int kTable[] = {1, 2};
}  // namespace rtb
TEST(Suite, Case) {
  EXPECT_EQ(1, 1);
}
'''


class Functions(unittest.TestCase):
    def test_names_and_lines(self):
        self.assertEqual(long_functions.functions(SOURCE),
                         [("Point", 5, 7), ("get", 8, 8), ("Point::twice", 11, 20),
                          ("TEST(Suite, Case)", 23, 25)])

    def test_report_on_a_repository(self):
        with tempfile.TemporaryDirectory() as d:
            os.makedirs(os.path.join(d, "src"))
            with open(os.path.join(d, "src", "a.cpp"), "w") as f:
                f.write(SOURCE)
            subprocess.run(["git", "init", "-q", d], check=True)
            subprocess.run(["git", "-C", d, "add", "."], check=True)
            text = long_functions.report(d, long_functions.tracked(d, []), 2)
        self.assertIn("| src | 1 | 25 |", text)
        self.assertIn("| 10 | Point::twice | src/a.cpp:11 |", text)
        self.assertIn("| 3 | Point | src/a.cpp:5 |", text)
        self.assertNotIn("get", text)
        self.assertIn("4 functions, 0 over 60 lines", text)

    def test_bad_top_is_a_usage_error(self):
        self.assertEqual(long_functions.main(["--top", "-1"]), 2)


if __name__ == "__main__":
    unittest.main()
