//! The subsets design's job scheduler: jobs start in a chosen order, one per
//! thread at a time, and come back by index.

use crate::error::Error;
use rayon::prelude::*;

/// The order subset jobs `(arm, size index, size, draw)` are started in:
/// size by size, each size's draws in turn, each draw for every arm. So at
/// any moment the finished fits are whole sizes for every arm but for the
/// few in flight, and an interrupted run's `report --interim` (or a resumed
/// one) has paired comparisons from the smallest sizes up.
pub(crate) fn execution_order(jobs: &[(usize, usize, usize, usize)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&j| {
        let (a, k, _, r) = jobs[j];
        (k, r, a)
    });
    order
}

/// `f(j)` for every job `j` of `order` (a permutation of `0..order.len()`),
/// started in `order`'s order with one job per thread of the current pool at
/// a time (each job may use the pool itself); the results come back by job
/// index. After a job fails no other starts, and the error of the failed job
/// with the smallest index is returned.
pub(crate) fn run_in_order<T: Send>(
    order: &[usize],
    f: impl Fn(usize) -> Result<T, Error> + Sync,
) -> Result<Vec<T>, Error> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::Relaxed};
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let workers = rayon::current_num_threads().clamp(1, order.len().max(1));
    let finished: Vec<Vec<(usize, Result<T, Error>)>> = (0..workers)
        .into_par_iter()
        .with_max_len(1)
        .map(|_| {
            let mut mine = Vec::new();
            while !failed.load(Relaxed) {
                let Some(&j) = order.get(next.fetch_add(1, Relaxed)) else { break };
                let result = f(j);
                failed.fetch_or(result.is_err(), Relaxed);
                mine.push((j, result));
            }
            mine
        })
        .collect();
    let mut slots: Vec<Option<Result<T, Error>>> = (0..order.len()).map(|_| None).collect();
    for (j, result) in finished.into_iter().flatten() {
        slots[j] = Some(result);
    }
    let mut out = Vec::with_capacity(order.len());
    for slot in slots.into_iter().flatten() {
        out.push(slot?);
    }
    Ok(out)
}

/// `job(j, wait)` for every job of `order` in two passes, as a sharded
/// worker takes its units: first every job with `wait` false (`None`: the
/// unit is another process's), then, if `all`, the jobs that came back
/// `None` again with `wait` true (waiting for them). Results by job index;
/// without `all` the busy ones stay `None`.
pub(crate) fn free_then_busy<T: Send>(
    order: Vec<usize>,
    all: bool,
    job: impl Fn(usize, bool) -> Result<Option<T>, Error> + Sync,
) -> Result<Vec<Option<T>>, Error> {
    let mut rows = run_in_order(&order, |j| job(j, false))?;
    if all {
        let busy: Vec<usize> = order.into_iter().filter(|&j| rows[j].is_none()).collect();
        let second: Vec<usize> = (0..busy.len()).collect();
        for (x, later) in run_in_order(&second, |x| job(busy[x], true))?.into_iter().enumerate() {
            rows[busy[x]] = later;
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ConfigError;
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Two arms, sizes 5 and 10 with two draws each, listed arm by arm.
    const JOBS: [(usize, usize, usize, usize); 8] = [
        (0, 0, 5, 0),
        (0, 0, 5, 1),
        (0, 1, 10, 0),
        (0, 1, 10, 1),
        (1, 0, 5, 0),
        (1, 0, 5, 1),
        (1, 1, 10, 0),
        (1, 1, 10, 1),
    ];

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
    }

    #[test]
    fn subset_jobs_start_size_by_size_then_draw_then_arm() {
        let order: Vec<_> = execution_order(&JOBS).into_iter().map(|j| JOBS[j]).collect();
        assert_eq!(
            order,
            [
                (0, 0, 5, 0),
                (1, 0, 5, 0),
                (0, 0, 5, 1),
                (1, 0, 5, 1),
                (0, 1, 10, 0),
                (1, 1, 10, 0),
                (0, 1, 10, 1),
                (1, 1, 10, 1)
            ]
        );
    }

    #[test]
    fn jobs_run_in_the_given_order_and_come_back_by_index() {
        let order = execution_order(&JOBS);
        // one thread: started exactly in order
        let started = Mutex::new(Vec::new());
        let out = pool(1)
            .install(|| {
                run_in_order(&order, |j| {
                    started.lock().unwrap().push(j);
                    Ok(j * 10)
                })
            })
            .unwrap();
        assert_eq!(out, (0..8).map(|j| j * 10).collect::<Vec<_>>(), "results by job index");
        assert_eq!(started.into_inner().unwrap(), order);
        // three threads, each job using the pool as well: the same results,
        // never more jobs at a time than threads
        let in_flight = AtomicUsize::new(0);
        let peak = AtomicUsize::new(0);
        let out = pool(3)
            .install(|| {
                run_in_order(&order, |j| {
                    let now = in_flight.fetch_add(1, Ordering::SeqCst) + 1;
                    peak.fetch_max(now, Ordering::SeqCst);
                    let s: usize = (0..20_000usize).into_par_iter().map(|x| x % 7).sum();
                    assert_eq!(s, 59_997);
                    in_flight.fetch_sub(1, Ordering::SeqCst);
                    Ok(j * 10)
                })
            })
            .unwrap();
        assert_eq!(out, (0..8).map(|j| j * 10).collect::<Vec<_>>());
        assert!((1..=3).contains(&peak.load(Ordering::SeqCst)));
    }

    #[test]
    fn no_job_starts_after_a_failure_and_the_error_is_returned() {
        let order: Vec<usize> = (0..50).collect();
        let ran = AtomicUsize::new(0);
        let err = pool(2)
            .install(|| {
                run_in_order(&order, |j| {
                    ran.fetch_add(1, Ordering::SeqCst);
                    if j == 3 { Err(Error::Config(ConfigError::Usage(format!("job {j} failed")))) } else { Ok(j) }
                })
            })
            .unwrap_err();
        assert!(err.to_string().contains("job 3 failed"), "{err}");
        // jobs 0-3, and at most one more started by the other thread meanwhile
        assert!((4..=5).contains(&ran.load(Ordering::SeqCst)), "{} jobs ran", ran.load(Ordering::SeqCst));
        assert_eq!(pool(2).install(|| run_in_order::<usize>(&[], |_| unreachable!())).unwrap(), Vec::<usize>::new());
    }
}
