#!/usr/bin/env python3
"""Tests of scripts/rtbench_predict.py on a synthetic rtbench.csv whose answers are known."""
import csv
import io
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rtbench_predict as rp  # noqa: E402

# naive: 2 us per ray at every size (depth 10); embree 0.1 us per ray; vulkan measured by wall 30 ms
# with 20 ms of timestamps. The 1024x747 naive point is over the budget (pilot: 50 s), but Embree
# counted its rays (20 M), so naive's figure is 20 M x 2 us = 40 s by rate.
CSV = """key,status,scene,engine,width,height,spp,max_depth,offset,threads,time_ms_median,wall_ms,gpu_ms_median,predicted_s,rays_total,crops
a,ok,pen-glass,naive,160,117,1,10,bias,1,200,200,,0.25,100000,1
b,ok,pen-glass,naive,320,234,1,10,bias,1,800,800,,0.5,400000,1
c,skipped,pen-glass,naive,1024,747,1,10,bias,1,,,,50,,
d,ok,pen-glass,embree,1024,747,1,10,bias,0,2000,2000,,3,20000000,1
e,ok,pen-glass,embree,160,117,1,10,bias,0,10,10,,0.01,100000,1
f,ok,pen-glass,vulkan,1024,747,1,10,bias,0,30,30,20,0.02,20000000,1
g,ok,pen-glass,embree,160,117,1,10,bias,1,99,99,,,100000,1
h,ok,pen-glass,naive,640,468,1,10,bias,1,3200,3200,,,1600000,4
"""


def rows(text=CSV):
    out = list(csv.DictReader(io.StringIO(text)))
    for r in out:
        r["_source"] = "rtbench.csv"
    return out


P = ("pen-glass", 1024, 747, 1, 10, "bias")


class Predict(unittest.TestCase):
    def setUp(self):
        self.p = rp.Predictor(rows())

    def test_measured_wins_and_is_on_the_wall_basis(self):
        f = self.p.figure("vulkan", P)
        self.assertEqual((f.method, f.seconds), (rp.MEASURED, 0.030))
        self.assertEqual(rp.gpu_s(rows()[5]), 0.020)
        self.assertEqual(self.p.figure("embree", P).seconds, 2.0)

    def test_rays_of_another_engine_times_seconds_per_ray_beats_the_pilot(self):
        f = self.p.figure("naive", P)
        self.assertEqual(f.method, rp.RATE)
        self.assertAlmostEqual(f.seconds, 40.0)
        self.assertEqual(f.detail, "at 640x468 spp 1")  # the largest smaller point: crops are a measurement too
        self.assertEqual(self.p.by_pilot("naive", P).seconds, 50.0)

    def test_crops_are_a_measurement_named_by_their_count(self):
        f = self.p.figure("naive", ("pen-glass", 640, 468, 1, 10, "bias"))
        self.assertEqual((f.method, f.seconds), ("measured (4 crops)", 3.2))

    def test_one_thread_setting_per_engine(self):
        # Embree's one-thread row (99 ms) is not the all-cores engine's figure.
        self.assertEqual(self.p.figure("embree", ("pen-glass", 160, 117, 1, 10, "bias")).seconds, 0.010)

    def test_backtest_each_measured_point_without_it(self):
        t = self.p.backtest()
        # naive 320x234 by rate: rays 400000 counted by... no other engine there: no rate figure;
        # its pilot said 0.5 s against 0.8 measured.
        self.assertIn(("naive", ("pen-glass", 320, 234, 1, 10, "bias"), rp.PILOT, 0.5, 0.8), t)
        self.assertNotIn(rp.RATE, [m for e, p, m, _, _ in t if p[1] == 320])
        # embree 1024x747 by rate: 20 M rays (Vulkan's count) x 0.1 us (its 160x117 point) = 2.0 s.
        rate = [x for x in t if x[0] == "embree" and x[1] == P and x[2] == rp.RATE]
        self.assertEqual(len(rate), 1)
        self.assertAlmostEqual(rate[0][3], 2.0)
        n, med, worst = rp.band(t, "naive", rp.PILOT)
        self.assertEqual(n, 2)  # 0.25/0.2 and 0.5/0.8
        self.assertAlmostEqual(med, (1.25 + 0.625) / 2)
        self.assertAlmostEqual(worst, 0.625)
        self.assertIsNone(rp.band(t, "vulkan", rp.RATE))

    def test_old_rows_read_a_gpus_wall_time_from_wall_ms(self):
        old = {"status": "ok", "engine": "vulkan", "time_ms_median": "21", "render_ms": "20", "wall_ms": "31"}
        self.assertEqual(rp.wall_s(old), 0.031)
        self.assertEqual(rp.gpu_s(old), 0.020)
        self.assertEqual(rp.wall_s({"status": "ok", "engine": "embree", "time_ms_median": "5", "wall_ms": "7"}), 0.005)
        self.assertIsNone(rp.wall_s({"status": "skipped", "engine": "naive", "predicted_s": "9"}))


if __name__ == "__main__":
    unittest.main()
