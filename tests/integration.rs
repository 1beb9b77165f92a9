//! Integration tests of the `alfd` binary and of small whole experiments,
//! built as one test binary. Each module holds one kind of test:

#![allow(clippy::unwrap_used, reason = "integration tests fail by panicking")]

// Shared helpers: run the binary, make temporary configs, read run folders.
mod util;
// The command line: exit codes and messages for bad configs and data.
#[path = "integration/cli.rs"]
mod cli;
// Whole experiments at tiny size: every shipped config, outputs, reproducibility.
#[path = "integration/experiments.rs"]
mod experiments;
// The registry: every plugin documented, buildable from its defaults, used by a config.
#[path = "integration/registry.rs"]
mod registry;
// Plugins from a user's own crate: the custom-strategy example end to end.
#[path = "integration/custom_plugin.rs"]
mod custom_plugin;
// A third domain from a user's own crate: the line-domain example end to end.
#[path = "integration/line_domain.rs"]
mod line_domain;
// The skill domain end to end: active label and correction queries on Baxter's tasks.
#[path = "integration/skill.rs"]
mod skill;
// The navigation strategies on the paper's worked examples (Figs. 4, 5), checked against the hidden truth.
#[path = "integration/strategies.rs"]
mod strategies;
// Interrupted runs and suites: `--resume` reuses the finished work and writes the same files.
#[path = "integration/resume.rs"]
mod resume;
// Issue 15: run-folder safety (--force, names, failed runs), closed pipes, FIFOs, --seed, maps = "none".
#[path = "integration/safety.rs"]
mod safety;
// Issue 15: mutated shipped configs and data through every input reader: no panic, no hang, errors name their source.
#[path = "integration/fuzz.rs"]
mod fuzz;
// Resource bounds (issue 15): huge counts, tiny worlds and bad recorded data refused before running.
#[path = "integration/bounds.rs"]
mod bounds;
// Teachers from outside the process: answers.jsonl recording, replay, file exchange.
#[path = "integration/teach.rs"]
mod teach;
// Issue 16: the web-teacher page over real HTTP (security, malformed answers, taught runs replayed).
#[path = "integration/web.rs"]
mod web;
// Issue 16: the teaching pages in a real headless Chromium over WebDriver (skips without chromedriver).
#[path = "integration/browser.rs"]
mod browser;
// Issue 17: sharded runs (local workers, killed and stopped workers, lapsed claims) and `alfd slurm`'s checks.
#[path = "integration/shard.rs"]
mod shard;
// Issue 19: the stream design (online query filtering): asks, budgets, determinism, config errors.
#[path = "integration/stream.rs"]
mod stream;
// Issue 19: teacher effort on the x axis, and [sweep] suites (names, resume, workers, errors).
#[path = "integration/sweep.rs"]
mod sweep;
// Issue 19: stopping rules end arms early; stops.csv, the summary's Stopping table, determinism, config errors.
#[path = "integration/stopping.rs"]
mod stopping;
