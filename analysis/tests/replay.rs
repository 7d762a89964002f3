//! A record read piece by piece gives the results of the same record whole: the
//! segment plan bit for bit, the exposure to the rounding of sums that cross a
//! cut. The records are damaged as Arduino captures are (a pause, a board reset,
//! lost and repeated lines, integer `millis()` stamps, stamps coarser than the
//! sampling), on three axes with gravity, so every branch of the plan and the
//! gridding is crossed by cuts of many sizes.

use std::f64::consts::TAU;

use analysis::exposure::{
    AssessOptions, ExposureAssessment, ExposureKind, RunningRms, assess_replay, assess_segments,
};
use analysis::replay::InMemory;
use analysis::timebase::{GridMethod, SegmentCause, SegmentPlan, plan_replay, plan_segments};

/// SplitMix64: a reproducible noise source.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// A damaged 400 Hz capture, about 100 s: stamps in integer milliseconds, a
/// 3 s stall, a reset (time back to 0.012 s), lost lines and lines printed
/// twice, then a stretch whose stamps are `%.2f` seconds (coarser than the
/// sampling). Values: 31.5 Hz and 80 Hz sines, noise and gravity on z.
fn damaged_capture() -> (Vec<f64>, [Vec<f64>; 3]) {
    let fs = 400.0;
    let mut noise = Noise(7);
    let mut t = Vec::new();
    let mut axes: [Vec<f64>; 3] = Default::default();
    let mut push = |t_true: f64, stamp: f64, t: &mut Vec<f64>, noise: &mut Noise| {
        t.push(stamp);
        let s1 = (TAU * 31.5 * t_true).sin();
        let s2 = (TAU * 80.0 * t_true).sin();
        axes[0].push(3.0 * s1 + 0.2 * noise.next());
        axes[1].push(1.5 * s2 + 0.2 * noise.next());
        axes[2].push(9.80665 + 2.0 * s1 - s2 + 0.2 * noise.next());
    };
    // 30 s of millis() stamps with lost and repeated lines.
    for i in 0..12_000 {
        let t_true = 5.0 + i as f64 / fs;
        if i % 997 == 500 {
            continue; // lost line
        }
        let stamp = (t_true * 1000.0 + 0.3).floor() / 1000.0;
        push(t_true, stamp, &mut t, &mut noise);
        if i % 1499 == 700 {
            push(t_true, stamp, &mut t, &mut noise); // printed twice
        }
    }
    // A 3 s stall, then 25 s more.
    for i in 0..10_000 {
        let t_true = 38.0 + i as f64 / fs;
        push(
            t_true,
            (t_true * 1000.0).floor() / 1000.0,
            &mut t,
            &mut noise,
        );
    }
    // The board resets: 30 s from 0.012 s, clean.
    for i in 0..12_000 {
        let t_true = 0.012 + i as f64 / fs;
        push(t_true, t_true, &mut t, &mut noise);
    }
    // 15 s stamped in `%.2f` seconds: coarser than the 2.5 ms interval.
    for i in 0..6_000 {
        let t_true = 31.0 + i as f64 / fs;
        push(t_true, (t_true * 100.0).floor() / 100.0, &mut t, &mut noise);
    }
    (t, axes)
}

fn axes_of(axes: &[Vec<f64>; 3]) -> [&[f64]; 3] {
    [&axes[0], &axes[1], &axes[2]]
}

const CUTS: [usize; 6] = [1, 7, 500, 4096, 12_345, usize::MAX];

#[test]
fn the_damaged_capture_crosses_every_branch() {
    let (t, _) = damaged_capture();
    let plan = plan_segments(&t).unwrap();
    let causes: Vec<_> = plan.segments.iter().map(|s| s.cause).collect();
    assert_eq!(
        causes,
        [
            SegmentCause::RecordStart,
            SegmentCause::Pause,
            SegmentCause::ClockReset,
            SegmentCause::Pause
        ],
        "{plan:#?}"
    );
    let first = &plan.segments[0];
    assert_eq!(first.method, GridMethod::NearestIndex);
    assert!(
        first.repaired() && first.filled >= 10 && first.duplicates >= 7,
        "{first:#?}"
    );
    assert_eq!(plan.segments[3].method, GridMethod::Consecutive);
}

