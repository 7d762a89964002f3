//! Two records on one clock paired sample for sample, read piece by piece: the
//! transmissibility of a known linear system comes out analytically (gain and
//! delay between two boards whose crystals differ, one of them pausing), and the
//! same records cut in pieces of any size give the same answer bit for bit as
//! the whole-record pairing and `cross_spectrum`.

use std::f64::consts::{PI, TAU};

use analysis::common_grid::{pair_on_common_grid, pair_on_common_grid_at};
use analysis::replay::InMemory;
use analysis::spectrum::{
    CrossWelchStream, SpectrumPlanner, WelchConfig, cross_spectrum, transmissibility,
    transmissibility_on_common_grid, welch, welch_of_longest,
};
use analysis::timebase::{SegmentPlan, plan_segments};
use analysis::units::SampleRate;

/// SplitMix64 in [−0.5, 0.5).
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

/// The drive: tones at 12, 31.5, 80 and 250 Hz, as a function of true time so
/// both boards sample it.
fn drive(t: f64) -> f64 {
    2.0 * (TAU * 12.0 * t).sin()
        + 1.5 * (TAU * 31.5 * t + 0.3).sin()
        + (TAU * 80.0 * t + 1.1).sin()
        + 0.5 * (TAU * 250.0 * t + 0.7).sin()
}

/// A board sampling `signal` from `t0` for `seconds` at `fs` (its own crystal),
/// stamping true time in microseconds, losing every 997th line and (optionally)
/// stalling for 2 s in the middle. Returns times and x, y, z (the signal on `axis`,
/// noise on the others).
fn board(
    signal: impl Fn(f64) -> f64,
    t0: f64,
    seconds: f64,
    fs: f64,
    stall: bool,
    seed: u64,
) -> (Vec<f64>, [Vec<f64>; 3]) {
    let mut noise = Noise(seed);
    let (mut t, mut axes) = (Vec::new(), <[Vec<f64>; 3]>::default());
    let n = (seconds * fs) as usize;
    for i in 0..n {
        let mut true_t = t0 + i as f64 / fs;
        if stall && i >= n / 2 {
            true_t += 2.0;
        }
        if i % 997 == 400 {
            continue;
        }
        t.push((true_t * 1e6).round() / 1e6);
        axes[0].push(0.1 * noise.next());
        axes[1].push(0.1 * noise.next());
        axes[2].push(signal(true_t));
    }
    (t, axes)
}

fn plan(t: &[f64]) -> SegmentPlan {
    plan_segments(t).unwrap()
}

/// The output is the input doubled and delayed by 2 ms (a linear system), sampled
/// by a second board 0.3 % faster that stalls for 2 s: |H1| = 2 and
/// arg H1 = −2π f · 2 ms at the tones, coherence ≈ 1 there.
#[test]
fn a_gain_and_a_delay_between_two_boards_come_out_of_the_common_grid() {
    let delay = 0.002;
    let (ti, ai) = board(drive, 0.0, 60.0, 1000.0, false, 1);
    let (to, ao) = board(|t| 2.0 * drive(t - delay), 3.0, 50.0, 1003.0, true, 2);
    let (pi, po) = (plan(&ti), plan(&to));
    assert_eq!(pi.segments.len(), 1);
    assert_eq!(po.segments.len(), 2, "the stall splits the output");
    let config = WelchConfig::hann(1000);
    let mut input = InMemory::new(&ti, [&ai[0], &ai[1], &ai[2]]).unwrap();
    let mut output = InMemory::new(&to, [&ao[0], &ao[1], &ao[2]]).unwrap();
    let (grid, h) =
        transmissibility_on_common_grid(&pi, &mut input, &po, &mut output, 2, &config).unwrap();
    assert!((grid.sample_rate_hz - 1000.0).abs() < 0.01, "{grid:?}");
    assert!(
        (grid.rate_mismatch_rel + 0.003 / 1.003).abs() < 1e-4,
        "{grid:?}"
    );
    // The output covers 3 s … 28 s and 30 s … 55 s of the input's 60 s.
    let shared = grid.pairs as f64 / 1000.0;
    assert!((shared - 50.0).abs() < 0.1, "{shared} s paired");
    for f in [12.0, 31.5, 80.0, 250.0] {
        let k = (f / h.df_hz).round() as usize;
        let want_phase = -TAU * f * delay;
        assert!(
            (h.magnitude[k] - 2.0).abs() < 0.01,
            "{f} Hz: |H| {}",
            h.magnitude[k]
        );
        let phase_error = (h.phase_rad[k] - want_phase + PI).rem_euclid(TAU) - PI;
        assert!(phase_error.abs() < 0.01, "{f} Hz: phase {}", h.phase_rad[k]);
        assert!(h.coherence[k] > 0.999, "{f} Hz: γ² {}", h.coherence[k]);
    }
}

