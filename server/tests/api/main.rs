//! API integration tests: the real router on a real socket, over SQLite and
//! PostgreSQL (`VIBROLAB_TEST_POSTGRES_URL`; without it the PostgreSQL variants
//! print that they are skipped).

mod access;
mod agreement;
mod analyses;
mod calibration;
mod comparison;
mod crud;
mod exporters;
mod helpers;
mod ingest;
mod meter_logs;
mod openapi;
mod placements;
mod replicas;
mod reports;
mod samples;
mod timebase;
mod validation;
mod wav;
