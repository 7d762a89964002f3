//! What each subcommand does.

use std::process::ExitCode;

use anyhow::Context;

use crate::cli::{Cli, Command, DbArgs, ServeArgs, TokenAction, UserAction};
use crate::config::{self, Config};
use crate::db::{self, Db};
use crate::domain::Role;
use crate::ingest::recording::RecordingFile;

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
        Command::Parse(args) => parse(&args),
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

/// Rejected lines printed in full by `vibrolab analyze` (all are counted by reason).
const ANALYZE_LISTED_REJECTIONS: usize = 20;

/// `vibrolab analyze --json`: the exposure document and what the capture parsed to.
#[derive(serde::Serialize)]
struct AnalyzeDocument<'a> {
    #[serde(flatten)]
    exposure: &'a analysis::exposure::ExposureAssessment,
    capture: CaptureSummary<'a>,
}

/// How a capture parsed: every line accounted for.
#[derive(serde::Serialize)]
struct CaptureSummary<'a> {
    file: String,
    format: Option<String>,
    lines: u64,
    accepted: usize,
    rejected_count: u64,
    rejected_by_reason: std::collections::BTreeMap<crate::ingest::parse::RejectReason, u64>,
    rejected: &'a [crate::ingest::parse::Rejected],
    skipped_count: u64,
    time_source: crate::ingest::parse::TimeSource,
    warnings: &'a [crate::ingest::parse::Warning],
}

impl<'a> CaptureSummary<'a> {
    /// Prints the rejected lines per reason, then the first five.
    fn print_rejections(&self) {
        for (reason, count) in &self.rejected_by_reason {
            println!(
                "  rejected: {count} × {} ({})",
                snake(reason),
                reason.describe()
            );
        }
        for r in self.rejected.iter().take(5) {
            println!("  line {}: {} — {:?}", r.line, snake(r.reason), r.text);
        }
    }

    /// The summary of a WAV file: every frame a sample, timed by the header's rate.
    fn of_recording(file: &std::path::Path, wav: &crate::ingest::recording::Recording) -> Self {
        Self {
            file: file.display().to_string(),
            format: Some(wav.format.clone()),
            lines: 0,
            accepted: wav.frames,
            rejected_count: 0,
            rejected_by_reason: Default::default(),
            rejected: &[],
            skipped_count: 0,
            time_source: crate::ingest::parse::TimeSource::NominalRate,
            warnings: &[],
        }
    }

    /// The summary of `capture`, read from `file`, with its first rejected lines.
    fn of(file: &std::path::Path, capture: &'a crate::ingest::parse::ParsedCapture) -> Self {
        let listed = capture.rejected.len().min(ANALYZE_LISTED_REJECTIONS);
        Self {
            file: file.display().to_string(),
            format: capture.format.map(snake),
            lines: capture.lines,
            accepted: capture.accepted,
            rejected_count: capture.rejected_count,
            rejected_by_reason: capture.rejected_by_reason.clone(),
            rejected: &capture.rejected[..listed],
            skipped_count: capture.skipped_count,
            time_source: capture.time_source,
            warnings: &capture.warnings,
        }
    }
}

fn parse_choice<T: serde::de::DeserializeOwned>(
    flag: &str,
    value: &str,
    accepted: &str,
) -> anyhow::Result<T> {
    serde_json::from_value(serde_json::Value::String(value.to_string()))
        .map_err(|_| anyhow::anyhow!("--{flag}: must be {accepted}, not {value:?}"))
}

/// Reads and parses a capture file, on every core the process may use.
fn parse_file(
    file: &std::path::Path,
    format: crate::ingest::parse::FormatChoice,
    nominal_rate: Option<analysis::units::SampleRate>,
) -> anyhow::Result<crate::ingest::parse::ParsedCapture> {
    use crate::ingest::parse::{ParseOptions, parse_reader};
    let reading = || format!("reading {}", file.display());
    let handle = std::fs::File::open(file).with_context(reading)?;
    let len = handle.metadata().ok().map(|m| m.len());
    let options = ParseOptions {
        format,
        nominal_rate,
        ..Default::default()
    };
    parse_reader(handle, len, options).with_context(reading)
}

