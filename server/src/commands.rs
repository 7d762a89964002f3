//! What each subcommand does.

use std::process::ExitCode;

use anyhow::Context;

use crate::cli::{Cli, Command, DbArgs, ServeArgs, TokenAction, UserAction};
use crate::config::{self, Config};
use crate::db::{self, Db};
use crate::domain::Role;

/// Runs a parsed command line.
pub async fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Serve(args) => serve(args).await,
        Command::Openapi => {
            println!(
                "{}",
                crate::http::openapi_document()
                    .to_pretty_json()
                    .context("serialising the OpenAPI document")?
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Analyze(args) => analyze(&args),
        Command::Modal { file, json } => modal(&file, json),
        Command::Simulate(args) => crate::simulate::run(&args),
        Command::Gateway(args) => crate::gateway::run(args).await,
        Command::User { action, db } => user(action, &db).await,
        Command::Token { action, db } => token(action, &db).await,
    }
}

async fn open(args: &DbArgs) -> anyhow::Result<Db> {
    match &args.database_url {
        Some(url) => Db::connect(url).await,
        None => Db::open_sqlite_in(&args.data_dir).await,
    }
}

async fn serve(args: ServeArgs) -> anyhow::Result<ExitCode> {
    let seconds = |name: &str, s: f64| {
        if s.is_finite() && s > 0.0 && s < 1e6 {
            Ok(std::time::Duration::from_secs_f64(s))
        } else {
            Err(anyhow::anyhow!(
                "--{name} must be a positive number of seconds, not {s}"
            ))
        }
    };
    let body_timeout = seconds("body-timeout-s", args.body_timeout_s)?;
    let ws_idle_timeout = seconds("ws-idle-timeout-s", args.ws_idle_timeout_s)?;
    let header_read_timeout = seconds("header-read-timeout-s", args.header_read_timeout_s)?;
    let config = Config {
        addr: args.addr,
        database_url: args.db.database_url,
        data_dir: args.db.data_dir,
        web_dir: args.web_dir.unwrap_or_else(config::default_web_dir),
        admin_password: std::env::var("VIBROLAB_ADMIN_PASSWORD")
            .ok()
            .filter(|p| !p.is_empty()),
        demo: args.demo,
        max_upload_bytes: args.max_upload_mb.saturating_mul(1024 * 1024),
        max_json_bytes: 2 * 1024 * 1024,
        cpu_workers: args.cpu_workers.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(2)
        }),
        db: db::DbOptions {
            acquire_timeout: args
                .db_acquire_timeout_ms
                .map(std::time::Duration::from_millis),
            sqlite_max_page_count: args.sqlite_max_pages,
            sqlite_synchronous: args.sqlite_synchronous,
        },
        body_timeout,
        ws_idle_timeout,
        header_read_timeout,
    };
    tracing::info!(?config, "starting");
    let app = crate::startup::Application::build(config).await?;
    let addr = app.local_addr();
    tracing::info!(%addr, "listening");
    eprintln!("Vibrolab listening on http://{addr}/  (API docs: http://{addr}/api/docs)");
    app.run_until_stopped().await?;
    Ok(ExitCode::SUCCESS)
}

