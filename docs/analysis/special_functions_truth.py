#!/usr/bin/env python3
"""Which p-value special functions are nearer the truth: alfd's or statrs's?

Reads the CSV written by the ignored test `dump_for_mpmath`
(framework/src/stats.rs), computes every value again with mpmath at 60
significant digits, and prints, per function, the largest and the median
relative error of alfd's hand-written value and of statrs 0.19's.

    ALFD_SPECIAL_CSV=/tmp/special.csv cargo test --release -p alfd-framework \
        --lib -- --ignored dump_for_mpmath
    python3 docs/analysis/special_functions_truth.py /tmp/special.csv

Needs mpmath (`pip install mpmath`). Values below 1e-290 are left out (they
underflow differently in double precision and no p-value is read there).
"""

import csv
import statistics
import sys

import mpmath

mpmath.mp.dps = 60


def truth(function, a, b, x):
    a, b, x = mpmath.mpf(a), mpmath.mpf(b), mpmath.mpf(x)
    if function == "normal_cdf":
        return mpmath.ncdf(x)
    if function == "erfc":
        return mpmath.erfc(x)
    if function == "ln_gamma":
        return mpmath.loggamma(x)
    if function == "t_two_sided":
        # P(|T| >= t) = I_{df/(df+t^2)}(df/2, 1/2)
        df = a
        return mpmath.betainc(df / 2, mpmath.mpf(1) / 2, 0, df / (df + x * x), regularized=True)
    if function == "f_sf":
        d1, d2 = a, b
        return mpmath.betainc(d2 / 2, d1 / 2, 0, d2 / (d2 + d1 * x), regularized=True)
    if function == "incomplete_beta":
        return mpmath.betainc(a, b, 0, x, regularized=True)
    raise ValueError(function)


def rel(value, exact):
    if exact == 0:
        return 0.0 if value == 0 else float("inf")
    return float(abs(mpmath.mpf(value) - exact) / abs(exact))


def main(path):
    errors = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            exact = truth(row["function"], row["a"], row["b"], row["x"])
            if abs(exact) < mpmath.mpf("1e-290"):
                continue
            ours, theirs = float(row["ours"]), float(row["statrs"])
            e = errors.setdefault(row["function"], ([], []))
            e[0].append(rel(ours, exact))
            e[1].append(rel(theirs, exact))
    print("| function | points | alfd max | alfd median | statrs max | statrs median |")
    print("|---|---|---|---|---|---|")
    for name, (ours, theirs) in errors.items():
        print(
            f"| {name} | {len(ours)} | {max(ours):.1e} | {statistics.median(ours):.1e} "
            f"| {max(theirs):.1e} | {statistics.median(theirs):.1e} |"
        )


if __name__ == "__main__":
    main(sys.argv[1])