/// A second board sampling a sine at an offset of its own, interpolated onto the
/// first board's instants: the amplitude comes through within 10⁻⁴ up to 0.35 fs
/// (the Kaiser window's ripple), where a linear interpolation would lose
/// sinc²(f/fs) of it (2 % at 8 % of the rate, 12 % at 20 %).
#[test]
fn the_interpolation_is_flat_across_the_band() {
    for (f, rel) in [
        (10.0, 1e-4),
        (80.0, 1e-4),
        (200.0, 1e-4),
        (350.0, 1e-4),
        (400.0, 2e-4),
    ] {
        // Clean boards: no lost line, which the gridding fills linearly.
        let clean = |t0: f64, fs: f64| {
            let t: Vec<f64> = (0..4000).map(|i| t0 + i as f64 / fs).collect();
            let z: Vec<f64> = t.iter().map(|t| (TAU * f * t).sin()).collect();
            (t.clone(), [vec![0.0; 4000], vec![0.0; 4000], z])
        };
        let (ti, ai) = clean(0.0, 1000.0);
        let (to, ao) = clean(0.000_37, 1000.0 * (1.0 + 2e-4));
        let (mut err, mut count) = (0.0f64, 0usize);
        let mut input = InMemory::new(&ti, [&ai[0], &ai[1], &ai[2]]).unwrap();
        let mut output = InMemory::new(&to, [&ao[0], &ao[1], &ao[2]]).unwrap();
        pair_on_common_grid(
            &plan(&ti),
            &mut input,
            &plan(&to),
            &mut output,
            2,
            &mut |a, b| {
                for (x, y) in a.iter().zip(b) {
                    err = err.max((x - y).abs());
                    count += 1;
                }
                Ok(())
            },
        )
        .unwrap();
        assert!(count > 3500, "{count} pairs");

        assert!(err < rel, "{f} Hz: largest difference {err:e}");
    }
}