fn sample_rate_arg(hz: Option<f64>) -> anyhow::Result<Option<analysis::units::SampleRate>> {
    hz.map(|hz| {
        analysis::units::SampleRate::new(hz).map_err(|e| anyhow::anyhow!("--sample-rate: {e}"))
    })
    .transpose()
}

/// `vibrolab parse --json`: what the capture parsed to, without its samples.
#[derive(serde::Serialize)]
struct ParseDocument<'a> {
    #[serde(flatten)]
    capture: CaptureSummary<'a>,
    sample_rate_hz: Option<f64>,
    jitter_s: Option<f64>,
    duration_s: f64,
    segments: &'a [crate::ingest::parse::Segment],
    duplicates: crate::ingest::parse::Duplicates,
    quantum_m_s2: f64,
    off_grid_values: u64,
    decimal_separator: crate::ingest::parse::DecimalSeparator,
    field_separator: Option<crate::ingest::parse::FieldSeparator>,
}

/// `vibrolab parse`: parse a capture and print what it holds.
fn parse(args: &crate::cli::ParseArgs) -> anyhow::Result<ExitCode> {
    let format = parse_choice("format", &args.format, "auto or a known format")?;
    let capture = parse_file(&args.file, format, sample_rate_arg(args.sample_rate)?)?;
    let summary = CaptureSummary::of(&args.file, &capture);
    if args.json {
        let doc = ParseDocument {
            capture: summary,
            sample_rate_hz: capture.sample_rate_hz,
            jitter_s: capture.jitter_s,
            duration_s: capture.duration_s,
            segments: &capture.segments,
            duplicates: capture.duplicates,
            quantum_m_s2: capture.quantum_m_s2,
            off_grid_values: capture.off_grid_values,
            decimal_separator: capture.decimal_separator,
            field_separator: capture.field_separator,
        };
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{}: format {}, {} samples of {} lines at {} Hz ({:.3} s in {} segment(s)); {} rejected, {} empty",
        summary.file,
        summary.format.as_deref().unwrap_or("none"),
        summary.accepted,
        summary.lines,
        capture
            .sample_rate_hz
            .map_or_else(|| "unknown".into(), |hz| format!("{hz:.3}")),
        capture.duration_s,
        capture.segments.len(),
        summary.rejected_count,
        summary.skipped_count,
    );
    summary.print_rejections();
    for w in summary.warnings {
        println!("  warning {}: {}", snake(w.code), w.message);
    }
    Ok(ExitCode::SUCCESS)
}

/// The format `vibrolab analyze --format` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Requested {
    File(RecordingFile),
    Text(crate::ingest::parse::FormatChoice),
}

/// A capture read by `vibrolab analyze`: text parsed line by line, or a recording
/// (WAV, UFF58) read whole.
enum Loaded {
    Text(Box<crate::ingest::parse::ParsedCapture>),
    Recording(crate::ingest::recording::Recording),
}