async fn user(action: UserAction, args: &DbArgs) -> anyhow::Result<ExitCode> {
    let db = open(args).await?;
    match action {
        UserAction::Create { username, role } => {
            let role = match role.as_str() {
                "admin" => Role::Admin,
                "researcher" => Role::Researcher,
                "student" => Role::Student,
                other => anyhow::bail!("role must be admin, researcher or student, not {other:?}"),
            };
            let (password, generated) = match std::env::var("VIBROLAB_NEW_PASSWORD") {
                Ok(p) if !p.is_empty() => (p, false),
                _ => (crate::auth::generate_password(), true),
            };
            crate::auth::check_password_policy(&password).map_err(|e| anyhow::anyhow!("{e}"))?;
            let hash = crate::auth::hash_password(&password).map_err(|e| anyhow::anyhow!("{e}"))?;
            let user = db::users::create(&db, &username, &hash, role)
                .await
                .context("creating the user")?;
            println!("created user {} (id {})", user.username, user.id);
            if generated {
                println!("password (shown once): {password}");
            }
        }
        UserAction::List => {
            let (users, _) = db::users::list(&db, 500, 0).await?;
            for u in users {
                println!("{}\t{}\t{:?}", u.id, u.username, u.role);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

async fn token(action: TokenAction, args: &DbArgs) -> anyhow::Result<ExitCode> {
    let db = open(args).await?;
    match action {
        TokenAction::Create { username, name } => {
            let (user, _) = db::users::credentials(&db, &username)
                .await?
                .context("no such user")?;
            let secret = crate::auth::new_secret("vlt_");
            db::users::create_token(&db, user.id, &name, &crate::auth::secret_hash(&secret))
                .await?;
            println!("{secret}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `vibrolab analyze`: parse a capture, assess exposure, print the document.
fn analyze(args: &crate::cli::AnalyzeArgs) -> anyhow::Result<ExitCode> {
    use crate::ingest::parse::{FormatChoice, ParseOptions, Parser};
    let format: FormatChoice =
        serde_json::from_value(serde_json::Value::String(args.format.clone()))
            .map_err(|_| anyhow::anyhow!("--format: unknown format {:?}", args.format))?;
    let kind: analysis::exposure::ExposureKind =
        serde_json::from_value(serde_json::Value::String(args.kind.clone())).map_err(|_| {
            anyhow::anyhow!(
                "--kind: must be hand-arm or whole-body, not {:?}",
                args.kind
            )
        })?;
    let nominal_rate = match args.sample_rate {
        Some(hz) => Some(
            analysis::units::SampleRate::new(hz)
                .map_err(|e| anyhow::anyhow!("--sample-rate: {e}"))?,
        ),
        None => None,
    };
    let bytes =
        std::fs::read(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let mut parser = Parser::new(ParseOptions {
        format,
        nominal_rate,
        ..Default::default()
    });
    parser.feed(&bytes);
    let capture = parser.finish();
    if capture.accepted == 0 {
        anyhow::bail!(
            "{}: no samples recognised ({} lines rejected)",
            args.file.display(),
            capture.rejected_count
        );
    }
    let Some(rate) = capture.sample_rate_hz else {
        anyhow::bail!(
            "{}: the capture has no timestamps; give --sample-rate HZ",
            args.file.display()
        );
    };
    let block = crate::store::SampleBlock::from(capture.samples);
    let record = crate::analyses::triaxial(&block, rate).map_err(|e| anyhow::anyhow!("{e}"))?;
    let doc = crate::analyses::exposure(
        &record,
        kind,
        args.exposure_hours,
        analysis::exposure::RunningRms::Linear,
        None,
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", e.field()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(ExitCode::SUCCESS);
    }
    let v = serde_json::to_value(&doc)?;
    println!(
        "{}: {} samples at {:.1} Hz ({:.1} s), format {}, {} lines rejected",
        args.file.display(),
        capture.accepted,
        rate,
        record.duration_s(),
        capture
            .format
            .map(|f| serde_json::to_value(f)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default())
            .unwrap_or_default(),
        capture.rejected_count
    );
    println!(
        "{:<5} {:>9} {:>7} {:>12} {:>12} {:>8} {:>10} {:>10}",
        "axis", "weighting", "k", "rms m/s²", "a_w m/s²", "crest", "VDV", "MTVV"
    );
    for axis in ["x", "y", "z"] {
        let a = &v["axes"][axis];
        println!(
            "{:<5} {:>9} {:>7.2} {:>12.3} {:>12.3} {:>8.2} {:>10.3} {:>10.3}",
            axis,
            a["weighting"].as_str().unwrap_or(""),
            a["k"].as_f64().unwrap_or(f64::NAN),
            a["rms_m_s2"].as_f64().unwrap_or(f64::NAN),
            a["weighted_rms_m_s2"].as_f64().unwrap_or(f64::NAN),
            a["crest_factor"].as_f64().unwrap_or(f64::NAN),
            a["vdv_m_s1_75"].as_f64().unwrap_or(f64::NAN),
            a["mtvv_m_s2"].as_f64().unwrap_or(f64::NAN)
        );
    }
    if let Some(ahv) = v["a_hv_m_s2"].as_f64() {
        println!("a_hv = {ahv:.3} m/s²");
    }
    let d = &v["daily"];
    println!(
        "daily ({} h): A(8) = {:.3} m/s², {:.0} points, {}",
        d["exposure_h"],
        d["a8_m_s2"].as_f64().unwrap_or(f64::NAN),
        d["points"].as_f64().unwrap_or(f64::NAN),
        d["status"].as_str().unwrap_or("")
    );
    for w in v["warnings"].as_array().into_iter().flatten() {
        println!(
            "warning [{}]: {}",
            w["code"].as_str().unwrap_or(""),
            w["message"].as_str().unwrap_or("")
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `vibrolab modal`: solve a model file; an invalid model exits non-zero with the API's message.
fn modal(file: &std::path::Path, json: bool) -> anyhow::Result<ExitCode> {
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let spec: analysis::modal::ModelSpec = match crate::http::extract::parse_json(&bytes) {
        Ok(spec) => spec,
        Err(e) => {
            eprintln!("error: {}: {}", file.display(), e.problem().detail);
            return Ok(ExitCode::from(2));
        }
    };
    let doc = match crate::http::models::solve_document(&spec) {
        Ok(doc) => doc,
        Err(e) => {
            // The detail already names the field (`mass: not positive definite …`).
            eprintln!("error: {}", e.problem().detail);
            return Ok(ExitCode::from(2));
        }
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!(
            "{:>4} {:>14} {:>14} {:>10}  shape",
            "mode", "omega rad/s", "f Hz", "zeta"
        );
        for (i, m) in doc["modes"].as_array().into_iter().flatten().enumerate() {
            println!(
                "{:>4} {:>14.6} {:>14.6} {:>10.4}  {}",
                i + 1,
                m["omega_rad_s"].as_f64().unwrap_or(f64::NAN),
                m["frequency_hz"].as_f64().unwrap_or(f64::NAN),
                m["damping_ratio"].as_f64().unwrap_or(f64::NAN),
                m["shape"]
            );
        }
        for w in doc["warnings"].as_array().into_iter().flatten() {
            println!(
                "warning [{}]: {}",
                w["code"].as_str().unwrap_or(""),
                w["message"].as_str().unwrap_or("")
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
