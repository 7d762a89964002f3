//! WAV captures from professional chains (a meter's raw-signal recording, a DAQ
//! front end): PCM 16-, 24- and 32-bit integer or 32-bit float, 1–4 channels,
//! mapped onto the axes and scaled to m/s².
//!
//! ```text
//! channels = x,y,z[,-]   channel i → axis (or `-`: skipped); 3 channels default to x,y,z
//! value    = sample · scale_i          integer PCM: one count of the stored integer
//!                                      (scale = full scale m/s² / 2^(bits − 1));
//!                                      float PCM: scale 1 by default (already m/s²)
//! t_k      = k / sample_rate           the file's rate, from its header
//! ```
//!
//! One, two or three axes may be mapped: an axis no channel carries is absent
//! from the stream (stored as zero, read as null, left out of a_hv with a warning).

pub use super::recording::{Recording, RecordingError};
use crate::store::SampleBlock;

/// The RIFF/WAVE magic: `RIFF` at 0, `WAVE` at 8.
pub fn is_wav(bytes: &[u8]) -> bool {
    bytes.len() >= 12 && &bytes[..4] == b"RIFF" && &bytes[8..12] == b"WAVE"
}

/// Which axis each channel of the file carries (`None`: skipped).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelMap(pub Vec<Option<usize>>);

impl std::str::FromStr for ChannelMap {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut axes = Vec::new();
        for name in s.split(',') {
            axes.push(match name.trim() {
                "x" => Some(0),
                "y" => Some(1),
                "z" => Some(2),
                "-" => None,
                other => {
                    return Err(format!(
                        "{other:?} is not an axis: give one of x, y, z or - per channel (e.g. x,y,z,-)"
                    ));
                }
            });
        }
        for axis in 0..3 {
            if axes.iter().filter(|a| **a == Some(axis)).count() > 1 {
                return Err(format!("axis {} is mapped twice", ["x", "y", "z"][axis]));
            }
        }
        if axes.iter().all(Option::is_none) {
            return Err("no channel is mapped to an axis: give x, y or z for at least one".into());
        }
        Ok(Self(axes))
    }
}

impl ChannelMap {
    /// The axes (x, y, z) some channel carries.
    pub fn measured(&self) -> [bool; 3] {
        let mut measured = [false; 3];
        for axis in self.0.iter().flatten() {
            measured[*axis] = true;
        }
        measured
    }
}

/// How to read a WAV file.
#[derive(Debug, Clone, Default)]
pub struct WavOptions {
    /// Channel → axis; `None`: x, y, z for a three-channel file.
    pub channels: Option<ChannelMap>,
    /// m/s² per unit of the stored sample: one value for every channel, or one per
    /// channel; empty: 1 for float samples, required for integer ones.
    pub scale_m_s2_per_unit: Vec<f64>,
}

fn error(field: &'static str, message: impl Into<String>) -> RecordingError {
    RecordingError {
        field,
        message: message.into(),
    }
}

impl WavOptions {
    /// The options as a query or the command line gives them: `x,y,z,-` and
    /// `0.001` or `0.001,0.001,0.002`.
    ///
    /// # Errors
    /// [`RecordingError`] naming `channels` or `scale_m_s2_per_unit`.
    pub fn parse(channels: Option<&str>, scales: Option<&str>) -> Result<Self, RecordingError> {
        Ok(Self {
            channels: channels
                .map(str::parse)
                .transpose()
                .map_err(|m: String| error("channels", m))?,
            scale_m_s2_per_unit: scales
                .map(parse_scales)
                .transpose()
                .map_err(|m| error("scale_m_s2_per_unit", m))?
                .unwrap_or_default(),
        })
    }
}