#[test]
fn pieces_of_any_size_pair_and_transform_as_the_whole_records() {
    let (ti, ai) = board(drive, 0.0, 20.0, 800.0, true, 3);
    let (to, ao) = board(|t| 0.7 * drive(t - 0.001), 1.0, 20.0, 801.0, true, 4);
    let (pi, po) = (plan(&ti), plan(&to));
    let config = WelchConfig::hann(512);
    let whole = |input: &mut InMemory<'_>, output: &mut InMemory<'_>| {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        pair_on_common_grid(&pi, input, &po, output, 2, &mut |x, y| {
            a.extend_from_slice(x);
            b.extend_from_slice(y);
            Ok(())
        })
        .unwrap();
        (a, b)
    };
    let (wa, wb) = whole(
        &mut InMemory::new(&ti, [&ai[0], &ai[1], &ai[2]]).unwrap(),
        &mut InMemory::new(&to, [&ao[0], &ao[1], &ao[2]]).unwrap(),
    );
    assert!(wa.len() > 7_000, "{} pairs", wa.len());
    let fs = SampleRate::new(pi.longest().unwrap().sample_rate_hz).unwrap();
    let mut planner = SpectrumPlanner::new();
    let whole_h = transmissibility(&mut planner, &wa, &wb, fs, &config).unwrap();
    for (input_piece, output_piece) in [(1, 1), (7, 1000), (333, 5), (4096, 4096), (usize::MAX, 9)]
    {
        let mut input = InMemory::new(&ti, [&ai[0], &ai[1], &ai[2]])
            .unwrap()
            .in_pieces_of(input_piece);
        let mut output = InMemory::new(&to, [&ao[0], &ao[1], &ao[2]])
            .unwrap()
            .in_pieces_of(output_piece);
        let (mut sa, mut sb) = (Vec::new(), Vec::new());
        let grid = pair_on_common_grid(&pi, &mut input, &po, &mut output, 2, &mut |a, b| {
            sa.extend_from_slice(a);
            sb.extend_from_slice(b);
            Ok(())
        })
        .unwrap();
        assert_eq!(grid.pairs, wa.len());
        assert_eq!(
            (&sa, &sb),
            (&wa, &wb),
            "pieces {input_piece}/{output_piece}"
        );
        let (_, streamed) =
            transmissibility_on_common_grid(&pi, &mut input, &po, &mut output, 2, &config).unwrap();
        assert_eq!(streamed, whole_h, "pieces {input_piece}/{output_piece}");
    }
}

#[test]
fn the_cross_stream_pairs_segments_as_the_whole_record_does() {
    let mut noise = Noise(9);
    // 10 segments of 256 at half overlap plus a tail: an even and an odd count.
    for n in [256 * 6 + 100, 256 * 5 + 200, 256] {
        let x: Vec<f64> = (0..n).map(|_| noise.next()).collect();
        let y: Vec<f64> = x.iter().map(|v| 0.5 * v + 0.1 * noise.next()).collect();
        let config = WelchConfig::hann(256);
        let fs = SampleRate::new(500.0).unwrap();
        let mut planner = SpectrumPlanner::new();
        let whole = cross_spectrum(&mut planner, &x, &y, fs, &config).unwrap();
        for piece in [1, 3, 255, 256, 1000] {
            let mut stream = CrossWelchStream::new(&mut planner, &config).unwrap();
            for (a, b) in x.chunks(piece).zip(y.chunks(piece)) {
                stream.push(a, b).unwrap();
            }
            assert_eq!(
                stream.finish(fs).unwrap(),
                whole,
                "n {n}, pieces of {piece}"
            );
        }
    }
    let mut planner = SpectrumPlanner::new();
    let mut stream = CrossWelchStream::new(&mut planner, &WelchConfig::hann(64)).unwrap();
    stream.push(&[1.0; 10], &[1.0; 10]).unwrap();
    assert!(stream.push(&[1.0; 2], &[1.0; 3]).is_err(), "lengths differ");
    assert!(stream.push(&[1.0, f64::NAN], &[1.0; 2]).is_err(), "NaN");
    let short = stream.finish(SampleRate::new(100.0).unwrap()).unwrap_err();
    assert!(short.to_string().contains("input"), "{short}");
}

#[test]
fn the_longest_segments_psd_streams_as_its_gridded_record() {
    let (t, axes) = board(drive, 0.0, 30.0, 1000.0, true, 5);
    let p = plan(&t);
    let longest = p.longest().unwrap();
    let config = WelchConfig::hann(1024);
    let fs = SampleRate::new(longest.sample_rate_hz).unwrap();
    let whole = welch(
        &mut SpectrumPlanner::new(),
        &longest.gridded(&axes[2]).unwrap(),
        fs,
        &config,
    )
    .unwrap();
    for piece in [1, 999, usize::MAX] {
        let mut source = InMemory::new(&t, [&axes[0], &axes[1], &axes[2]])
            .unwrap()
            .in_pieces_of(piece);
        let (rate, psd) = welch_of_longest(&p, &mut source, 2, &config).unwrap();
        assert_eq!(rate, longest.sample_rate_hz);
        assert_eq!(psd, whole, "pieces of {piece}");
    }
}

