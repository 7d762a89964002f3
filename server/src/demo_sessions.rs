//! Simulated demo sessions: each thesis subject drills empty, in wood and in
//! concrete (drill, elbow and knee streams recorded together), and rides the
//! scooter over pavers (scooter deck and knee). 10 s at 400 Hz each, as the
//! thesis's tests were; seeded, so every start shows the same data. Subject A
//! also has the thesis's comparison: a simulated professional reference beside the
//! Arduino at the elbow, drilling empty, 30 s ([`load_comparison`]).

use crate::db::{self, Db};
use crate::scenario::{ADXL345_LSB_M_S2, Placement, Scenario, simulate};
use crate::store::SampleBlock;
use analysis::exposure::metrics;

/// The demo's sessions: scenario, the elbow's angle while drilling (part of the
/// condition: a joint angle is not a posture), placements. Every subject stands.
const SESSIONS: [(Scenario, Option<&str>, &[Placement]); 4] = [
    (
        Scenario::DrillEmpty,
        Some("elbow_90"),
        &[Placement::Drill, Placement::Elbow, Placement::Knee],
    ),
    (
        Scenario::DrillWood,
        Some("elbow_90"),
        &[Placement::Drill, Placement::Elbow, Placement::Knee],
    ),
    (
        Scenario::DrillConcrete,
        Some("elbow_180"),
        &[Placement::Drill, Placement::Elbow, Placement::Knee],
    ),
    (
        Scenario::ScooterPavers,
        None,
        &[Placement::Scooter, Placement::Knee],
    ),
];

/// Sample rate of the demo streams (Hz).
pub const DEMO_RATE_HZ: f64 = 400.0;
/// Duration of each demo stream (s).
pub const DEMO_DURATION_S: f64 = 10.0;

/// Creates the simulated sessions of one demo subject.
pub async fn load_for_subject(db: &Db, subject_id: i64, code: &str) -> anyhow::Result<()> {
    let seed_base = u64::from(code.bytes().next().unwrap_or(b'A')) * 1000;
    for (i, (scenario, elbow, placements)) in SESSIONS.iter().enumerate() {
        let condition = match elbow {
            Some(angle) => format!("{}_{angle}", scenario.condition()),
            None => scenario.condition().into(),
        };
        let fields = db::sessions::SessionFields {
            activity: scenario.activity().into(),
            condition,
            posture: crate::placement::Posture::Standing.as_str().into(),
            location: "lab (simulated)".into(),
            started_at: chrono::DateTime::from_timestamp(1_714_557_600 + 3600 * i as i64, 0),
            notes: format!("Simulated {} session for the demo.", scenario.as_str()),
        };
        let session = db::sessions::create(db, subject_id, &fields).await?;
        // One seed for the session's placements: they see one source (the drill
        // that the elbow feels), each with its own sensor noise, so the
        // transmissibility from the tool to the body is coherent (scenario.rs). The
        // source (the drill's handle, the deck) is simulated once: stored as itself
        // and moving the knee's ground ([`knee_through_model`]).
        let seed = seed_base + (i * 10) as u64;
        let source = simulate(
            *scenario,
            placements[0],
            DEMO_RATE_HZ,
            DEMO_DURATION_S,
            seed,
        )?;
        for placement in placements.iter() {
            let stream = db::streams::create(
                db,
                session.id,
                &db::streams::StreamFields {
                    // Stored under the closed set's name: the drill's handle, the deck.
                    placement: crate::placement::Placement::find(placement.as_str())
                        .map_or(placement.as_str(), |p| p.name)
                        .into(),
                    label: String::new(),
                    sensor_id: None,
                    sample_rate_hz: DEMO_RATE_HZ,
                    axis_orientation: String::new(),
                    calibration: None,
                    kind: db::streams::StreamKind::Samples,
                },
            )
            .await?;
            let block = match placement {
                Placement::Knee => knee_through_model(&source, code, seed + 7)?,
                p if *p == placements[0] => source.clone(),
                _ => simulate(*scenario, *placement, DEMO_RATE_HZ, DEMO_DURATION_S, seed)?,
            };
            crate::samples::append(db, stream.id, &block, ADXL345_LSB_M_S2).await?;
        }
    }
    if code == "A" {
        load_comparison(db, subject_id, seed_base + 900).await?;
    }
    Ok(())
}

/// The springs (each of a pair, N/m) and modal damping ratio of the demo's knees:
/// the knee template's thigh and calf springs ([`analysis::modal::templates::KneeParameters`]),
/// with each subject's segments (thesis Table 2). A fit of the knee template to a
/// demo session's source → knee transmissibility finds them.
pub const DEMO_KNEE: (f64, f64, f64) = (1800.0, 700.0, 0.15);

