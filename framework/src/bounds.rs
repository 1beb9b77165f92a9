//! Resource bounds, checked when a config is validated: no count can make a
//! run abort on a failed allocation or never finish.
//!
//! Every count of the experiment table has a documented maximum
//! ([`TOP_LEVEL`]); every integer parameter of a plugin has one, declared
//! with `#[max = N]` in its [`params!`](crate::params!) declaration and
//! listed in [`ParamDocs::MAXIMA`](crate::params::ParamDocs::MAXIMA) (a
//! registry test sets every integer key far beyond it and expects the key in
//! the error). Besides the single counts, the work of a whole run
//! is estimated ([`RunEstimate`]: answered queries and learner fits) and
//! bounded, and plugins whose memory grows with a product of their params
//! check it against the machine ([`check_memory`], total memory from
//! `/proc/meminfo`). Each error names the key, the value or estimate and the
//! bound. The maxima lie far above every shipped config at every scale.

use crate::config::{DesignConfig, ExperimentConfig};
use crate::error::{ConfigError, ParamError};

/// Most worker threads (`threads`); 0 means one per core.
pub const MAX_THREADS: usize = 1024;
/// Most repetitions of an experiment.
pub const MAX_REPETITIONS: usize = 10_000;
/// Most active rounds of an arm.
pub const MAX_ROUNDS: usize = 10_000;
/// Most queries per round of an arm.
pub const MAX_BATCH: usize = 10_000;
/// Most examples in a seed set, a `seed_from` prefix, the augment pool or
/// base subset, or one size of the subsets design.
pub const MAX_SET_SIZE: usize = 100_000;
/// Most random subsets per size of the subsets design, and most sizes.
pub const MAX_SUBSETS: usize = 10_000;
/// Most queries one arm may be limited to (`max_queries`; 0 = no limit).
pub const MAX_ARM_QUERIES: usize = 100_000_000;
/// Most answered queries a whole run may ask for (all repetitions and arms).
pub const MAX_RUN_QUERIES: u64 = 10_000_000;
/// Most learner fits a whole run may need (all repetitions, arms and rounds
/// or subsets).
pub const MAX_RUN_FITS: u64 = 10_000_000;

/// The documented maxima of the experiment table's counts: `(key, maximum,
/// what)`, for the guide and `alfd plugins`.
pub const TOP_LEVEL: &[(&str, u64, &str)] = &[
    ("threads", MAX_THREADS as u64, "worker threads (0 = one per core)"),
    ("repetitions", MAX_REPETITIONS as u64, "independent repetitions"),
    ("arms[i].rounds", MAX_ROUNDS as u64, "active rounds of an arm"),
    ("arms[i].batch", MAX_BATCH as u64, "queries per round"),
    ("arms[i].max_queries", MAX_ARM_QUERIES as u64, "query limit of an arm"),
    ("seed_set.size, arms[i].seed_set.size", MAX_SET_SIZE as u64, "seed-set examples"),
    ("arms[i].seed_from.count", MAX_SET_SIZE as u64, "examples taken from another set"),
    ("design.sizes (each)", MAX_SET_SIZE as u64, "subset size"),
    ("design.sizes (how many), design.subsets", MAX_SUBSETS as u64, "sizes, and subsets per size"),
    ("design.pool_size, design.base_size", MAX_SET_SIZE as u64, "augment pool and base subset"),
    (
        "design.missions, design.evaluate_every",
        MAX_SET_SIZE as u64,
        "missions of the stream design, and missions between evaluations",
    ),
    ("output.map_repetitions", MAX_REPETITIONS as u64, "repetitions with maps"),
    (
        "repetitions x sum over arms of (seed set + rounds x batch)",
        MAX_RUN_QUERIES,
        "answered queries of the whole run (estimate)",
    ),
    (
        "repetitions x sum over arms of (rounds + 1, or sizes x subsets)",
        MAX_RUN_FITS,
        "learner fits of the whole run (estimate)",
    ),
];

/// The machine's total memory in bytes (`MemTotal` of `/proc/meminfo`), or
/// `None` where it cannot be read (then only the fixed maxima apply).
pub fn total_memory_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_meminfo(&text)
}

fn parse_meminfo(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let mut words = line.split_whitespace().skip(1);
    let n: u64 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") | None => n.checked_mul(1024),
        _ => None,
    }
}

