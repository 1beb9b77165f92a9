//! Task-space checks shared by the teacher's label answers and the
//! evaluator's success metric.
//!
//! * **Key states, in order**: key state `k` is reached when some sample
//!   `i`, at or after the sample that reached key state `k − 1`, starts a run
//!   of samples lasting at least `hold_s` that all lie within `tol` (m) of its
//!   position. The earliest such `i` is taken (greedy earliest matching finds
//!   an ordered matching whenever one exists). Order matters because
//!   different key states share positions (approach and retract).
//! * **Ink** (writing): a sample leaves ink when it is at most
//!   `WritingSurface::contact_m` above the page. *Stray ink* is the largest
//!   distance from an executed ink sample to the nearest ideal ink sample;
//!   *missing ink* the largest distance from an ideal ink sample to the
//!   nearest executed one (one-sided Hausdorff distances, m).

use alfd_skill::{KeyState, WritingSurface};

fn d2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// For each key state in order, the sample index that reached it, or `None`
/// from the first key state that was not reached on. `t` are the sample
/// times (s) of `ee`.
pub fn reach_in_order(ee: &[[f64; 3]], t: &[f64], keys: &[KeyState], tol: f64) -> Vec<Option<usize>> {
    let tol2 = tol * tol;
    let mut from = 0;
    let mut out = Vec::with_capacity(keys.len());
    let mut lost = false;
    for k in keys {
        if lost {
            out.push(None);
            continue;
        }
        let found = (from..ee.len()).find(|&i| {
            if d2(ee[i], k.position) > tol2 {
                return false;
            }
            let mut j = i;
            while t[j] - t[i] < k.hold_s {
                j += 1;
                if j >= ee.len() || d2(ee[j], k.position) > tol2 {
                    return false;
                }
            }
            true
        });
        match found {
            Some(i) => {
                from = i;
                out.push(Some(i));
            }
            None => {
                lost = true;
                out.push(None);
            }
        }
    }
    out
}

/// The ink samples of an end-effector path, in page coordinates `(u, v)`,
/// split into strokes where the pen lifts.
pub fn ink_strokes(ee: &[[f64; 3]], surface: &WritingSurface) -> Vec<Vec<[f64; 2]>> {
    let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut down = false;
    for &p in ee {
        let q = surface.to_page(p);
        if surface.inks(q[2]) {
            if !down {
                out.push(Vec::new());
            }
            if let Some(s) = out.last_mut() {
                s.push([q[0], q[1]]);
            }
            down = true;
        } else {
            down = false;
        }
    }
    out
}

/// The largest distance (m) from a point of `a` to the nearest point of `b`
/// (0 when `a` is empty, infinite when only `b` is).
pub fn directed_hausdorff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let mut worst: f64 = 0.0;
    for p in a {
        let near = b.iter().map(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).fold(f64::INFINITY, f64::min);
        worst = worst.max(near.sqrt());
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(name: &str, p: [f64; 3], hold_s: f64) -> KeyState {
        KeyState { name: name.into(), t_s: 0.0, position: p, hold_s }
    }

    #[test]
    fn order_and_holds_are_enforced() {
        // Path: A, B, A at 10 Hz with a 0.3 s stay at B.
        let ee = [[0.0; 3], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0; 3]];
        let t: Vec<f64> = (0..6).map(|i| i as f64 * 0.1).collect();
        let a = [0.0; 3];
        let b = [1.0, 0.0, 0.0];
        let m = reach_in_order(&ee, &t, &[key("a", a, 0.0), key("b", b, 0.3), key("a2", a, 0.0)], 0.01);
        assert_eq!(m, vec![Some(0), Some(1), Some(5)]);
        // A 0.5 s hold at B is not there; later key states are then lost too.
        let m = reach_in_order(&ee, &t, &[key("b", b, 0.5), key("a", a, 0.0)], 0.01);
        assert_eq!(m, vec![None, None]);
        // B then A then B: the second B never comes.
        let m = reach_in_order(&ee, &t, &[key("b", b, 0.0), key("a", a, 0.0), key("b2", b, 0.0)], 0.01);
        assert_eq!(m, vec![Some(1), Some(5), None]);
    }

    #[test]
    fn ink_splits_at_pen_lifts_and_hausdorff_is_directed() {
        let s = WritingSurface { origin: [0.0; 3], u: [1.0, 0.0, 0.0], v: [0.0, 1.0, 0.0], contact_m: 0.001 };
        let ee = [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.01, 0.0, 0.02], [0.02, 0.0, 0.0]];
        let ink = ink_strokes(&ee, &s);
        assert_eq!(ink, vec![vec![[0.0, 0.0], [0.01, 0.0]], vec![[0.02, 0.0]]]);
        let a = [[0.0, 0.0]];
        let b = [[0.0, 0.0], [0.0, 0.3]];
        assert_eq!(directed_hausdorff(&a, &b), 0.0);
        assert!((directed_hausdorff(&b, &a) - 0.3).abs() < 1e-12);
    }
}