/// The knee the demo records: the subject's knee template (segments of thesis
/// Table 2, springs and damping [`DEMO_KNEE`]) standing on the ground that moves
/// as `source` does, every axis through the ground-to-knee transmissibility (as one
/// period of a steady state, [`analysis::signal::filter_periodic`]); then the
/// sensor's gravity on z, one count of noise and its counts.
///
/// # Errors
/// A subject code that is not one of the thesis's; the model's errors.
pub fn knee_through_model(
    source: &SampleBlock,
    code: &str,
    seed: u64,
) -> anyhow::Result<SampleBlock> {
    use analysis::modal::templates::{KneeParameters, TemplateSpec};
    let subject = analysis::anthropometry::thesis_subjects()
        .into_iter()
        .find(|s| s.code == code)
        .ok_or_else(|| anyhow::anyhow!("no thesis subject {code}"))?;
    let (thigh_spring_n_m, calf_spring_n_m, damping_ratio) = DEMO_KNEE;
    let knee = subject.knee_parameters(&KneeParameters {
        thigh_spring_n_m,
        calf_spring_n_m,
        damping_ratio,
        ..Default::default()
    });
    let built = TemplateSpec::KneeDoublePendulum(knee).build()?;
    let fs = analysis::units::SampleRate::new(DEMO_RATE_HZ)?;
    let n = source.t_s.len();
    // The knee's transmissibility at every bin of the record's DFT.
    let bins: Vec<f64> = (1..=n / 2)
        .map(|k| k as f64 * DEMO_RATE_HZ / n as f64)
        .collect();
    let knee_t: Vec<_> = built
        .transmissibility(&bins)?
        .into_iter()
        .map(|x| x[0])
        .collect();
    let at = |f: f64| {
        let k = (f * n as f64 / DEMO_RATE_HZ).round() as usize;
        if k == 0 {
            Default::default()
        } else {
            knee_t[k - 1]
        }
    };
    let mut noise = lcg(seed);
    let mut axes: [Vec<f64>; 3] = Default::default();
    for (axis, (out, values)) in axes.iter_mut().zip(source.axes()).enumerate() {
        let moved = analysis::signal::filter_periodic(values, fs, at)?;
        let gravity = if axis == 2 {
            analysis::units::STANDARD_GRAVITY_M_S2
        } else {
            0.0
        };
        *out = moved
            .into_iter()
            .map(|v| ((v + gravity) / ADXL345_LSB_M_S2 + noise()).round() * ADXL345_LSB_M_S2)
            .collect();
    }
    let [x, y, z] = axes;
    Ok(SampleBlock::new(source.t_s.clone(), x, y, z)?)
}

/// Uniform noise in [−1, 1) from a fixed sequence (a 64-bit LCG's top bits).
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// Duration of the demo's side-by-side comparison (s).
pub const COMPARISON_DURATION_S: f64 = 30.0;

/// How the demo's Arduino departs from the reference beside it, per axis: its gain,
/// its zero offset (m/s²), and its lag (s): close on x and y, as the thesis found,
/// further off on z.
pub const COMPARISON_ARDUINO: ([f64; 3], [f64; 3], f64) =
    ([1.03, 0.98, 1.08], [0.2, -0.1, 0.3], 0.0125);

