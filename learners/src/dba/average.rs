//! DTW Barycenter Averaging on raw sequences (row-major `&[f64]`, any dimension).

use crate::dtw::{self, Band, DtwError, DtwWorkspace};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// How the average is initialised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DbaInit {
    /// The sequence with the smallest sum of DTW costs to all the others
    /// (ties: the first). Costs `k(k−1)/2` extra DTW computations.
    #[default]
    Medoid,
    /// The first sequence.
    First,
    /// The longest sequence (ties: the first).
    Longest,
}

/// Options of [`dba`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DbaOptions {
    /// Sakoe–Chiba band of every alignment (and of the medoid search).
    pub band: Band,
    /// Initial average.
    pub init: DbaInit,
    /// Maximum number of iterations (one iteration = align every sequence to
    /// the average, then move every average sample to its barycentre).
    pub max_iter: usize,
    /// Stop after the iteration whose summed DTW cost fell by at most this
    /// fraction of the previous iteration's (`0` = always run `max_iter`).
    pub tolerance: f64,
}

impl Default for DbaOptions {
    fn default() -> Self {
        Self { band: Band::Full, init: DbaInit::Medoid, max_iter: 20, tolerance: 1e-4 }
    }
}

/// The result of [`dba`].
#[derive(Debug, Clone, PartialEq)]
pub struct DbaResult {
    /// The average, `len × dims` row-major (as long as the initial sequence).
    pub average: Vec<f64>,
    /// Number of samples of the average.
    pub len: usize,
    /// Index of the sequence the average started from.
    pub init_index: usize,
    /// `costs[k]` = the sum over sequences of the DTW cost to the average
    /// *before* update `k` (`costs[0]` is the initial average's). DBA never
    /// increases it (up to rounding).
    pub costs: Vec<f64>,
    /// Iterations run (`costs.len()`).
    pub iterations: usize,
    /// True if the tolerance test stopped the loop before `max_iter`.
    pub converged: bool,
    /// `positions[i]` = where average sample `i` sits in the sequences, in
    /// (fractional) sample indices: for each sequence, the mean index of its
    /// samples aligned to `i` by the alignment the final average was computed
    /// from, then the mean of that over the sequences (each sequence counts
    /// once, however many of its samples are aligned to `i`). Non-decreasing
    /// (DTW paths are monotone); equal for two neighbours only if every
    /// sequence aligns both to one and the same single sample, which makes
    /// their barycentres equal too. Times of the average, for sequences
    /// sampled at one rate, are `positions[i] / rate`. With `max_iter = 0`
    /// (no alignment) the initial sequence's own indices `0, 1, …`.
    pub positions: Vec<f64>,
}

/// Why [`dba`] was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DbaError {
    /// No sequences to average.
    #[error("no sequences to average")]
    NoSequences,
    /// A sequence DTW cannot use (empty, ragged, non-finite; or `dims = 0`).
    #[error("sequence {index}: {source}")]
    Sequence {
        /// 0-based sequence.
        index: usize,
        /// What is wrong with it.
        source: DtwError,
    },
    /// A tolerance that is negative or not finite.
    #[error("tolerance must be a finite number >= 0, got {value}")]
    BadTolerance {
        /// The value.
        value: f64,
    },
}

/// One alignment's output, kept (with its allocation) across iterations.
#[derive(Default)]
struct Slot {
    cost: f64,
    path: Vec<(usize, usize)>,
}

