#!/usr/bin/env python3
# scikit-learn doing what `density/pca_kmeans_fit/1000000x30` does, on the
# peers' pca_matrix (rank-6 signal + 0.1 noise, 1,000,000 x 30, default_rng(0)):
#   PCA(3, svd_solver="covariance_eigh").fit_transform, then
#   KMeans(40, init="k-means++", n_init=1, max_iter=100, tol=0, random_state=0).fit
# and, as `density/score/1000000x30` does, the distance to the nearest centre of
# every row (pca.transform + km.transform(...).min(axis=1)**2).
#
# Usage (the peers' venv, see ../../../shared/bench/peers/run_all.sh):
#   PEERS=/work/shared/bench/peers ~/.cache/alfd-peers/venv/bin/python \
#       strategies/benches/density_sklearn.py --runs 5
#   ... density_sklearn.py --dump /tmp/pca_matrix.f64   # then ALFD_PCA_MATRIX=/tmp/pca_matrix.f64 cargo bench
# Prints one JSON line per measurement (peerlib.emit), like the peer scripts.

import argparse
import os
import sys

sys.path.insert(0, os.environ.get("PEERS", "/work/shared/bench/peers"))
os.environ.setdefault("PYTHONDONTWRITEBYTECODE", "1")

import numpy as np  # noqa: E402

import peerlib  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--dump", metavar="PATH",
                    help="write the matrix as raw little-endian f64 (1000000 x 30) for ALFD_PCA_MATRIX and exit")
    args = ap.parse_args()
    if args.dump:
        peerlib.pca_matrix().astype("<f8").tofile(args.dump)
        return

    from sklearn.cluster import KMeans
    from sklearn.decomposition import PCA

    common = {"blas": peerlib.blas_summary(), "nproc": os.cpu_count()}
    Y = peerlib.pca_matrix()

    def fit():
        p = PCA(3, svd_solver="covariance_eigh", random_state=0)
        Z = p.fit_transform(Y)
        km = KMeans(40, n_init=1, max_iter=100, tol=0.0, random_state=0).fit(Z)
        return p, km

    t, (p, km) = peerlib.measure(fit, runs=args.runs, warmup=args.warmup)
    peerlib.emit("pca_kmeans_fit", "sklearn PCA(covariance_eigh)+KMeans(k-means++,tol=0)", "1000000x30->3,k40", t,
                 units=Y.shape[0] * km.n_iter_, unit="point*iter", iters=int(km.n_iter_),
                 check=round(float(km.inertia_), 3), **common)

    def score():
        return km.transform(p.transform(Y)).min(axis=1) ** 2

    t, s = peerlib.measure(score, runs=args.runs, warmup=args.warmup)
    peerlib.emit("score", "sklearn pca.transform + km.transform().min()**2", "1000000x30", t,
                 units=Y.shape[0], unit="row", check=round(float(np.mean(s)), 6), **common)


if __name__ == "__main__":
    main()