/// The thesis's comparison, simulated: subject A drilling empty (the drill's handle
/// measured as in the other sessions) with a reference accelerometer (label
/// `reference`, its values at full precision) and the Arduino (label `arduino`:
/// [`COMPARISON_ARDUINO`]'s gain, offset and lag, read in ADXL345 counts with one
/// count of noise) side by side at the elbow.
async fn load_comparison(db: &Db, subject_id: i64, seed: u64) -> anyhow::Result<()> {
    let scenario = Scenario::DrillEmpty;
    let fields = db::sessions::SessionFields {
        activity: scenario.activity().into(),
        condition: format!("{}_elbow_90_reference", scenario.condition()),
        posture: crate::placement::Posture::Standing.as_str().into(),
        location: "lab (simulated)".into(),
        started_at: chrono::DateTime::from_timestamp(
            1_714_557_600 + 3600 * SESSIONS.len() as i64,
            0,
        ),
        notes:
            "Simulated comparison: a professional reference accelerometer beside the Arduino at \
                the elbow (GET /sessions/{id}/agreement)."
                .into(),
    };
    let session = db::sessions::create(db, subject_id, &fields).await?;
    let reference = simulate(
        scenario,
        Placement::Elbow,
        DEMO_RATE_HZ,
        COMPARISON_DURATION_S,
        seed,
    )?;
    let (gain, offset, lag_s) = COMPARISON_ARDUINO;
    let lag = (lag_s * DEMO_RATE_HZ).round() as usize;
    // One count of uniform noise.
    let mut noise = lcg(seed);
    let mut arduino = reference.clone();
    for (axis, column) in [
        &mut arduino.x_m_s2,
        &mut arduino.y_m_s2,
        &mut arduino.z_m_s2,
    ]
    .into_iter()
    .enumerate()
    {
        let source = reference.axes()[axis];
        for (k, value) in column.iter_mut().enumerate() {
            let true_value = source[k.saturating_sub(lag)];
            let read = gain[axis] * true_value + offset[axis] + ADXL345_LSB_M_S2 * noise();
            *value = (read / ADXL345_LSB_M_S2).round() * ADXL345_LSB_M_S2;
        }
    }
    // The drill's handle as in the other drilling sessions: the session's exposure.
    let handle = simulate(
        scenario,
        Placement::Drill,
        DEMO_RATE_HZ,
        COMPARISON_DURATION_S,
        seed + 2,
    )?;
    for (placement, label, block, quantum) in [
        ("handle", "", &handle, ADXL345_LSB_M_S2),
        ("elbow", "reference", &reference, 1e-6),
        ("elbow", "arduino", &arduino, ADXL345_LSB_M_S2),
    ] {
        let stream = db::streams::create(
            db,
            session.id,
            &db::streams::StreamFields {
                placement: placement.into(),
                label: label.into(),
                sensor_id: None,
                sample_rate_hz: DEMO_RATE_HZ,
                axis_orientation: String::new(),
                calibration: None,
                kind: db::streams::StreamKind::Samples,
            },
        )
        .await?;
        crate::samples::append(db, stream.id, block, quantum).await?;
    }
    // The professional chain's meter beside them, as its logged-values export: the
    // reference's per-second values, its log started 2 s into the session.
    let meter = db::streams::create(
        db,
        session.id,
        &db::streams::StreamFields {
            placement: "elbow".into(),
            label: "meter".into(),
            sensor_id: None,
            sample_rate_hz: 1.0,
            axis_orientation: String::new(),
            calibration: None,
            kind: db::streams::StreamKind::LoggedValues,
        },
    )
    .await?;
    db::meter_logs::store(db, meter.id, &meter_log_of(&reference, METER_START_S)?).await?;
    Ok(())
}

/// When the demo meter's log starts on the session's clock, s.
const METER_START_S: f64 = 2.0;

/// What a hand-arm meter logs of `block` each whole second from `start_s`: per axis
/// the Wh-weighted r.m.s., MTVV (1-s linear running r.m.s., the largest ending in the
/// second), VDV and peak.
fn meter_log_of(
    block: &SampleBlock,
    start_s: f64,
) -> Result<Vec<analysis::logged::LoggedInterval>, anyhow::Error> {
    let rate = analysis::units::SampleRate::new(DEMO_RATE_HZ)?;
    let per_second = DEMO_RATE_HZ as usize;
    let first = (start_s * DEMO_RATE_HZ) as usize;
    let seconds = (block.len().saturating_sub(first)) / per_second;
    let mut log = vec![analysis::logged::LoggedInterval::default(); seconds];
    for (axis, values) in block.axes().into_iter().enumerate() {
        let weighted =
            analysis::weighting::WeightingFilter::new(analysis::weighting::Weighting::Wh, rate)?
                .apply(values);
        let running = metrics::running_rms(&weighted, rate, 1.0, metrics::RunningRms::Linear)?;
        for (i, interval) in log.iter_mut().enumerate() {
            let from = first + i * per_second;
            let a = &weighted[from..from + per_second];
            interval.t_s = i as f64;
            interval.duration_s = 1.0;
            interval.a_w_m_s2[axis] = Some(metrics::rms(a)?);
            interval.vdv_m_s1_75[axis] = Some(metrics::vdv(a, rate)?);
            interval.peak_m_s2[axis] = Some(metrics::peak(a)?);
            let ends = (from + 1).saturating_sub(per_second)
                ..(from + per_second + 1).saturating_sub(per_second);
            interval.mtvv_m_s2[axis] = running
                .get(ends)
                .and_then(|r| r.iter().copied().reduce(f64::max));
        }
    }
    Ok(log)
}