/// Runs `task(worker, item)` for every item of `order` on up to `workers`
/// rayon tasks, handing out items dynamically in the given order (longest
/// first balances unequal work). Which worker runs an item never changes its
/// result: every output goes to a per-item slot.
fn dynamic<E: Send>(
    workers: usize,
    order: &[usize],
    task: impl Fn(usize, usize) -> Result<(), E> + Sync,
) -> Result<(), E> {
    if workers <= 1 {
        return order.iter().try_for_each(|&k| task(0, k));
    }
    let next = AtomicUsize::new(0);
    (0..workers).into_par_iter().try_for_each(|w| {
        loop {
            let q = next.fetch_add(1, Ordering::Relaxed);
            match order.get(q) {
                Some(&k) => task(w, k)?,
                None => return Ok(()),
            }
        }
    })
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A poisoned lock means another task panicked, and that panic is
    // already on its way to the caller; the data is still usable.
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Index of the medoid: the sequence whose summed DTW cost to the others is
/// smallest (first on ties). Pairs are computed in parallel, sums in index order.
///
/// # Errors
/// As [`dba`].
pub fn medoid(seqs: &[&[f64]], dims: usize, band: Band) -> Result<usize, DbaError> {
    let lens = check_all(seqs, dims)?;
    Ok(medoid_checked(seqs, &lens, dims, band))
}

fn medoid_checked(seqs: &[&[f64]], lens: &[usize], dims: usize, band: Band) -> usize {
    let k = seqs.len();
    if k <= 2 {
        return 0; // both sums are the same single cost
    }
    let pairs: Vec<(usize, usize)> = (0..k).flat_map(|i| (i + 1..k).map(move |j| (i, j))).collect();
    let mut order: Vec<usize> = (0..pairs.len()).collect();
    order.sort_by_key(|&p| std::cmp::Reverse(lens[pairs[p].0] * lens[pairs[p].1]));
    let workers = rayon::current_num_threads().clamp(1, pairs.len());
    let spaces: Vec<Mutex<DtwWorkspace>> = (0..workers).map(|_| Mutex::new(DtwWorkspace::new())).collect();
    let costs: Vec<Mutex<f64>> = pairs.iter().map(|_| Mutex::new(0.0)).collect();
    let r: Result<(), DtwError> = dynamic(workers, &order, |w, p| {
        let (i, j) = pairs[p];
        let c = lock(&spaces[w]).cost(seqs[i], seqs[j], dims, band)?;
        *lock(&costs[p]) = c;
        Ok(())
    });
    // Every sequence was checked, so DTW cannot fail; if it somehow did,
    // falling back to the first sequence is still a valid initialisation.
    if r.is_err() {
        return 0;
    }
    let mut sums = vec![0.0; k];
    for (p, &(i, j)) in pairs.iter().enumerate() {
        let c = *lock(&costs[p]);
        sums[i] += c;
        sums[j] += c;
    }
    let mut best = 0;
    for (i, &s) in sums.iter().enumerate() {
        if s < sums[best] {
            best = i;
        }
    }
    best
}

fn check_all(seqs: &[&[f64]], dims: usize) -> Result<Vec<usize>, DbaError> {
    if seqs.is_empty() {
        return Err(DbaError::NoSequences);
    }
    seqs.iter()
        .enumerate()
        .map(|(index, s)| {
            if dims == 0 {
                return Err(DbaError::Sequence { index, source: DtwError::ZeroDims });
            }
            dtw::check("a", s, dims).map_err(|source| DbaError::Sequence { index, source })
        })
        .collect()
}

/// DTW Barycenter Averaging (Petitjean, Ketterlin & Gançarski 2011): the
/// average of `seqs` (each row-major with `dims` values per sample) under DTW.
///
/// Every iteration aligns all sequences to the current average in parallel
/// (rayon, longest first, one [`DtwWorkspace`] per worker, kept across
/// iterations), then — in sequence order, so the result does not depend on
/// the thread count — moves each average sample to the mean of all samples
/// aligned to it.
///
/// ```
/// use alfd_learners::dba::{dba, DbaOptions};
/// // three 1-D copies of a ramp, held at different places
/// let a = [0.0, 1.0, 2.0, 3.0];
/// let b = [0.0, 0.0, 1.0, 2.0, 3.0];
/// let c = [0.0, 1.0, 2.0, 3.0, 3.0];
/// let r = dba(&[&a, &b, &c], 1, &DbaOptions::default()).unwrap();
/// assert_eq!(r.average, vec![0.0, 1.0, 2.0, 3.0]);
/// assert_eq!(r.costs.last(), Some(&0.0));
/// ```
///
/// # Errors
/// [`DbaError::NoSequences`], [`DbaError::Sequence`] for an empty, ragged or
/// non-finite sequence (or `dims = 0`), [`DbaError::BadTolerance`]; a bad
/// band fraction is reported as [`DbaError::Sequence`] of sequence 0.
pub fn dba(seqs: &[&[f64]], dims: usize, opts: &DbaOptions) -> Result<DbaResult, DbaError> {
    let lens = check_all(seqs, dims)?;
    if !(opts.tolerance >= 0.0 && opts.tolerance.is_finite()) {
        return Err(DbaError::BadTolerance { value: opts.tolerance });
    }
    if let Band::Fraction(f) = opts.band
        && !(f >= 0.0 && f.is_finite())
    {
        return Err(DbaError::Sequence { index: 0, source: DtwError::BadBand { value: f } });
    }
    let init_index = match opts.init {
        DbaInit::First => 0,
        DbaInit::Longest => {
            let mut best = 0;
            for (i, &n) in lens.iter().enumerate() {
                if n > lens[best] {
                    best = i;
                }
            }
            best
        }
        DbaInit::Medoid => medoid_checked(seqs, &lens, dims, opts.band),
    };
    let mut average = seqs[init_index].to_vec();
    let len = lens[init_index];

    let k = seqs.len();
    let workers = rayon::current_num_threads().clamp(1, k);
    let spaces: Vec<Mutex<DtwWorkspace>> = (0..workers).map(|_| Mutex::new(DtwWorkspace::new())).collect();
    let slots: Vec<Mutex<Slot>> = (0..k).map(|_| Mutex::new(Slot::default())).collect();
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(lens[i]));
    let mut sums = vec![0.0; len * dims];
    let mut counts = vec![0usize; len];
    let mut costs = Vec::with_capacity(opts.max_iter);
    let mut converged = false;

    for _ in 0..opts.max_iter {
        let avg = &average;
        dynamic(workers, &order, |w, i| {
            let mut slot = lock(&slots[i]);
            let slot = &mut *slot;
            slot.cost = lock(&spaces[w])
                .align(avg, seqs[i], dims, opts.band, &mut slot.path)
                .map_err(|source| DbaError::Sequence { index: i, source })?;
            Ok(())
        })?;
        sums.fill(0.0);
        counts.fill(0);
        let mut total = 0.0;
        for (slot, seq) in slots.iter().zip(seqs) {
            let slot = lock(slot);
            total += slot.cost;
            for &(i, j) in &slot.path {
                let acc = &mut sums[i * dims..(i + 1) * dims];
                for (s, x) in acc.iter_mut().zip(&seq[j * dims..(j + 1) * dims]) {
                    *s += x;
                }
                counts[i] += 1;
            }
        }
        // Every average sample is on every path, so counts are >= 1.
        for ((row, acc), &c) in average.chunks_exact_mut(dims).zip(sums.chunks_exact(dims)).zip(&counts) {
            let inv = 1.0 / c as f64;
            for (x, s) in row.iter_mut().zip(acc) {
                *x = s * inv;
            }
        }
        let prev = costs.last().copied();
        costs.push(total);
        if let Some(prev) = prev
            && opts.tolerance > 0.0
            && prev - total <= opts.tolerance * prev
        {
            converged = true;
            break;
        }
    }
    let positions = if costs.is_empty() { (0..len).map(|i| i as f64).collect() } else { mean_positions(&slots, len) };
    Ok(DbaResult { average, len, init_index, iterations: costs.len(), costs, converged, positions })
}

/// [`DbaResult::positions`] from the last alignments (called after at least
/// one iteration, which filled every slot; every average sample is on every
/// path, so no count is 0).
fn mean_positions(slots: &[Mutex<Slot>], len: usize) -> Vec<f64> {
    let mut positions = vec![0.0; len];
    let mut sums = vec![0.0; len];
    let mut counts = vec![0usize; len];
    for slot in slots {
        sums.fill(0.0);
        counts.fill(0);
        for &(i, j) in &lock(slot).path {
            sums[i] += j as f64;
            counts[i] += 1;
        }
        for ((p, s), &c) in positions.iter_mut().zip(&sums).zip(&counts) {
            *p += s / c.max(1) as f64;
        }
    }
    let inv = 1.0 / slots.len().max(1) as f64;
    positions.iter_mut().for_each(|p| *p *= inv);
    positions
}
