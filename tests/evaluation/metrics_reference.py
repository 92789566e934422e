"""Independent numpy/scipy computations of the evaluation metrics (the field's formulas, written
the way Guo et al.'s and FlowMDM's scripts write them), for metrics_reference_test.cc.

Usage: python3 metrics_reference.py DIR
Reads DIR/*.npy written by the test, writes DIR/reference.json.
"""
import json
import sys
from pathlib import Path

import numpy as np
from scipy import linalg, stats

d = Path(sys.argv[1])
load = lambda name: np.load(d / f"{name}.npy")
out = {}

# R-Precision: each text ranks its batch's motions (argsort of the text x motion distances).
text, motion, batches = load("text"), load("motion"), load("batches")
hits = np.zeros(3)
for rows in batches:
    dist = np.linalg.norm(text[rows][:, None, :] - motion[rows][None, :, :], axis=-1)
    order = np.argsort(dist, axis=1)
    own = order == np.arange(len(rows))[:, None]
    hits += [own[:, : k + 1].any(axis=1).sum() for k in range(3)]
out["r_precision"] = (hits / batches.size).tolist()
out["mm_dist"] = float(np.linalg.norm(text - motion, axis=1).mean())

# FID with scipy's matrix square root, as the field computes it.
real, generated = load("real"), load("motion")
mu1, mu2 = real.mean(0), generated.mean(0)
c1, c2 = np.cov(real, rowvar=False), np.cov(generated, rowvar=False)
root = linalg.sqrtm(c1.dot(c2)).real
out["fid"] = float(((mu1 - mu2) ** 2).sum() + np.trace(c1) + np.trace(c2) - 2 * np.trace(root))

# Diversity and MultiModality: their expectations over pairs of distinct rows, exactly.
def mean_distinct_pair_distance(x):
    dist = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    n = len(x)
    return dist.sum() / (n * (n - 1))
out["diversity_expectation"] = float(mean_distinct_pair_distance(motion))
samples = load("samples")
out["multimodality_expectation"] = float(np.mean([mean_distinct_pair_distance(s) for s in samples]))

# Jerk as FlowMDM's calculate_jerk: third differences, L1 over xyz, max over joints.
positions = load("positions")  # [T, P, J, 3]
jerk = np.diff(positions, n=3, axis=0)
out["jerk_curves"] = np.abs(jerk).sum(-1).max(-1).tolist()  # [T-3, P]
windows = load("windows")
curve = windows.mean(0)
out["peak_jerk"] = float(curve.max())
out["area_under_jerk"] = float(np.abs(curve - float(load("jerk_reference"))).sum())

# Intervals and Welch's test.
a, b = load("welch_a"), load("welch_b")
out["interval"] = [float(a.mean()), float(1.96 * a.std(ddof=1) / np.sqrt(len(a)))]
welch = stats.ttest_ind(a, b, equal_var=False)
out["welch"] = [float(welch.statistic), float(welch.pvalue)]

(d / "reference.json").write_text(json.dumps(out))