/// Reads a WAV file (see the module docs).
///
/// # Errors
/// [`RecordingError`] naming `file` (not a WAV file, an unsupported sample format, a
/// truncated data chunk), `channels` (a map that does not fit the file) or
/// `scale_m_s2_per_unit` (missing for integer samples, the wrong count, not a
/// finite non-zero number).
pub fn read_wav(bytes: &[u8], options: &WavOptions) -> Result<Recording, RecordingError> {
    let reader = hound::WavReader::new(std::io::Cursor::new(bytes))
        .map_err(|e| error("file", format!("not a readable WAV file: {e}")))?;
    let spec = reader.spec();
    let channels = spec.channels;
    if !(1..=4).contains(&channels) {
        return Err(error(
            "file",
            format!("{channels} channels: 1 to 4 are accepted"),
        ));
    }
    let sample_format = match (spec.sample_format, spec.bits_per_sample) {
        (hound::SampleFormat::Int, 16) => "pcm16",
        (hound::SampleFormat::Int, 24) => "pcm24",
        (hound::SampleFormat::Int, 32) => "pcm32",
        (hound::SampleFormat::Float, 32) => "float32",
        (format, bits) => {
            return Err(error(
                "file",
                format!(
                    "{bits}-bit {} samples: PCM 16, 24 or 32-bit integer or 32-bit float are accepted",
                    match format {
                        hound::SampleFormat::Int => "integer",
                        hound::SampleFormat::Float => "float",
                    }
                ),
            ));
        }
    };
    let map = match &options.channels {
        Some(map) if map.0.len() != usize::from(channels) => {
            return Err(error(
                "channels",
                format!("maps {} channels; the file has {channels}", map.0.len()),
            ));
        }
        Some(map) => map.clone(),
        None if channels == 3 => ChannelMap(vec![Some(0), Some(1), Some(2)]),
        None => {
            return Err(error(
                "channels",
                format!(
                    "the file has {channels} channel(s): say which axis each carries, e.g. channels=x,y,z{}",
                    if channels == 4 { ",-" } else { "" }
                ),
            ));
        }
    };
    let float = spec.sample_format == hound::SampleFormat::Float;
    let scales: Vec<f64> = match options.scale_m_s2_per_unit.as_slice() {
        [] if float => vec![1.0; usize::from(channels)],
        [] => {
            return Err(error(
                "scale_m_s2_per_unit",
                format!(
                    "required for {sample_format} samples: m/s² per count (the full scale in m/s² / 2^{})",
                    spec.bits_per_sample - 1
                ),
            ));
        }
        [one] => vec![*one; usize::from(channels)],
        many if many.len() == usize::from(channels) => many.to_vec(),
        many => {
            return Err(error(
                "scale_m_s2_per_unit",
                format!(
                    "{} values for {channels} channels: give one, or one per channel",
                    many.len()
                ),
            ));
        }
    };
    if let Some(bad) = scales.iter().find(|s| !(s.is_finite() && **s != 0.0)) {
        return Err(error(
            "scale_m_s2_per_unit",
            format!("{bad} is not a finite non-zero number"),
        ));
    }
    let sample_rate_hz = f64::from(spec.sample_rate);
    if spec.sample_rate == 0 {
        return Err(error("file", "the header's sample rate is 0"));
    }
    // The header's length, bounded by what the bytes can hold (a header may claim
    // more than the file has: the capacity must not follow it).
    let bytes_per_frame = usize::from(channels) * usize::from(spec.bits_per_sample).div_ceil(8);
    let frames = (reader.duration() as usize).min(bytes.len() / bytes_per_frame.max(1));
    let mut block = SampleBlock {
        t_s: Vec::with_capacity(frames),
        x_m_s2: Vec::with_capacity(frames),
        y_m_s2: Vec::with_capacity(frames),
        z_m_s2: Vec::with_capacity(frames),
    };
    let mut frame = [0.0f64; 4];
    let mut push = |index: usize, value: f64, block: &mut SampleBlock| {
        let channel = index % usize::from(channels);
        frame[channel] = value * scales[channel];
        if channel + 1 == usize::from(channels) {
            let mut axes = [0.0; 3];
            for (c, axis) in map.0.iter().enumerate() {
                if let Some(a) = axis {
                    axes[*a] = frame[c];
                }
            }
            block.t_s.push(block.x_m_s2.len() as f64 / sample_rate_hz);
            block.x_m_s2.push(axes[0]);
            block.y_m_s2.push(axes[1]);
            block.z_m_s2.push(axes[2]);
        }
    };
    let truncated = |e: hound::Error| error("file", format!("the data chunk is damaged: {e}"));
    let mut reader = reader;
    if float {
        for (i, s) in reader.samples::<f32>().enumerate() {
            let v = f64::from(s.map_err(truncated)?);
            if !v.is_finite() {
                return Err(error(
                    "file",
                    format!("sample {i} of the data chunk is not a finite number"),
                ));
            }
            push(i, v, &mut block);
        }
    } else {
        for (i, s) in reader.samples::<i32>().enumerate() {
            push(i, f64::from(s.map_err(truncated)?), &mut block);
        }
    }
    let mut axis_scales = [0.0; 3];
    for (c, axis) in map.0.iter().enumerate() {
        if let Some(a) = axis {
            axis_scales[*a] = scales[c];
        }
    }
    let frames = block.x_m_s2.len();
    if frames == 0 {
        return Err(error("file", "the data chunk holds no samples"));
    }
    Ok(Recording {
        format: "wav".into(),
        sample_rate_hz,
        channels,
        sample_format: sample_format.to_string(),
        frames,
        scale_m_s2_per_unit: axis_scales,
        axes: map.measured(),
        samples: block,
    })
}