#[test]
fn boards_that_disagree_by_more_than_a_clock_or_never_overlap_are_refused() {
    let (ti, ai) = board(drive, 0.0, 10.0, 1000.0, false, 6);
    let (tf, af) = board(drive, 0.0, 10.0, 1100.0, false, 7);
    let (tl, al) = board(drive, 100.0, 10.0, 1000.0, false, 8);
    let config = WelchConfig::hann(256);
    let mut input = InMemory::new(&ti, [&ai[0], &ai[1], &ai[2]]).unwrap();
    for (t, a, says) in [
        (&tf, &af, "off their declared ratio"),
        (&tl, &al, "do not overlap"),
    ] {
        let mut output = InMemory::new(t, [&a[0], &a[1], &a[2]]).unwrap();
        let e = transmissibility_on_common_grid(
            &plan(&ti),
            &mut input,
            &plan(t),
            &mut output,
            2,
            &config,
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("output") && e.to_string().contains(says),
            "{e}"
        );
    }
    let mut output = InMemory::new(&ti, [&ai[0], &ai[1], &ai[2]]).unwrap();
    let e = transmissibility_on_common_grid(
        &plan(&ti),
        &mut input,
        &plan(&ti),
        &mut output,
        2,
        &WelchConfig::hann(20_000),
    )
    .unwrap_err();
    assert!(e.to_string().contains("segment_len"), "{e}");
}

/// The capped spectrogram streams as the whole record's: uncapped, its rows bit
/// for bit; capped, each column the mean of its group of rows, its time their
/// centres' mean; whatever the cut.
#[test]
fn a_capped_spectrogram_streams_as_the_whole_records_rows_averaged() {
    use analysis::spectrum::{SpectrogramStream, spectrogram, spectrogram_of_longest};
    let (t, axes) = board(drive, 0.0, 20.0, 1000.0, false, 12);
    let p = plan(&t);
    let longest = p.longest().unwrap();
    let gridded = longest.gridded(&axes[2]).unwrap();
    let config = WelchConfig::hann(512);
    let fs = SampleRate::new(longest.sample_rate_hz).unwrap();
    let mut planner = SpectrumPlanner::new();
    let whole = spectrogram(&mut planner, &gridded, fs, &config).unwrap();
    let rows = whole.psd_m2_s4_hz.len();
    assert!(rows > 70, "{rows} segments");
    for (max_columns, piece) in [
        (rows, 1),
        (rows + 5, 777),
        (10, 333),
        (7, usize::MAX),
        (1, 4096),
    ] {
        let mut source = InMemory::new(&t, [&axes[0], &axes[1], &axes[2]])
            .unwrap()
            .in_pieces_of(piece);
        let got = spectrogram_of_longest(&p, &mut source, 2, &config, max_columns).unwrap();
        let per = rows.div_ceil(max_columns);
        assert_eq!(got.segments_per_column, per);
        assert_eq!(got.psd_m2_s4_hz.len(), rows.div_ceil(per));
        assert_eq!(got.frequency_hz, whole.frequency_hz);
        if per == 1 {
            assert_eq!(
                got.psd_m2_s4_hz, whole.psd_m2_s4_hz,
                "{max_columns} columns"
            );
            assert_eq!(got.time_s, whole.time_s);
            continue;
        }
        for (j, column) in got.psd_m2_s4_hz.iter().enumerate() {
            let group = &whole.psd_m2_s4_hz[j * per..((j + 1) * per).min(rows)];
            let times = &whole.time_s[j * per..((j + 1) * per).min(rows)];
            let t_mean = (times[0] + times[times.len() - 1]) / 2.0;
            assert!((got.time_s[j] - t_mean).abs() < 1e-9, "column {j}");
            for (k, v) in column.iter().enumerate() {
                let mean = group.iter().map(|r| r[k]).sum::<f64>() / group.len() as f64;
                assert!(
                    (v - mean).abs() <= 1e-12 * mean.abs().max(1e-30),
                    "column {j} bin {k}"
                );
            }
        }
    }
    // Errors name what is wrong.
    let mut planner = SpectrumPlanner::new();
    assert!(SpectrogramStream::new(&mut planner, &config, 100, fs, 10).is_err());
    let e = SpectrogramStream::new(&mut planner, &config, 10_000, fs, 0)
        .err()
        .unwrap();
    assert!(e.to_string().contains("max_columns"), "{e}");
    let mut short = SpectrogramStream::new(&mut planner, &config, 10_000, fs, 10).unwrap();
    short.push(&gridded[..5000]).unwrap();
    assert!(short.finish().is_err(), "fewer samples than announced");
}

