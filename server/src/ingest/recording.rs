//! A recording read whole from a professional chain's file (WAV, UFF58): one to
//! three axes in m/s² on the file's uniform time grid, with what the file said.

use serde::Serialize;

use super::wav::WavOptions;
use crate::store::SampleBlock;

/// The files read whole rather than parsed line by line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordingFile {
    /// RIFF/WAVE ([`super::wav`]).
    Wav,
    /// Universal File Format dataset 58 ([`super::uff`]).
    Uff58,
}

impl RecordingFile {
    /// Bytes of a file's start that [`RecordingFile::sniff`] needs to tell.
    pub const SNIFF_LEN: usize = 64;

    /// Which recording file `head` (the first bytes of a file) opens, if any:
    /// `RIFF....WAVE`, or `-1` then a dataset number.
    pub fn sniff(head: &[u8]) -> Option<Self> {
        if super::wav::is_wav(head) {
            Some(Self::Wav)
        } else if super::uff::is_uff(head) {
            Some(Self::Uff58)
        } else {
            None
        }
    }

    /// Reads `bytes` as this kind of file (`options` for a WAV file's channels and
    /// scales; a UFF58 file says its own).
    ///
    /// # Errors
    /// [`RecordingError`] naming `file`, `channels` or `scale_m_s2_per_unit`.
    pub fn read(self, bytes: &[u8], options: &WavOptions) -> Result<Recording, RecordingError> {
        match self {
            Self::Wav => super::wav::read_wav(bytes, options),
            Self::Uff58 => super::uff::read_uff58(bytes).map_err(|e| RecordingError {
                field: "file",
                message: e.0,
            }),
        }
    }
}

/// Why a recording could not be read, naming the query parameter or `file`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct RecordingError {
    /// `file`, `channels` or `scale_m_s2_per_unit`.
    pub field: &'static str,
    /// Why.
    pub message: String,
}

/// What a WAV or UFF58 file held.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recording {
    /// `wav`, `uff58` (ASCII) or `uff58b` (binary).
    pub format: String,
    /// The file's sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Channels (WAV) or functions (UFF58) in the file.
    pub channels: u16,
    /// How the samples were stored: `pcm16`, `pcm24`, `pcm32`, `float32`, `float64`.
    pub sample_format: String,
    /// Frames (one sample per axis) read.
    pub frames: usize,
    /// The factor applied to each axis (x, y, z): m/s² per stored unit (0: absent).
    pub scale_m_s2_per_unit: [f64; 3],
    /// The axes (x, y, z) the file holds; an absent one is zero in `samples`.
    #[serde(skip)]
    pub axes: [bool; 3],
    /// The samples, m/s², timed from 0.
    #[serde(skip)]
    pub samples: SampleBlock,
}

impl Recording {
    /// The resolution of the values, m/s²: the first measured axis's scale for integer samples (the other
    /// axes, when scaled otherwise, are stored as exact values), 10⁻⁶ for floats
    /// (stored as exact values off that grid).
    pub fn quantum_m_s2(&self) -> f64 {
        if self.sample_format.starts_with("float") {
            1e-6
        } else {
            self.scale_m_s2_per_unit
                .iter()
                .zip(self.axes)
                .find(|(_, m)| *m)
                .map_or(1e-6, |(s, _)| s.abs())
        }
    }

    /// The record's duration, s.
    pub fn duration_s(&self) -> f64 {
        self.frames as f64 / self.sample_rate_hz
    }
}