/// A comma-separated list of scales (`scale_m_s2_per_unit=0.001` or `=0.001,0.001,0.002`).
///
/// # Errors
/// A value that is not a number, naming it.
fn parse_scales(text: &str) -> Result<Vec<f64>, String> {
    text.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| format!("{:?} is not a number", v.trim()))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wav_i16(channels: u16, frames: &[&[i16]]) -> Vec<u8> {
        let spec = hound::WavSpec {
            channels,
            sample_rate: 1000,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = hound::WavWriter::new(&mut out, spec).unwrap();
        for frame in frames {
            for s in *frame {
                w.write_sample(*s).unwrap();
            }
        }
        w.finalize().unwrap();
        out.into_inner()
    }

    #[test]
    fn channels_map_onto_axes_and_scale() {
        let bytes = wav_i16(4, &[&[1, 2, 3, 4], &[-5, 6, 7, 8]]);
        assert!(is_wav(&bytes));
        let options = WavOptions {
            channels: Some("z,-,x,y".parse().unwrap()),
            scale_m_s2_per_unit: vec![0.5],
        };
        let w = read_wav(&bytes, &options).unwrap();
        assert_eq!(w.frames, 2);
        assert_eq!(w.samples.x_m_s2, vec![1.5, 3.5]);
        assert_eq!(w.samples.y_m_s2, vec![2.0, 4.0]);
        assert_eq!(w.samples.z_m_s2, vec![0.5, -2.5]);
        assert_eq!(w.samples.t_s, vec![0.0, 0.001]);
        assert_eq!(w.sample_format, "pcm16");
    }

    #[test]
    fn what_cannot_be_read_is_named() {
        let three = wav_i16(3, &[&[1, 2, 3]]);
        let e = read_wav(&three, &WavOptions::default()).unwrap_err();
        assert_eq!(e.field, "scale_m_s2_per_unit");
        let e = read_wav(
            &three,
            &WavOptions {
                channels: Some("x,y,z".parse().unwrap()),
                scale_m_s2_per_unit: vec![1.0, 2.0],
            },
        )
        .unwrap_err();
        assert_eq!(e.field, "scale_m_s2_per_unit");
        let four = wav_i16(4, &[&[1, 2, 3, 4]]);
        let e = read_wav(&four, &WavOptions::default()).unwrap_err();
        assert_eq!(e.field, "channels");
        assert!(e.message.contains("x,y,z,-"), "{e}");
        assert_eq!(
            "x,y".parse::<ChannelMap>().unwrap().measured(),
            [true, true, false]
        );
        assert_eq!(
            "-,z".parse::<ChannelMap>().unwrap().measured(),
            [false, false, true]
        );
        assert!(
            "-,-"
                .parse::<ChannelMap>()
                .unwrap_err()
                .contains("no channel")
        );
        assert!(
            "x,x,y,z"
                .parse::<ChannelMap>()
                .unwrap_err()
                .contains("twice")
        );
        assert!("x,y,w".parse::<ChannelMap>().unwrap_err().contains("\"w\""));
        let e = read_wav(b"RIFF\0\0\0\0WAVEjunk", &WavOptions::default()).unwrap_err();
        assert_eq!(e.field, "file");
        let mut cut = wav_i16(3, &[&[1, 2, 3], &[4, 5, 6]]);
        cut.truncate(cut.len() - 3);
        let e = read_wav(
            &cut,
            &WavOptions {
                channels: None,
                scale_m_s2_per_unit: vec![1.0],
            },
        )
        .unwrap_err();
        assert_eq!(e.field, "file", "{e}");
    }

    /// A header that claims 2 GB of data in a file of a few bytes: refused as
    /// damaged, without reserving what the header claims.
    #[test]
    fn a_lying_header_is_refused_without_following_it() {
        let mut bytes = wav_i16(3, &[&[1, 2, 3], &[4, 5, 6]]);
        let data = bytes.windows(4).position(|w| w == b"data").unwrap();
        bytes[data + 4..data + 8].copy_from_slice(&0x7fff_fff0u32.to_le_bytes());
        let e = read_wav(
            &bytes,
            &WavOptions {
                channels: None,
                scale_m_s2_per_unit: vec![1.0],
            },
        )
        .unwrap_err();
        assert_eq!(e.field, "file", "{e}");
    }
}
