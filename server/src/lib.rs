//! The vibrolab server library: configuration, storage, HTTP API, ingestion,
//! reports and the command line. `main.rs` only parses the command line and calls
//! [`commands::run`].

pub mod analyses;
pub mod auth;
pub mod calibration;
pub mod cli;
pub mod commands;
pub mod config;
pub mod db;
pub mod demo;
pub mod demo_sessions;
pub mod domain;
pub mod error;
pub mod gateway;
pub mod http;
pub mod ingest;
pub mod live;
pub mod placement;
pub mod progress;
pub mod report;
pub mod samples;
pub mod scenario;
pub mod simulate;
pub mod startup;
pub mod state;
pub mod store;
pub mod telemetry;