/// Checks that an estimate of `bytes` (what `estimate` describes, e.g.
/// `"rows x cols x 30 bands x 4 bytes"`) fits in the machine's memory;
/// `field` is the parameter the error names.
pub fn check_memory(field: &str, value: impl std::fmt::Display, bytes: u64, estimate: &str) -> Result<(), ParamError> {
    check_memory_against(field, value, bytes, estimate, total_memory_bytes())
}

fn check_memory_against(
    field: &str,
    value: impl std::fmt::Display,
    bytes: u64,
    estimate: &str,
    total: Option<u64>,
) -> Result<(), ParamError> {
    match total {
        Some(total) if bytes > total => Err(ParamError::new(
            field,
            value,
            format!(
                "small enough to fit in memory: {estimate} = {} needs more than this machine's {}",
                fmt_bytes(bytes),
                fmt_bytes(total)
            ),
        )),
        _ => Ok(()),
    }
}

/// Bytes in binary units for messages (`3.5 GiB`).
pub fn fmt_bytes(b: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 { format!("{b} B") } else { format!("{v:.1} {}", UNITS[u]) }
}

/// The work of a whole run, estimated from the experiment table before
/// anything runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunEstimate {
    /// Answered queries (demonstrations, labels, …), all repetitions and arms.
    pub queries: u64,
    /// Learner fits, all repetitions and arms.
    pub fits: u64,
}

impl RunEstimate {
    /// The estimate of `cfg`: each arm asks its seed set (or `seed_from`
    /// prefix) and `rounds x batch` queries (at most `max_queries`) per
    /// repetition, the augment design's pool once; each arm fits once per
    /// round and once before round 1, the subsets design once per size and
    /// subset besides.
    pub fn of(cfg: &ExperimentConfig) -> Self {
        let reps = cfg.repetitions as u64;
        let (shared_seed, pool) = match &cfg.design {
            DesignConfig::Augment(d) => (d.base_size as u64, d.pool_size as u64),
            _ => (cfg.seed_set.size as u64, 0),
        };
        let per_fit_design = match &cfg.design {
            DesignConfig::Subsets(d) => (d.sizes.len() as u64).saturating_mul(d.subsets as u64),
            _ => 0,
        };
        let mut queries = 0u64;
        let mut fits = 0u64;
        for a in &cfg.arms {
            let seed = match (&a.seed_set, &a.seed_from) {
                (_, Some(f)) => f.count as u64,
                (Some(s), None) => s.size as u64,
                (None, None) => shared_seed,
            };
            // the stream design asks at most one query per mission and fits after each answer
            let (asked_after, fits_after) = match &cfg.design {
                DesignConfig::Stream(d) => (d.missions as u64, d.missions as u64),
                _ => ((a.rounds as u64).saturating_mul(a.batch as u64), a.rounds as u64),
            };
            let mut asked = seed.saturating_add(asked_after);
            if a.max_queries > 0 {
                asked = asked.min(a.max_queries as u64);
            }
            queries = queries.saturating_add(asked);
            fits = fits.saturating_add(fits_after + 1).saturating_add(per_fit_design);
        }
        Self { queries: queries.saturating_mul(reps).saturating_add(pool), fits: fits.saturating_mul(reps) }
    }
}