/// Reads `args.file`: a WAV file when asked (`--format wav`) or, with `auto`, when its
/// first bytes are a RIFF/WAVE header; else a text capture, which must hold samples
/// and a time base.
fn load_capture(
    args: &crate::cli::AnalyzeArgs,
    format: Requested,
    nominal_rate: Option<analysis::units::SampleRate>,
) -> anyhow::Result<Loaded> {
    use crate::ingest::parse::FormatChoice;
    let file = args.file.display();
    let format = match format {
        Requested::Text(FormatChoice::Auto) => {
            use std::io::Read;
            let mut head = Vec::with_capacity(RecordingFile::SNIFF_LEN);
            std::fs::File::open(&args.file)
                .with_context(|| format!("reading {file}"))?
                .take(RecordingFile::SNIFF_LEN as u64)
                .read_to_end(&mut head)
                .with_context(|| format!("reading {file}"))?;
            RecordingFile::sniff(&head).map_or(format, Requested::File)
        }
        other => other,
    };
    if let Requested::File(kind) = format {
        let flag = |e: crate::ingest::recording::RecordingError| match e.field {
            "file" => anyhow::anyhow!("{file}: {}", e.message),
            field => anyhow::anyhow!("--{}: {}", field.replace('_', "-"), e.message),
        };
        let options = crate::ingest::wav::WavOptions::parse(
            args.channels.as_deref(),
            args.scale_m_s2_per_unit.as_deref(),
        )
        .map_err(flag)?;
        let bytes = std::fs::read(&args.file).with_context(|| format!("reading {file}"))?;
        return Ok(Loaded::Recording(
            kind.read(&bytes, &options).map_err(flag)?,
        ));
    }
    let Requested::Text(format) = format else {
        unreachable!("recordings are read above")
    };
    let capture = parse_file(&args.file, format, nominal_rate)?;
    if capture.accepted == 0 {
        anyhow::bail!(
            "{file}: no samples recognised ({} lines rejected)",
            capture.rejected_count
        );
    }
    if capture.sample_rate_hz.is_none() {
        anyhow::bail!("{file}: the capture has no timestamps; give --sample-rate HZ");
    }
    Ok(Loaded::Text(Box::new(capture)))
}

/// `vibrolab analyze`: parse a capture, assess exposure, print the document.
fn analyze(args: &crate::cli::AnalyzeArgs) -> anyhow::Result<ExitCode> {
    let format = match args.format.as_str() {
        "wav" => Requested::File(RecordingFile::Wav),
        "uff58" => Requested::File(RecordingFile::Uff58),
        other => Requested::Text(parse_choice(
            "format",
            other,
            "auto, wav or a known format",
        )?),
    };
    let placement = crate::placement::Placement::parse(&args.placement)
        .map_err(|e| anyhow::anyhow!("--placement: {e}"))?;
    let posture = crate::placement::Posture::parse(&args.posture)
        .map_err(|e| anyhow::anyhow!("--posture: {e}"))?;
    let defaults =
        crate::placement::exposure_defaults(placement.name, posture.map_or("", |p| p.as_str()));
    let kind: analysis::exposure::ExposureKind = match &args.kind {
        Some(kind) => parse_choice("kind", kind, "hand-arm or whole-body")?,
        None => defaults.kind,
    };
    let running_rms: analysis::exposure::RunningRms =
        parse_choice("running-rms", &args.running_rms, "linear or exponential")?;
    let budget = args
        .uncertainty_budget
        .as_deref()
        .map(uncertainty_budget)
        .transpose()?;
    let nominal_rate = sample_rate_arg(args.sample_rate)?;
    let mut loaded = load_capture(args, format, nominal_rate)?;
    let (block, rate_hz) = match &mut loaded {
        Loaded::Text(capture) => (
            crate::store::SampleBlock::from(std::mem::take(&mut capture.samples)),
            capture.sample_rate_hz,
        ),
        Loaded::Recording(wav) => (std::mem::take(&mut wav.samples), Some(wav.sample_rate_hz)),
    };
    let measurement = crate::analyses::Measurement::new(block, None, rate_hz, None)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.file.display()))?;
    let choices = crate::analyses::ExposureChoices {
        running_rms,
        exclude_start_s: args.exclude_start_s,
    };
    let mut doc = crate::analyses::exposure(&measurement, kind, args.exposure_hours, choices)
        .map_err(|e| anyhow::anyhow!("--{}: {e}", e.field().replace('_', "-")))?;
    if let Loaded::Text(capture) = &loaded {
        doc.warnings
            .extend(crate::analyses::capture_warnings(capture));
    }
    let measured = match &loaded {
        Loaded::Text(_) => [true; 3],
        Loaded::Recording(recording) => recording.axes,
    };
    let doc = defaults
        .with_measured_axes(measured)
        .apply(doc)
        .and_then(|doc| doc.with_uncertainty(budget.as_ref()))
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.file.display()))?;
    let summary = match &loaded {
        Loaded::Text(capture) => CaptureSummary::of(&args.file, capture),
        Loaded::Recording(wav) => CaptureSummary::of_recording(&args.file, wav),
    };
    if args.json {
        let out = AnalyzeDocument {
            exposure: &doc,
            capture: summary,
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(ExitCode::SUCCESS);
    }
    print_exposure(&doc, &summary);
    Ok(ExitCode::SUCCESS)
}

