#!/usr/bin/env python3
"""rtb_engines.py: names, families, binaries and order as the committed registry copy has them."""
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rtb_engines  # noqa: E402
import rtbench_csv  # noqa: E402


class EngineList(unittest.TestCase):
    def test_default_set_and_families(self):
        self.assertEqual(rtb_engines.DEFAULT_SET, ["naive", "embree", "vulkan"])
        self.assertEqual(rtb_engines.family("vulkan:query"), "vulkan")
        self.assertEqual(rtb_engines.family("embree:wavefront"), "embree")
        self.assertEqual(rtb_engines.family("naive-double"), "naive")
        self.assertEqual(rtb_engines.family("other"), "other")

    def test_binaries_and_gpu(self):
        self.assertEqual(rtb_engines.binary("vulkan:pipeline"), "rt-vulkan")
        self.assertEqual(rtb_engines.binary("embree"), "rt-embree")
        self.assertTrue(rtb_engines.is_gpu("vulkan"))
        self.assertFalse(rtb_engines.is_gpu("embree:single"))
        self.assertFalse(rtb_engines.is_gpu("unknown"))

    def test_rows_sort_in_registry_order_unknown_last(self):
        self.assertEqual(rtbench_csv.engine_sort({"zz", "vulkan", "embree:single", "naive", "aa"}),
                         ["naive", "embree:single", "vulkan", "aa", "zz"])


if __name__ == "__main__":
    unittest.main()
