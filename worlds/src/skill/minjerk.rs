//! Minimum-jerk task-space paths (Flash & Hogan 1985, J. Neurosci. 5(7)):
//! between two rest states the jerk-optimal profile is
//! `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`, `τ = t / T`, with zero velocity and
//! acceleration at both ends. A path is a sequence of [`Piece`]s: straight
//! moves, holds (dwells) and polylines traversed by arc length with one
//! minimum-jerk profile (a smooth run of a pen stroke).

/// The minimum-jerk profile `s(τ)` for `τ ∈ [0, 1]` (clamped outside).
pub fn profile(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// `ds/dτ`.
pub fn profile_velocity(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    30.0 * t * t * (1.0 - t) * (1.0 - t)
}

/// `d²s/dτ²`.
pub fn profile_acceleration(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    60.0 * t * (1.0 - t) * (1.0 - 2.0 * t)
}

/// One piece of a task-space path.
#[derive(Debug, Clone, PartialEq)]
pub enum Piece {
    /// Straight minimum-jerk move from the previous point to `to`.
    Move {
        /// End point (m).
        to: [f64; 3],
        /// Duration (s), > 0.
        duration_s: f64,
    },
    /// Stay at the previous point.
    Hold {
        /// Duration (s), > 0.
        duration_s: f64,
    },
    /// Through `points` (the first continues from the previous point), one
    /// minimum-jerk profile over the whole arc length.
    Polyline {
        /// Vertices after the start (m).
        points: Vec<[f64; 3]>,
        /// Duration (s), > 0.
        duration_s: f64,
    },
}

impl Piece {
    /// Duration (s).
    pub fn duration_s(&self) -> f64 {
        match self {
            Piece::Move { duration_s, .. } | Piece::Hold { duration_s } | Piece::Polyline { duration_s, .. } => {
                *duration_s
            }
        }
    }
    /// Where the piece ends, starting from `from`.
    pub fn end(&self, from: [f64; 3]) -> [f64; 3] {
        match self {
            Piece::Move { to, .. } => *to,
            Piece::Hold { .. } => from,
            Piece::Polyline { points, .. } => points.last().copied().unwrap_or(from),
        }
    }
    /// Position at time `t` (s) into the piece, starting from `from`.
    pub fn at(&self, from: [f64; 3], t: f64) -> [f64; 3] {
        let tau = if self.duration_s() > 0.0 { t / self.duration_s() } else { 1.0 };
        let s = profile(tau);
        match self {
            Piece::Move { to, .. } => lerp(from, *to, s),
            Piece::Hold { .. } => from,
            Piece::Polyline { points, .. } => {
                let mut verts = Vec::with_capacity(points.len() + 1);
                verts.push(from);
                verts.extend_from_slice(points);
                let lens: Vec<f64> = verts.windows(2).map(|w| dist(w[0], w[1])).collect();
                let total: f64 = lens.iter().sum();
                if total <= 0.0 {
                    return self.end(from);
                }
                let mut left = s * total;
                for (i, &l) in lens.iter().enumerate() {
                    if left <= l || i + 1 == lens.len() {
                        return lerp(verts[i], verts[i + 1], if l > 0.0 { (left / l).min(1.0) } else { 1.0 });
                    }
                    left -= l;
                }
                self.end(from)
            }
        }
    }
}

fn lerp(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    std::array::from_fn(|i| a[i] + s * (b[i] - a[i]))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// A whole task-space path: a start point and pieces.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// Start point (m).
    pub start: [f64; 3],
    /// The pieces, in order.
    pub pieces: Vec<Piece>,
}

impl Path {
    /// Total duration (s).
    pub fn duration_s(&self) -> f64 {
        self.pieces.iter().map(Piece::duration_s).sum()
    }

    /// The point reached at the end of each piece, with the time (s) it is reached.
    pub fn piece_ends(&self) -> Vec<(f64, [f64; 3])> {
        let (mut t, mut p) = (0.0, self.start);
        self.pieces
            .iter()
            .map(|pc| {
                t += pc.duration_s();
                p = pc.end(p);
                (t, p)
            })
            .collect()
    }

    /// Position at time `t` (s); held at the ends outside `[0, duration]`.
    pub fn at(&self, t: f64) -> [f64; 3] {
        let (mut t0, mut from) = (0.0, self.start);
        for pc in &self.pieces {
            let d = pc.duration_s();
            if t <= t0 + d {
                return pc.at(from, (t - t0).max(0.0));
            }
            t0 += d;
            from = pc.end(from);
        }
        from
    }

    /// Samples at `rate_hz` from 0 to the duration: times and points. The
    /// last sample is the path's end (the final interval may be shorter).
    pub fn sample(&self, rate_hz: f64) -> (Vec<f64>, Vec<[f64; 3]>) {
        let dur = self.duration_s();
        // Enough samples that no interval exceeds 1 / rate_hz.
        let n = (dur * rate_hz - 1e-9).ceil().max(1.0) as usize;
        let mut t: Vec<f64> = (0..=n).map(|i| (i as f64 / rate_hz).min(dur)).collect();
        if let Some(last) = t.last_mut() {
            *last = dur;
        }
        t.dedup();
        let p = t.iter().map(|&ti| self.at(ti)).collect();
        (t, p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_has_rest_ends() {
        assert_eq!(profile(0.0), 0.0);
        assert_eq!(profile(1.0), 1.0);
        for tau in [0.0, 1.0] {
            assert!(profile_velocity(tau).abs() < 1e-12);
            assert!(profile_acceleration(tau).abs() < 1e-12);
        }
        // Derivatives agree with finite differences in the middle.
        let h = 1e-5;
        let fd = (profile(0.3 + h) - profile(0.3 - h)) / (2.0 * h);
        assert!((fd - profile_velocity(0.3)).abs() < 1e-6);
        let fdd = (profile_velocity(0.3 + h) - profile_velocity(0.3 - h)) / (2.0 * h);
        assert!((fdd - profile_acceleration(0.3)).abs() < 1e-5);
        assert!((profile(0.5) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn sampled_move_starts_and_ends_at_rest() {
        let path = Path { start: [0.0, 0.0, 0.0], pieces: vec![Piece::Move { to: [0.3, -0.1, 0.2], duration_s: 1.5 }] };
        let (t, p) = path.sample(100.0);
        assert_eq!(t.len(), 151);
        assert_eq!(p[0], [0.0, 0.0, 0.0]);
        assert_eq!(*p.last().unwrap(), [0.3, -0.1, 0.2]);
        // Numerical velocity and acceleration near the ends are ~0 (they
        // grow as τ² and τ), mid-way they are not.
        let dt = 0.01;
        let v = |i: usize| dist(p[i + 1], p[i]) / dt;
        assert!(v(0) < 1e-3 && v(149) < 1e-3 && v(75) > 0.2);
        // Acceleration grows linearly from 0: one sample in it is ~60τ·D/T²
        // (0.07 m/s²) against a peak of 5.77·D/T² (0.95 m/s²) mid-way.
        let a = |i: usize| (v(i + 1) - v(i)) / dt;
        let peak = (0..149).map(|i| a(i).abs()).fold(0.0, f64::max);
        assert!(peak > 0.8, "{peak}");
        assert!(a(0).abs() < 0.1 * peak && a(148).abs() < 0.1 * peak);
    }

    #[test]
    fn holds_and_polylines_pass_through_vertices() {
        let path = Path {
            start: [0.0; 3],
            pieces: vec![
                Piece::Hold { duration_s: 0.5 },
                Piece::Polyline { points: vec![[0.1, 0.0, 0.0], [0.1, 0.1, 0.0]], duration_s: 2.0 },
            ],
        };
        assert_eq!(path.at(0.4), [0.0; 3]);
        // Halfway in time = halfway in arc length (symmetric profile) = the corner.
        let mid = path.at(1.5);
        assert!(dist(mid, [0.1, 0.0, 0.0]) < 1e-12, "{mid:?}");
        assert_eq!(path.at(9.0), [0.1, 0.1, 0.0]);
        assert_eq!(path.piece_ends(), vec![(0.5, [0.0; 3]), (2.5, [0.1, 0.1, 0.0])]);
    }
}