/// The budget in `file`, checked as a study's is (`PATCH /studies/{id}`).
fn uncertainty_budget(
    file: &std::path::Path,
) -> anyhow::Result<analysis::exposure::UncertaintyBudget> {
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let budget: analysis::exposure::UncertaintyBudget = crate::http::extract::parse_json(&bytes)
        .map_err(|e| {
            anyhow::anyhow!(
                "--uncertainty-budget {}: {}",
                file.display(),
                e.problem().detail
            )
        })?;
    budget.check().map_err(|e| {
        anyhow::anyhow!(
            "--uncertainty-budget {}: {}: {e}",
            file.display(),
            e.field()
        )
    })?;
    Ok(budget)
}

fn print_exposure(doc: &analysis::exposure::ExposureAssessment, capture: &CaptureSummary<'_>) {
    println!(
        "{}: {} samples at {:.3} Hz ({:.3} s in {} segment(s)), format {}; {} of {} lines rejected",
        capture.file,
        doc.samples,
        doc.sample_rate_hz,
        doc.duration_s,
        doc.segments.len(),
        capture.format.as_deref().unwrap_or("none"),
        capture.rejected_count,
        capture.lines,
    );
    capture.print_rejections();
    println!(
        "{:<5} {:>9} {:>7} {:>12} {:>12} {:>8} {:>10} {:>10}",
        "axis", "weighting", "k", "rms m/s²", "a_w m/s²", "crest", "VDV", "MTVV"
    );
    for (axis, name) in doc.axes.iter().zip(["x", "y", "z"]) {
        println!(
            "{:<5} {:>9} {:>7.2} {:>12.3} {:>12.3} {:>8.2} {:>10.3} {:>10.3}",
            name,
            axis.weighting.name(),
            axis.k,
            axis.rms_m_s2,
            axis.weighted_rms_m_s2,
            axis.crest_factor.unwrap_or(f64::NAN),
            axis.vdv_m_s1_75,
            axis.mtvv_m_s2.unwrap_or(f64::NAN)
        );
    }
    if let Some(ahv) = doc.a_hv_m_s2 {
        println!("a_hv = {ahv:.3} m/s²");
    }
    let d = &doc.daily;
    println!(
        "daily ({} h): A(8) = {:.3} m/s², {:.0} points, {}",
        d.exposure_h,
        d.a8_m_s2,
        d.points,
        snake(d.status)
    );
    if let Some(u) = &doc.a8_uncertainty {
        println!(
            "A(8) = {:.3} ± {:.3} m/s² ({:.3} to {:.3} m/s², k = {}, the budget's u_rel {:.1} %)",
            u.value_m_s2,
            u.expanded_uncertainty_m_s2,
            u.lower_m_s2,
            u.upper_m_s2,
            u.coverage_factor,
            100.0 * u.relative_combined_uncertainty
        );
    }
    println!(
        "MTVV: {} running r.m.s., τ = {} s",
        snake(doc.method.running_rms),
        doc.method.integration_time_s
    );
    for w in &doc.warnings {
        println!("warning [{}]: {}", snake(w.code), w.message);
    }
}

fn snake(value: impl serde::Serialize) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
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
        for (i, m) in doc.solution.modes.iter().enumerate() {
            println!(
                "{:>4} {:>14.6} {:>14.6} {:>10.4}  {}",
                i + 1,
                m.omega_rad_s,
                m.frequency_hz,
                m.damping_ratio,
                serde_json::to_string(&m.shape)?
            );
        }
        for w in &doc.solution.warnings {
            println!(
                "warning [{}]: {}",
                serde_json::to_value(w.code)?.as_str().unwrap_or(""),
                w.message
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