/// The segments' public description (what documents show), exactly.
fn described(plan: &SegmentPlan) -> String {
    serde_json::to_string(plan).unwrap()
}

#[test]
fn a_plan_made_piece_by_piece_is_the_whole_record_plan() {
    let (t, axes) = damaged_capture();
    let whole = plan_segments(&t).unwrap();
    for cut in CUTS {
        let mut source = InMemory::new(&t, axes_of(&axes)).unwrap().in_pieces_of(cut);
        let streamed = plan_replay(&mut source).unwrap();
        assert_eq!(described(&streamed), described(&whole), "pieces of {cut}");
    }
}

fn assert_same(streamed: &ExposureAssessment, whole: &ExposureAssessment, what: &str) {
    let close = |a: f64, b: f64, name: &str| {
        let scale = a.abs().max(b.abs()).max(1e-300);
        assert!(
            (a - b).abs() <= 1e-12 * scale,
            "{what}: {name} streamed {a} whole {b}"
        );
    };
    assert_eq!(streamed.samples, whole.samples, "{what}");
    assert_eq!(streamed.segments.len(), whole.segments.len(), "{what}");
    close(streamed.duration_s, whole.duration_s, "duration_s");
    for (s, w) in streamed.axes.iter().zip(whole.axes.iter()) {
        close(s.rms_m_s2, w.rms_m_s2, "rms");
        close(s.weighted_rms_m_s2, w.weighted_rms_m_s2, "a_w");
        close(s.weighted_peak_m_s2, w.weighted_peak_m_s2, "peak");
        close(s.vdv_m_s1_75, w.vdv_m_s1_75, "vdv");
        close(s.mtvv_m_s2.unwrap(), w.mtvv_m_s2.unwrap(), "mtvv");
    }
    close(streamed.daily.a8_m_s2, whole.daily.a8_m_s2, "A(8)");
    let codes = |d: &ExposureAssessment| d.warnings.iter().map(|w| w.code).collect::<Vec<_>>();
    assert_eq!(codes(streamed), codes(whole), "{what}");
}

#[test]
fn an_exposure_streamed_piece_by_piece_is_the_whole_record_exposure() {
    let (t, axes) = damaged_capture();
    let whole_plan = plan_segments(&t).unwrap();
    let choices = [
        (ExposureKind::HandArm, RunningRms::Linear, 0.0),
        (ExposureKind::WholeBody, RunningRms::Exponential, 0.0),
        (ExposureKind::HandArm, RunningRms::Exponential, 2.5),
    ];
    for (kind, running_rms, exclude_start_s) in choices {
        let options = AssessOptions {
            running_rms,
            exclude_start_s,
            range_m_s2: Some(16.0 * 9.80665),
            ..Default::default()
        };
        let whole = assess_segments(&whole_plan, axes_of(&axes), kind, 4.0, &options).unwrap();
        assert_eq!(whole.segments.len(), 4);
        for cut in CUTS {
            let mut source = InMemory::new(&t, axes_of(&axes)).unwrap().in_pieces_of(cut);
            let plan = plan_replay(&mut source).unwrap();
            let streamed = assess_replay(&plan, &mut source, kind, 4.0, &options).unwrap();
            assert_same(
                &streamed,
                &whole,
                &format!("{kind:?} {running_rms:?} pieces of {cut}"),
            );
        }
    }
}

#[test]
fn a_record_shorter_than_its_plan_is_an_error() {
    let (t, axes) = damaged_capture();
    let plan = plan_segments(&t).unwrap();
    let n = t.len() - 10;
    let mut source = InMemory::new(&t[..n], [&axes[0][..n], &axes[1][..n], &axes[2][..n]])
        .unwrap()
        .in_pieces_of(4096);
    let err = assess_replay(
        &plan,
        &mut source,
        ExposureKind::HandArm,
        8.0,
        &AssessOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("as planned"), "{err}");
}

