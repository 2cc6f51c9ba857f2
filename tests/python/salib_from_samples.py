"""Recompute a `frictionmap sensitivity --method sobol` study's indices with SALib from its
samples.csv, as the README describes, and compare them with the study's indices.csv.

samples.csv is block-major: N rows of matrix A, then N rows of B, then N rows of each AB:<p> in
the [space]'s order (column `matrix`). SALib's `sobol.analyze` (calc_second_order=False) wants
sample-major rows: for each sample j, A_j, AB_1j, ..., AB_dj, B_j. The reordering below is the
whole recipe; the estimators are the same (Saltelli 2010 for S1, Jansen 1999 for ST, on outputs
centred by their grand mean).

usage: python3 salib_from_samples.py STUDY_DIR OUTPUT_COLUMN   (exit 0: the indices agree)
"""
import csv, sys
import numpy as np
from SALib.analyze import sobol

study, column = sys.argv[1], sys.argv[2]
rows = list(csv.DictReader(open(f"{study}/samples.csv")))
labels = [r["matrix"] for r in rows]
params = [l[3:] for l in dict.fromkeys(labels) if l.startswith("AB:")]
n = labels.count("A")
d = len(params)
y = np.array([float(r[column]) for r in rows])
assert len(y) == n * (d + 2), (len(y), n, d)
blocks = y.reshape(d + 2, n)  # A, B, AB_1 … AB_d
order = [0] + list(range(2, d + 2)) + [1]  # A, AB_1 … AB_d, B
y_salib = blocks[order].T.ravel()
problem = {"num_vars": d, "names": params, "bounds": [[0, 1]] * d}
si = sobol.analyze(problem, y_salib, calc_second_order=False, print_to_console=False)
ours = {(r["parameter"], r["index"]): float(r["value"]) for r in csv.DictReader(open(f"{study}/indices.csv"))}
worst = 0.0
for k, p in enumerate(params):
    for name in ["S1", "ST"]:
        a, b = si[name][k], ours[(p, name)]
        worst = max(worst, abs(a - b))
        print(f"{p:20s} {name}: SALib {a:.12f}  frictionmap {b:.12f}")
print(f"largest difference {worst:.3e}")
sys.exit(0 if worst < 1e-9 else 1)
