"""Where a navigation run's regret comes from, by terrain.

Reads the rasters a run saved with `output.rasters = true`: the true cost
(`maps/rep0/true_cost.npy`) and each arm's learned cost (the last
`*learned_cost.npy` under `maps/rep0/<arm>/`). Plans 250 random pairs (25
starts x 10 goals, seed 6) on each learned cost and on the true cost with
scipy's Dijkstra on the same 8-connected grid as alfd (edge = step x mean of
the two cells' costs), and reports, per arm:

* how the learned cost rates water and buildings (true cost >= 150; the
  default class costs are 200 and 400, every other class <= 16);
* the regret (true cost of the planned path / true optimum) of plans that
  cross water or buildings and of those that do not;
* the share of the plans' excess true cost that is spent on edges touching
  water or buildings.

    python3 -m venv .venv && .venv/bin/pip install numpy scipy
    .venv/bin/python docs/analysis/regret_by_terrain.py runs/fig6_linear

The pairs are not the run's own validation pairs, so the regret means differ
a little from the run's `regret_mean`.
"""
import glob
import os
import sys

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

HIGH = 150.0


def grid_graph(cost):
    rows, cols = cost.shape
    idx = np.arange(rows * cols).reshape(rows, cols)
    flat = cost.ravel()
    a_all, b_all, w_all = [], [], []
    for dr, dc in [(0, 1), (1, 0), (1, 1), (1, -1)]:
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = idx[r0:r1, c0:c1].ravel()
        b = idx[r0 + dr:r1 + dr, c0 + dc:c1 + dc].ravel()
        w = (np.sqrt(2.0) if dr and dc else 1.0) * 0.5 * (flat[a] + flat[b])
        a_all += [a, b]
        b_all += [b, a]
        w_all += [w, w]
    n = rows * cols
    return csr_matrix((np.concatenate(w_all), (np.concatenate(a_all), np.concatenate(b_all))), shape=(n, n))


def trace(pred, s, g):
    path = [g]
    while path[-1] != s:
        path.append(pred[path[-1]])
    return np.array(path[::-1])


def edge_costs(cost, path, cols):
    r, c = np.divmod(path, cols)
    step = np.where((np.diff(r) != 0) & (np.diff(c) != 0), np.sqrt(2.0), 1.0)
    flat = cost.ravel()
    return step * 0.5 * (flat[path[:-1]] + flat[path[1:]])


def main(run):
    truth = np.load(os.path.join(run, "maps/rep0/true_cost.npy"))
    rows, cols = truth.shape
    rng = np.random.default_rng(6)
    starts = rng.choice(rows * cols, 25, replace=False)
    goals = [rng.choice(rows * cols, 10, replace=False) for _ in starts]
    best = dijkstra(grid_graph(truth), indices=starts)
    high = (truth >= HIGH).ravel()
    print(f"{run}: {high.mean() * 100:.1f} % of the cells are water or buildings (true cost >= {HIGH:g})")
    print("| arm | learned cost: map median / median on water+buildings | water+buildings cells rated below the map median "
          "| regret mean (median) | plans crossing water+buildings | their regret / the others' "
          "| share of the excess true cost on water+building edges |")
    print("|---|---|---|---|---|---|---|")
    for arm_dir in sorted(d for d in glob.glob(os.path.join(run, "maps/rep0/*")) if os.path.isdir(d)):
        files = sorted(glob.glob(os.path.join(arm_dir, "*learned_cost.npy")))
        if not files:
            continue
        learned = np.load(files[-1])
        med = np.median(learned)
        _, pred = dijkstra(grid_graph(learned), indices=starts, return_predecessors=True)
        regret, crosses, on_high, excess = [], [], 0.0, 0.0
        for i, s in enumerate(starts):
            for g in goals[i]:
                if g == s:
                    continue
                path = trace(pred[i], s, g)
                e = edge_costs(truth, path, cols)
                touch = high[path[:-1]] | high[path[1:]]
                regret.append(e.sum() / best[i, g])
                crosses.append(touch.any())
                on_high += e[touch].sum()
                excess += e.sum() - best[i, g]
        regret, crosses = np.array(regret), np.array(crosses)
        lh = learned.ravel()[high]
        print(f"| {os.path.basename(arm_dir)} | {med:.2f} / {np.median(lh):.2f} | {np.mean(lh < med) * 100:.0f} % "
              f"| {regret.mean():.2f} ({np.median(regret):.2f}) | {crosses.mean() * 100:.0f} % "
              f"| {regret[crosses].mean():.2f} / {regret[~crosses].mean():.2f} | {on_high / excess * 100:.0f} % |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: regret_by_terrain.py RUN_DIR")
    main(sys.argv[1])