#[test]
fn a_spectrum_streamed_piece_by_piece_is_the_welch_estimate_of_the_whole_segments() {
    use analysis::signal::Triaxial;
    use analysis::spectrum::{SpectrumPlanner, WelchConfig, welch_over_segments, welch_triaxial};
    use analysis::units::SampleRate;

    let (t, axes) = damaged_capture();
    let plan = plan_segments(&t).unwrap();
    let config = WelchConfig::hann(1024);
    // The reference: each long enough segment gridded whole, its Welch PSDs
    // averaged with the others by their segment counts.
    let rate = plan.longest().unwrap().sample_rate_hz;
    let mut planner = SpectrumPlanner::new();
    let mut want: Option<Vec<(Vec<f64>, usize)>> = None;
    for s in &plan.segments {
        if s.samples < 1024 || (s.sample_rate_hz / rate - 1.0).abs() > 0.01 {
            continue;
        }
        let record = Triaxial::new(
            s.gridded(&axes[0]).unwrap(),
            s.gridded(&axes[1]).unwrap(),
            s.gridded(&axes[2]).unwrap(),
            SampleRate::new(s.sample_rate_hz).unwrap(),
        )
        .unwrap();
        let psds = welch_triaxial(&mut planner, &record, &config).unwrap();
        want = Some(match want {
            None => psds
                .into_iter()
                .map(|p| (p.psd_m2_s4_hz, p.segments))
                .collect(),
            Some(mut acc) => {
                for ((a, na), p) in acc.iter_mut().zip(psds) {
                    let (n1, n2) = (*na as f64, p.segments as f64);
                    for (v, w) in a.iter_mut().zip(&p.psd_m2_s4_hz) {
                        *v = (*v * n1 + w * n2) / (n1 + n2);
                    }
                    *na += p.segments;
                }
                acc
            }
        });
    }
    let want = want.unwrap();
    assert!(want[0].1 > 60, "{} Welch segments", want[0].1);
    for cut in CUTS {
        let mut source = InMemory::new(&t, axes_of(&axes)).unwrap().in_pieces_of(cut);
        let streamed_plan = plan_replay(&mut source).unwrap();
        let (got_rate, got) = welch_over_segments(&streamed_plan, &mut source, &config).unwrap();
        assert_eq!(got_rate, rate);
        for (g, (w, n)) in got.iter().zip(&want) {
            assert_eq!(g.segments, *n, "pieces of {cut}");
            assert_eq!(&g.psd_m2_s4_hz, w, "pieces of {cut}");
        }
    }
}

#[test]
fn long_segments_weighed_axis_by_axis_in_parallel_give_the_same_exposure() {
    // Two segments of 100 s at 1 kHz (more samples than one parallel batch).
    let mut noise = Noise(11);
    let mut t = Vec::new();
    let mut axes: [Vec<f64>; 3] = Default::default();
    for (start, n) in [(0.0, 100_000), (104.0, 100_000)] {
        for i in 0..n {
            let ti = start + i as f64 / 1000.0;
            t.push(ti);
            axes[0].push(2.0 * (TAU * 40.0 * ti).sin() + 0.1 * noise.next());
            axes[1].push((TAU * 125.0 * ti).sin() + 0.1 * noise.next());
            axes[2].push(9.80665 + 0.5 * (TAU * 16.0 * ti).sin());
        }
    }
    let plan = plan_segments(&t).unwrap();
    assert_eq!(plan.segments.len(), 2);
    let options = AssessOptions::default();
    let whole =
        assess_segments(&plan, axes_of(&axes), ExposureKind::HandArm, 8.0, &options).unwrap();
    for cut in [1, 4096, 65_537] {
        let mut source = InMemory::new(&t, axes_of(&axes)).unwrap().in_pieces_of(cut);
        let streamed =
            assess_replay(&plan, &mut source, ExposureKind::HandArm, 8.0, &options).unwrap();
        assert_same(&streamed, &whole, &format!("pieces of {cut}"));
    }
}
