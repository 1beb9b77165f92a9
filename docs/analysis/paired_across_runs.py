"""Paired comparison of two runs of the same design that differ in one
setting (e.g. the LEARCH regressor), from their `metrics.csv` files.

alfd's own summary pairs arms within one run. Two `subsets` runs with the
same seed, world and training sets draw the same subsets (the draw depends
only on the seed, the size and the draw index), so their rows pair up by
(arm, examples, repetition). Prints, per arm and size, both means, the
difference and the paired t-test and Wilcoxon signed-rank p-values (scipy).

    .venv/bin/python docs/analysis/paired_across_runs.py runs/fig6 runs/fig6_linear cost_ratio_mean
"""
import csv
import sys
from collections import defaultdict

from scipy.stats import ttest_rel, wilcoxon


def rows(path, metric):
    out = defaultdict(dict)
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if r["metric"] == metric:
                out[(r["arm"], int(r["examples"]))][int(r["repetition"])] = float(r["value"])
    return out


def main(a, b, metric):
    ra, rb = rows(f"{a}/metrics.csv", metric), rows(f"{b}/metrics.csv", metric)
    print(f"{metric}: {a} (A) vs {b} (B)")
    print("| arm | examples | pairs | A | B | B − A | paired t p | Wilcoxon p |")
    print("|---|---|---|---|---|---|---|---|")
    for key in sorted(set(ra) & set(rb)):
        reps = sorted(set(ra[key]) & set(rb[key]))
        x = [ra[key][r] for r in reps]
        y = [rb[key][r] for r in reps]
        ma, mb = sum(x) / len(x), sum(y) / len(y)
        if len(reps) > 1:
            t, w = ttest_rel(x, y).pvalue, wilcoxon(x, y).pvalue
            tests = f"{t:.2g} | {w:.2g}"
        else:
            tests = "– | –"
        print(f"| {key[0]} | {key[1]} | {len(reps)} | {ma:.4f} | {mb:.4f} | {mb - ma:+.4f} | {tests} |")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit("usage: paired_across_runs.py RUN_A RUN_B METRIC")
    main(*sys.argv[1:])