/// A 400 Hz board beside a 1 kHz one (declared 1000 / 400), its crystal 300 ppm
/// fast: its sine interpolated onto the faster grid is the sine there, the mismatch
/// corrected is the crystal's, and a faster output is refused.
#[test]
fn a_slower_record_is_interpolated_onto_a_faster_grid() {
    let sine = |t: f64| (TAU * 40.0 * t + 0.4).sin();
    let record = |fs: f64, n: usize| {
        let t: Vec<f64> = (0..n).map(|i| 0.000_7 + i as f64 / fs).collect();
        let z: Vec<f64> = t.iter().map(|t| sine(*t)).collect();
        (t, [vec![0.0; n], vec![0.0; n], z])
    };
    let (ti, ai) = record(1000.0, 8000);
    let (to, ao) = record(400.0 * (1.0 + 3e-4), 3200);
    let (mut err, mut pairs) = (0.0f64, 0usize);
    let (mut input, mut output) = (
        InMemory::new(&ti, [&ai[0], &ai[1], &ai[2]]).unwrap(),
        InMemory::new(&to, [&ao[0], &ao[1], &ao[2]]).unwrap(),
    );
    let grid = pair_on_common_grid_at(
        &plan(&ti),
        &mut input,
        &plan(&to),
        &mut output,
        2.5,
        2,
        &mut |a, b| {
            for (x, y) in a.iter().zip(b) {
                err = err.max((x - y).abs());
                pairs += 1;
            }
            Ok(())
        },
    )
    .unwrap();
    assert!(pairs > 7_000, "{pairs} pairs");
    assert!(err < 2e-4, "largest difference {err:e}");
    assert!(
        (grid.rate_mismatch_rel + 3e-4).abs() < 2e-5,
        "{}",
        grid.rate_mismatch_rel
    );
    // The other way round the 1 kHz record would need a low-pass: refused, named.
    let (mut input, mut output) = (
        InMemory::new(&to, [&ao[0], &ao[1], &ao[2]]).unwrap(),
        InMemory::new(&ti, [&ai[0], &ai[1], &ai[2]]).unwrap(),
    );
    let e = pair_on_common_grid_at(
        &plan(&to),
        &mut input,
        &plan(&ti),
        &mut output,
        0.4,
        2,
        &mut |_, _| Ok(()),
    )
    .unwrap_err();
    assert!(e.to_string().contains("other way round"), "{e}");
    // Declared 1:1, the two are refused as declared wrongly.
    let (mut input, mut output) = (
        InMemory::new(&ti, [&ai[0], &ai[1], &ai[2]]).unwrap(),
        InMemory::new(&to, [&ao[0], &ao[1], &ao[2]]).unwrap(),
    );
    let e = pair_on_common_grid_at(
        &plan(&ti),
        &mut input,
        &plan(&to),
        &mut output,
        1.0,
        2,
        &mut |_, _| Ok(()),
    )
    .unwrap_err();
    assert!(e.to_string().contains("declared"), "{e}");
}
