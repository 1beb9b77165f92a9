//! Planner benchmarks: one-to-all distance fields and single pairs with
//! early stop, on the peers' grids (`/work/shared/bench/peers/dump_data.py`)
//! when `ALFD_PEER_DATA=DIR` points at their `grid_<n>.f64` files, else on a
//! similar smooth random grid generated here.
//!
//! ```text
//! ALFD_PEER_DATA=DIR cargo bench -p alfd-learners --features bench --bench planner
//! ALFD_BENCH_SIZES=1024 cargo bench -p alfd-learners --features bench --bench planner -- one_to_all
//! ```
//!
//! Ids: `one_to_all/<planner>/<n>x<n>`, `pair/<planner>/<n>x<n>/{corner,center}`
//! with start (0, 0), corner goal (n-1, n-1), centre goal (n/2, n/2).
//! `<planner>` is `dijkstra` (bucket queue, bidirectional pairs),
//! `dijkstra-forward` (forward pairs with early stop), `dijkstra-radix`,
//! `dijkstra-binary`, `a-star` (bucket ring), `a-star-radix` or
//! `a-star-binary`; `one_to_all_into`
//! fills a reused field instead of returning a new one. Every result is checked:
//! against the peers' recorded goal costs with their data, else against the
//! reference `SimpleDijkstra`. Under `cargo test --benches` (no `--bench`
//! flag) a 256² grid is used so the check stays quick.
//!
//! `ALFD_BENCH_CLOCK=cpu` measures the benchmark thread's CPU time
//! (`/proc/thread-self/schedstat`, Linux) instead of wall time: on a shared,
//! overloaded machine it is far less noisy, but it is not what the peers
//! report, so ratios against them use the default wall clock.

use alfd_learners::planner::{
    AStarParams, AStarPlanner, DijkstraParams, DijkstraPlanner, PairSearch, QueueKind, unreached_field,
};
use alfd_nav::grid::{Cell, CostGrid, Shape};
use alfd_nav::planner::Planner;
use alfd_nav::test_utils::SimpleDijkstra;
use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{BenchmarkId, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

/// Goal costs the peers report for their grids (`check` in bench_grid.py /
/// grid_dijkstra.c output, 6 decimals): (n, corner, centre).
const PEER_CHECKS: &[(usize, f64, f64)] = &[(1024, 60617.886296, 29802.549001), (2048, 137031.4527, 73899.51606)];

/// A smooth random grid in [1, 100]: three octaves of bilinear value noise.
fn own_grid(n: usize) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20240601);
    let mut f = vec![0.0; n * n];
    for (cell, w) in [(4usize, 0.2), (16, 0.3), (64, 0.5)] {
        let m = n / cell + 2;
        let lattice: Vec<f64> = (0..m * m).map(|_| rng.gen_range(-1.0..1.0)).collect();
        for r in 0..n {
            let (y, ty) = (r / cell, (r % cell) as f64 / cell as f64);
            for c in 0..n {
                let (x, tx) = (c / cell, (c % cell) as f64 / cell as f64);
                let l = |yy: usize, xx: usize| lattice[yy * m + xx];
                let top = l(y, x) * (1.0 - tx) + l(y, x + 1) * tx;
                let bot = l(y + 1, x) * (1.0 - tx) + l(y + 1, x + 1) * tx;
                f[r * n + c] += w * (top * (1.0 - ty) + bot * ty);
            }
        }
    }
    let (lo, hi) = f.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    f.iter().map(|v| 1.0 + 99.0 * (v - lo) / (hi - lo)).collect()
}

struct Case {
    grid: CostGrid,
    corner: f64,
    center: f64,
    source: &'static str,
}

fn case(n: usize) -> Case {
    if let Ok(dir) = std::env::var("ALFD_PEER_DATA") {
        let path = std::path::Path::new(&dir).join(format!("grid_{n}.f64"));
        if let Ok(bytes) = std::fs::read(&path) {
            assert_eq!(bytes.len(), n * n * 8, "{}: expected {n}x{n} f64 values", path.display());
            let costs = bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect();
            let grid = CostGrid::new(Shape::new(n, n), costs).expect("peer grid costs are in [1, 100]");
            if let Some(&(_, corner, center)) = PEER_CHECKS.iter().find(|c| c.0 == n) {
                return Case { grid, corner, center, source: "peer data" };
            }
            return checked_case(n, grid, "peer data (no recorded check)");
        }
        eprintln!("planner bench: {} not found, generating a grid", path.display());
    }
    checked_case(n, CostGrid::new(Shape::new(n, n), own_grid(n)).expect("costs in [1, 100]"), "generated")
}

fn checked_case(n: usize, grid: CostGrid, source: &'static str) -> Case {
    let f = SimpleDijkstra.distances(&grid, Cell::new(0, 0));
    let (corner, center) =
        (f.cost_to(Cell::new(n as u32 - 1, n as u32 - 1)), f.cost_to(Cell::new(n as u32 / 2, n as u32 / 2)));
    Case { grid, corner, center, source }
}

fn assert_cost(what: &str, got: f64, want: f64) {
    // The peers print 6 decimals.
    assert!((got - want).abs() <= 1e-6 * want.max(1.0), "{what}: cost {got}, expected {want}");
}