/// Checks every count of the experiment table against its maximum
/// ([`TOP_LEVEL`]) and the run's estimated work against [`MAX_RUN_QUERIES`]
/// and [`MAX_RUN_FITS`]. Plugin tables are checked by the registry.
pub fn check_experiment(cfg: &ExperimentConfig) -> Result<(), ConfigError> {
    let at_most = |key: String, value: usize, max: usize| {
        if value <= max {
            Ok(())
        } else {
            Err(ConfigError::InvalidValue { key, value: value.to_string(), allowed: format!("at most {max}") })
        }
    };
    at_most("threads".into(), cfg.threads, MAX_THREADS)?;
    at_most("repetitions".into(), cfg.repetitions, MAX_REPETITIONS)?;
    at_most("seed_set.size".into(), cfg.seed_set.size, MAX_SET_SIZE)?;
    at_most("output.map_repetitions".into(), cfg.output.map_repetitions, MAX_REPETITIONS)?;
    let shared_seed = match &cfg.design {
        DesignConfig::Augment(d) => d.base_size,
        _ => cfg.seed_set.size,
    };
    for (i, a) in cfg.arms.iter().enumerate() {
        // issue 15: an arm without a single example learns nothing, and in
        // the skill domain its rows held only `duration_s` and `queries`
        let seed = a.seed_set.as_ref().map_or(shared_seed, |s| s.size);
        let stream = matches!(cfg.design, DesignConfig::Stream(_));
        if a.rounds == 0 && a.seed_from.is_none() && seed == 0 && !stream {
            let key = if a.seed_set.is_some() { format!("arms[{i}].seed_set.size") } else { "seed_set.size".into() };
            return Err(ConfigError::InvalidValue {
                key,
                value: "0".into(),
                allowed: format!(
                    "at least 1 when arms[{i}].rounds = 0: arm \"{}\" would ask nothing and learn nothing",
                    a.name
                ),
            });
        }
        at_most(format!("arms[{i}].rounds"), a.rounds, MAX_ROUNDS)?;
        at_most(format!("arms[{i}].batch"), a.batch, MAX_BATCH)?;
        at_most(format!("arms[{i}].max_queries"), a.max_queries, MAX_ARM_QUERIES)?;
        if let Some(s) = &a.seed_set {
            at_most(format!("arms[{i}].seed_set.size"), s.size, MAX_SET_SIZE)?;
        }
        if let Some(f) = &a.seed_from {
            at_most(format!("arms[{i}].seed_from.count"), f.count, MAX_SET_SIZE)?;
        }
    }
    match &cfg.design {
        DesignConfig::Subsets(d) => {
            at_most("design.subsets".into(), d.subsets, MAX_SUBSETS)?;
            if d.sizes.len() > MAX_SUBSETS {
                return Err(ConfigError::InvalidValue {
                    key: "design.sizes".into(),
                    value: format!("{} sizes", d.sizes.len()),
                    allowed: format!("at most {MAX_SUBSETS} sizes"),
                });
            }
            for (j, &s) in d.sizes.iter().enumerate() {
                at_most(format!("design.sizes[{j}]"), s, MAX_SET_SIZE)?;
            }
        }
        DesignConfig::Augment(d) => {
            at_most("design.pool_size".into(), d.pool_size, MAX_SET_SIZE)?;
            at_most("design.base_size".into(), d.base_size, MAX_SET_SIZE)?;
        }
        DesignConfig::Stream(d) => {
            at_most("design.missions".into(), d.missions, MAX_SET_SIZE)?;
            at_most("design.evaluate_every".into(), d.evaluate_every, MAX_SET_SIZE)?;
        }
        DesignConfig::Sequential {} => {}
    }
    let e = RunEstimate::of(cfg);
    if e.queries > MAX_RUN_QUERIES {
        return Err(ConfigError::InvalidValue {
            key: "repetitions, arms[i].rounds, arms[i].batch, seed sets".into(),
            value: format!("an estimated {} answered queries", e.queries),
            allowed: format!(
                "at most {MAX_RUN_QUERIES} queries per run (repetitions x sum over arms of (seed set + rounds x batch))"
            ),
        });
    }
    if e.fits > MAX_RUN_FITS {
        return Err(ConfigError::InvalidValue {
            key: "repetitions, arms[i].rounds, design.sizes, design.subsets".into(),
            value: format!("an estimated {} learner fits", e.fits),
            allowed: format!(
                "at most {MAX_RUN_FITS} fits per run (repetitions x sum over arms of (rounds + 1, plus sizes x subsets))"
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = "seed = 1\n[[arms]]\nname = \"a\"\nrounds = 2\nbatch = 3\n";

    fn key_of_error(set: &[&str]) -> String {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        match ExperimentConfig::parse(BASE, "t.toml", &set) {
            Err(ConfigError::InvalidValue { key, .. }) => key,
            other => panic!("{set:?}: {other:?}"),
        }
    }

    #[test]
    fn issue_15_huge_batch_is_a_config_error() {
        assert_eq!(key_of_error(&["arms[0].batch=1000000000000"]), "arms[0].batch");
        assert!(ExperimentConfig::parse(BASE, "t.toml", &["arms[0].batch=10000".into()]).is_ok());
    }

    #[test]
    fn issue_15_huge_seed_sets_are_config_errors() {
        assert_eq!(key_of_error(&["seed_set.size=1000000000"]), "seed_set.size");
        assert_eq!(key_of_error(&["arms[0].seed_set.size=1000000000000"]), "arms[0].seed_set.size");
        assert_eq!(
            key_of_error(&["arms[0].seed_from.count=1000000000", "arms[0].seed_from.file=\"x\""]),
            "arms[0].seed_from.count"
        );
    }

    #[test]
    fn issue_15_unbounded_counts_are_config_errors() {
        assert_eq!(key_of_error(&["repetitions=1000000000000"]), "repetitions");
        assert_eq!(key_of_error(&["arms[0].rounds=1000000000"]), "arms[0].rounds");
        assert_eq!(key_of_error(&["threads=100000"]), "threads");
        assert_eq!(key_of_error(&["arms[0].max_queries=1000000000000"]), "arms[0].max_queries");
        assert_eq!(key_of_error(&["output.map_repetitions=1000000000000"]), "output.map_repetitions");
        let subsets = "design={kind=\"subsets\", sizes=[1, 1000000000], subsets=2}";
        assert_eq!(key_of_error(&[subsets]), "design.sizes[1]");
        assert_eq!(key_of_error(&["design={kind=\"subsets\", sizes=[1], subsets=100000000}"]), "design.subsets");
        let augment = "design={kind=\"augment\", pool_size=1000000000, base_size=3}";
        assert_eq!(key_of_error(&[augment]), "design.pool_size");
        let ask = "arms[0].ask=\"always\"";
        let missions = "design={kind=\"stream\", missions=1000000000}";
        assert_eq!(key_of_error(&[missions, ask]), "design.missions");
        let every = "design={kind=\"stream\", missions=10, evaluate_every=1000000000}";
        assert_eq!(key_of_error(&[every, ask]), "design.evaluate_every");
        assert!(ExperimentConfig::parse(BASE, "t.toml", &["threads=1024".into(), "repetitions=10000".into()]).is_ok());
    }

    #[test]
    fn issue_15_arm_that_asks_nothing_is_a_config_error() {
        assert_eq!(key_of_error(&["arms[0].rounds=0"]), "seed_set.size");
        assert_eq!(key_of_error(&["arms[0].rounds=0", "arms[0].seed_set.size=0"]), "arms[0].seed_set.size");
        let ok = |set: &[&str]| {
            let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
            ExperimentConfig::parse(BASE, "t.toml", &set).is_ok()
        };
        assert!(ok(&["arms[0].rounds=0", "seed_set.size=1"]));
        assert!(ok(&["seed_set.size=0"]), "rounds ask");
    }

    #[test]
    fn issue_15_run_work_is_estimated_and_bounded() {
        // every count within its maximum, their product far beyond the run's
        let set = ["repetitions=10000", "arms[0].rounds=10000", "arms[0].batch=10"];
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        match ExperimentConfig::parse(BASE, "t.toml", &set) {
            Err(ConfigError::InvalidValue { key, value, allowed }) => {
                assert!(key.contains("arms[i].batch"), "{key}");
                assert_eq!(value, "an estimated 1000000000 answered queries");
                assert!(allowed.contains("at most 10000000 queries"), "{allowed}");
            }
            other => panic!("{other:?}"),
        }
        let c = ExperimentConfig::parse(BASE, "t.toml", &[]).unwrap();
        assert_eq!(RunEstimate::of(&c), RunEstimate { queries: 6, fits: 3 });
        // max_queries caps an arm's queries
        let c = ExperimentConfig::parse(BASE, "t.toml", &["arms[0].max_queries=4".into(), "seed_set.size=2".into()])
            .unwrap();
        assert_eq!(RunEstimate::of(&c).queries, 4);
    }

    #[test]
    fn meminfo_is_read_in_bytes() {
        let text = "MemTotal:       24576000 kB\nMemFree:         1000 kB\n";
        assert_eq!(parse_meminfo(text), Some(24_576_000 * 1024));
        assert_eq!(parse_meminfo("MemFree: 3 kB\n"), None);
        assert_eq!(parse_meminfo("MemTotal: many kB\n"), None);
    }

    #[test]
    fn memory_estimate_names_the_field_and_the_bytes() {
        let e = check_memory_against("size", 9000, 5 << 30, "rows x cols x 64 bytes", Some(4 << 30)).unwrap_err();
        assert_eq!(e.field, "size");
        assert_eq!(e.value, "9000");
        assert!(e.allowed.contains("rows x cols x 64 bytes = 5.0 GiB"), "{}", e.allowed);
        assert!(e.allowed.contains("4.0 GiB"), "{}", e.allowed);
        assert!(check_memory_against("size", 9000, 3 << 30, "x", Some(4 << 30)).is_ok());
        assert!(check_memory_against("size", 9000, u64::MAX, "x", None).is_ok(), "unknown memory: no check");
    }

    #[test]
    fn bytes_print_in_binary_units() {
        assert_eq!(fmt_bytes(512), "512 B");
        assert_eq!(fmt_bytes(3 << 29), "1.5 GiB");
    }
}
