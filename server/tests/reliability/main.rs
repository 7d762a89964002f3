//! Reliability tests against the real `vibrolab serve` binary: SIGKILL during
//! ingest and restart (crash), the database going away, a full disk and stalled
//! clients (faults), and a bounded load run (load). Each test is bounded in time;
//! longer variants are behind environment variables (`VIBROLAB_LOAD_SECS`,
//! `VIBROLAB_CRASH_ROUNDS`).

mod crash;
mod faults;
mod load;
mod support;