fn sizes() -> Vec<usize> {
    let benching = std::env::args().any(|a| a == "--bench");
    match std::env::var("ALFD_BENCH_SIZES") {
        Ok(s) => s.split(',').filter_map(|x| x.trim().parse().ok()).collect(),
        Err(_) if benching => vec![1024, 2048],
        Err(_) => vec![256],
    }
}

fn planners() -> Vec<(&'static str, Box<dyn Planner>)> {
    let d = |q| {
        Box::new(DijkstraPlanner::new(DijkstraParams { queue: q, ..DijkstraParams::default() }).expect("valid params"))
            as Box<dyn Planner>
    };
    let forward = DijkstraParams { pair: PairSearch::Forward, ..DijkstraParams::default() };
    let a = |q| Box::new(AStarPlanner::new(AStarParams { queue: q }).expect("valid params")) as Box<dyn Planner>;
    vec![
        ("dijkstra", d(QueueKind::Bucket)),
        ("dijkstra-forward", Box::new(DijkstraPlanner::new(forward).expect("valid params"))),
        ("dijkstra-radix", d(QueueKind::Radix)),
        ("dijkstra-binary", d(QueueKind::Binary)),
        ("a-star", a(QueueKind::Bucket)),
        ("a-star-radix", a(QueueKind::Radix)),
        ("a-star-binary", a(QueueKind::Binary)),
    ]
}

/// On-CPU time of the calling thread in nanoseconds.
fn thread_cpu_ns() -> u64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").expect("Linux /proc/thread-self/schedstat");
    s.split_whitespace().next().and_then(|x| x.parse().ok()).expect("schedstat starts with the on-CPU ns")
}

/// Criterion measurement of thread CPU time (ns).
struct ThreadCpu;

impl Measurement for ThreadCpu {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, t0: u64) -> u64 {
        thread_cpu_ns() - t0
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &CpuFormatter
    }
}

struct CpuFormatter;

impl ValueFormatter for CpuFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (div, unit) = match typical {
            t if t < 1e3 => (1.0, "ns cpu"),
            t if t < 1e6 => (1e3, "µs cpu"),
            t if t < 1e9 => (1e6, "ms cpu"),
            _ => (1e9, "s cpu"),
        };
        values.iter_mut().for_each(|v| *v /= div);
        unit
    }
    fn scale_throughputs(&self, _: f64, t: &Throughput, values: &mut [f64]) -> &'static str {
        let n = match t {
            Throughput::Elements(n) | Throughput::Bytes(n) | Throughput::BytesDecimal(n) => *n as f64,
        };
        values.iter_mut().for_each(|v| *v = n / (*v * 1e-9));
        "elem/s cpu"
    }
    fn scale_for_machines(&self, _: &mut [f64]) -> &'static str {
        "ns"
    }
}

fn main() {
    if std::env::var("ALFD_BENCH_CLOCK").is_ok_and(|v| v == "cpu") {
        let mut c = Criterion::default().with_measurement(ThreadCpu).configure_from_args();
        bench_planner(&mut c);
        c.final_summary();
    } else {
        let mut c = Criterion::default().with_measurement(WallTime).configure_from_args();
        bench_planner(&mut c);
        c.final_summary();
    }
}

fn bench_planner<M: Measurement>(c: &mut Criterion<M>) {
    for n in sizes() {
        let case = case(n);
        eprintln!("planner bench: {n}x{n} grid from {}", case.source);
        let id = format!("{n}x{n}");
        let start = Cell::new(0, 0);
        let corner = Cell::new(n as u32 - 1, n as u32 - 1);
        let center = Cell::new(n as u32 / 2, n as u32 / 2);
        let g = &case.grid;
        g.padded_half(); // built once per grid, outside the timings
        let planners = planners();

        let mut group = c.benchmark_group("one_to_all");
        group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
        for (name, p) in planners.iter().filter(|(name, _)| name.starts_with("dijkstra") && *name != "dijkstra-forward")
        {
            let f = p.distances(g, start);
            assert_cost(name, f.cost_to(corner), case.corner);
            assert_cost(name, f.cost_to(center), case.center);
            assert_eq!(f.path_to(corner).map(|path| path.len() > n), Some(true));
            group.bench_function(BenchmarkId::new(*name, &id), |b| b.iter(|| black_box(p.distances(g, start))));
        }
        group.finish();

        let mut group = c.benchmark_group("one_to_all_into");
        group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
        let d = DijkstraPlanner::default();
        let mut field = unreached_field(g.shape(), start);
        d.distances_into(g, start, &mut field).expect("field has the grid's shape");
        assert_cost("into", field.cost_to(corner), case.corner);
        group.bench_function(BenchmarkId::new("dijkstra", &id), |b| {
            b.iter(|| d.distances_into(g, start, &mut field).expect("field has the grid's shape"))
        });
        group.finish();

        let mut group = c.benchmark_group("pair");
        group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
        for (goal_name, goal, want) in [("corner", corner, case.corner), ("center", center, case.center)] {
            for (name, p) in &planners {
                let plan = p.plan(g, start, goal).expect("inside the grid");
                assert_cost(name, plan.cost, want);
                assert_cost(name, g.path_cost(&plan.path), want);
                group.bench_function(BenchmarkId::new(*name, format!("{id}/{goal_name}")), |b| {
                    b.iter(|| black_box(p.plan(g, start, goal)))
                });
            }
        }
        group.finish();
    }
}
