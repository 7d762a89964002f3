//! The gateway's on-disk spool, one directory per stream: every batch is
//! appended and fsynced here before it is sent, and dropped only once the server
//! has acknowledged it (an ack means committed).
//!
//! Files in the directory:
//! - `batches.log`: records `[len: u32 LE][VLB1 frame: len bytes][first 8 bytes
//!   of SHA-256(frame)]`, in sequence order. A torn or corrupt record (a crash
//!   mid-write, a bad disk block) fails its length or checksum test; it and
//!   everything after it are dropped on open, with a message.
//! - `state.json`: the next sequence number to assign, the time of the last
//!   sample spooled, the detected format, the stream id and the bytes of an
//!   unfinished line at shutdown. Written atomically (temporary file, fsync,
//!   rename, fsync of the directory).
//! - `lock`: held (advisory lock) while a gateway uses the spool.
//!
//! When every record is acknowledged, `state.json` is written and the log is
//! truncated to nothing; when only an old prefix is acknowledged and it is large,
//! the unacknowledged rest is copied to a new log that replaces the old one.

use std::collections::VecDeque;
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::ingest::parse::Format;
use crate::ingest::protocol::{self, BatchFrame};

const LOG: &str = "batches.log";
const STATE: &str = "state.json";
const LOCK: &str = "lock";
const CHECKSUM_LEN: usize = 8;
/// Largest record payload: a full frame.
const MAX_RECORD: usize = protocol::HEADER_LEN + protocol::SAMPLE_LEN * protocol::MAX_BATCH_SAMPLES;
/// Acknowledged bytes at the head of the log above which it is compacted.
const COMPACT_BYTES: u64 = 8 * 1024 * 1024;

/// What survives a restart besides the batches.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SpoolState {
    /// The server's stream id, once resolved.
    pub stream_id: Option<i64>,
    /// The stream's nominal rate (Hz), once resolved.
    pub rate_hz: Option<f64>,
    /// Sequence number of the next batch to spool.
    pub next_seq: u64,
    /// Time of the last sample spooled (s, session clock).
    pub last_t_s: Option<f64>,
    /// The format detected on the port.
    pub format: Option<Format>,
    /// Bytes of an unfinished line read before a clean shutdown.
    #[serde(default)]
    pub carry: Vec<u8>,
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    seq: u64,
    offset: u64,
    len: u32,
    samples: u32,
}

/// One stream's spool.
#[derive(Debug)]
pub struct Spool {
    dir: PathBuf,
    log: File,
    log_len: u64,
    entries: VecDeque<Entry>,
    state: SpoolState,
    _lock: File,
}

fn checksum(bytes: &[u8]) -> [u8; CHECKSUM_LEN] {
    let digest = Sha256::digest(bytes);
    let mut out = [0u8; CHECKSUM_LEN];
    out.copy_from_slice(&digest[..CHECKSUM_LEN]);
    out
}

fn sync_dir(dir: &Path) -> io::Result<()> {
    File::open(dir)?.sync_all()
}

impl Spool {
    /// Opens (creating) the spool in `dir`. Returns it with messages about
    /// anything that was dropped (a torn last record, an unreadable state file).
    ///
    /// # Errors
    /// The directory cannot be created or read, or another gateway holds it.
    pub fn open(dir: &Path) -> io::Result<(Self, Vec<String>)> {
        std::fs::create_dir_all(dir)?;
        let lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(dir.join(LOCK))?;
        if lock.try_lock().is_err() {
            return Err(io::Error::other(format!(
                "the spool {} is in use by another gateway",
                dir.display()
            )));
        }
        let mut messages = Vec::new();
        let state = match std::fs::read(dir.join(STATE)) {
            Ok(bytes) => serde_json::from_slice(&bytes).unwrap_or_else(|e| {
                messages.push(format!(
                    "{}: unreadable ({e}); starting from the batches in the log",
                    dir.join(STATE).display()
                ));
                SpoolState::default()
            }),
            Err(e) if e.kind() == io::ErrorKind::NotFound => SpoolState::default(),
            Err(e) => return Err(e),
        };
        let mut log = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(dir.join(LOG))?;
        let mut bytes = Vec::new();
        log.read_to_end(&mut bytes)?;
        let mut spool = Self {
            dir: dir.to_path_buf(),
            log,
            log_len: 0,
            entries: VecDeque::new(),
            state,
            _lock: lock,
        };
        let valid = spool.scan(&bytes, &mut messages);
        if valid < bytes.len() as u64 {
            messages.push(format!(
                "{}: dropped {} bytes after offset {valid}: a torn or corrupt batch record (never acknowledged, so never sent successfully)",
                dir.join(LOG).display(),
                bytes.len() as u64 - valid
            ));
            spool.log.set_len(valid)?;
            spool.log.sync_all()?;
        }
        spool.log_len = valid;
        spool.log.seek(SeekFrom::Start(valid))?;
        Ok((spool, messages))
    }

    /// Indexes the valid records at the start of `bytes`; returns their length.
    fn scan(&mut self, bytes: &[u8], messages: &mut Vec<String>) -> u64 {
        let mut at = 0usize;
        while at < bytes.len() {
            let Some(len_bytes) = bytes.get(at..at + 4) else {
                break;
            };
            let len = u32::from_le_bytes(len_bytes.try_into().unwrap_or([0; 4])) as usize;
            if len > MAX_RECORD {
                break;
            }
            let (start, end) = (at + 4, at + 4 + len);
            let (Some(payload), Some(sum)) =
                (bytes.get(start..end), bytes.get(end..end + CHECKSUM_LEN))
            else {
                break;
            };
            if checksum(payload) != sum {
                break;
            }
            let Ok(frame) = BatchFrame::decode_layout(payload) else {
                break;
            };
            if self.entries.back().is_some_and(|e| frame.seq <= e.seq) {
                messages.push(format!(
                    "{}: batch {} after batch {}; the rest of the log is ignored",
                    self.dir.join(LOG).display(),
                    frame.seq,
                    self.entries.back().map_or(0, |e| e.seq)
                ));
                break;
            }
            self.note(&frame, at as u64, len as u32);
            at = end + CHECKSUM_LEN;
        }
        at as u64
    }

    fn note(&mut self, frame: &BatchFrame, offset: u64, len: u32) {
        self.entries.push_back(Entry {
            seq: frame.seq,
            offset,
            len,
            samples: frame.counts.len() as u32,
        });
        self.state.next_seq = self.state.next_seq.max(frame.seq + 1);
        let last = frame.last_t_s();
        self.state.last_t_s = Some(self.state.last_t_s.map_or(last, |t| t.max(last)));
    }

    /// The persisted state (next sequence number, last time, format, stream id, carry).
    pub fn state(&self) -> &SpoolState {
        &self.state
    }

    /// Sequence number the next spooled batch gets.
    pub fn next_seq(&self) -> u64 {
        self.state.next_seq
    }

    /// Batches spooled and not yet acknowledged.
    pub fn pending(&self) -> usize {
        self.entries.len()
    }

    /// Samples in those batches.
    pub fn pending_samples(&self) -> u64 {
        self.entries.iter().map(|e| u64::from(e.samples)).sum()
    }

    /// Sequence number of the oldest unacknowledged batch.
    pub fn first_pending(&self) -> Option<u64> {
        self.entries.front().map(|e| e.seq)
    }

    /// Appends a batch (its `seq` is assigned here) and fsyncs it; returns the seq.
    ///
    /// # Errors
    /// The write or the fsync failed; the batch is then not in the spool.
    pub fn append(&mut self, mut frame: BatchFrame) -> io::Result<u64> {
        frame.seq = self.state.next_seq;
        let payload = frame.encode();
        let mut record = Vec::with_capacity(payload.len() + 4 + CHECKSUM_LEN);
        record.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        record.extend_from_slice(&payload);
        record.extend_from_slice(&checksum(&payload));
        let written = self
            .log
            .write_all(&record)
            .and_then(|()| self.log.sync_data());
        if let Err(e) = written {
            // Cut off whatever part was written, so the log stays whole.
            let _ = self.log.set_len(self.log_len);
            let _ = self.log.seek(SeekFrom::Start(self.log_len));
            return Err(e);
        }
        let offset = self.log_len;
        self.log_len += record.len() as u64;
        self.note(&frame, offset, payload.len() as u32);
        Ok(frame.seq)
    }

    /// The frame bytes of unacknowledged batch `seq`, if spooled.
    ///
    /// # Errors
    /// Reading the log failed.
    pub fn read(&self, seq: u64) -> io::Result<Option<Vec<u8>>> {
        let Some(first) = self.first_pending() else {
            return Ok(None);
        };
        let Some(entry) = seq
            .checked_sub(first)
            .and_then(|i| self.entries.get(usize::try_from(i).ok()?))
        else {
            return Ok(None);
        };
        debug_assert_eq!(entry.seq, seq);
        let mut bytes = vec![0u8; entry.len as usize];
        self.log.read_exact_at(&mut bytes, entry.offset + 4)?;
        Ok(Some(bytes))
    }

    /// The server committed every batch below `next_seq`: forget them, and
    /// number new batches from at least `next_seq`. Returns how many were dropped.
    ///
    /// # Errors
    /// Writing the state or compacting the log failed (nothing is lost: the
    /// acknowledged batches are then resent and answered as duplicates).
    pub fn acknowledge_below(&mut self, next_seq: u64) -> io::Result<usize> {
        let mut dropped = 0;
        while self.entries.front().is_some_and(|e| e.seq < next_seq) {
            self.entries.pop_front();
            dropped += 1;
        }
        if next_seq > self.state.next_seq && self.entries.is_empty() {
            self.state.next_seq = next_seq;
        }
        if dropped > 0 {
            self.compact()?;
        }
        Ok(dropped)
    }

    fn compact(&mut self) -> io::Result<()> {
        match self.entries.front().copied() {
            None => {
                self.save_state()?;
                self.log.set_len(0)?;
                self.log.seek(SeekFrom::Start(0))?;
                self.log.sync_all()?;
                self.log_len = 0;
            }
            Some(first) if first.offset >= COMPACT_BYTES => {
                self.save_state()?;
                let tmp = self.dir.join(format!("{LOG}.tmp"));
                let mut out = File::create(&tmp)?;
                let mut rest = vec![0u8; (self.log_len - first.offset) as usize];
                self.log.read_exact_at(&mut rest, first.offset)?;
                out.write_all(&rest)?;
                out.sync_all()?;
                std::fs::rename(&tmp, self.dir.join(LOG))?;
                sync_dir(&self.dir)?;
                self.log = OpenOptions::new()
                    .read(true)
                    .write(true)
                    .open(self.dir.join(LOG))?;
                self.log_len = rest.len() as u64;
                self.log.seek(SeekFrom::Start(self.log_len))?;
                for entry in &mut self.entries {
                    entry.offset -= first.offset;
                }
            }
            Some(_) => {}
        }
        Ok(())
    }

    /// Changes the persisted fields other than the sequence number and times,
    /// and writes them.
    ///
    /// # Errors
    /// Writing `state.json` failed.
    pub fn update(&mut self, change: impl FnOnce(&mut SpoolState)) -> io::Result<()> {
        let (next_seq, last_t_s) = (self.state.next_seq, self.state.last_t_s);
        change(&mut self.state);
        self.state.next_seq = next_seq;
        self.state.last_t_s = last_t_s;
        self.save_state()
    }

    fn save_state(&self) -> io::Result<()> {
        let tmp = self.dir.join(format!("{STATE}.tmp"));
        let mut file = File::create(&tmp)?;
        file.write_all(&serde_json::to_vec(&self.state).map_err(io::Error::other)?)?;
        file.sync_all()?;
        std::fs::rename(&tmp, self.dir.join(STATE))?;
        sync_dir(&self.dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "vibrolab-spool-{name}-{}-{}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.subsec_nanos())
        ));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    fn frame(t0_s: f64, n: usize) -> BatchFrame {
        BatchFrame {
            seq: 0,
            t0_s,
            dt_s: 0.01,
            quantum_m_s2: 0.01,
            counts: (0..n as i32).map(|i| [i, -i, 981]).collect(),
        }
    }

    #[test]
    fn batches_survive_a_reopen_until_acknowledged() {
        let dir = dir("reopen");
        {
            let (mut spool, messages) = Spool::open(&dir).unwrap();
            assert!(messages.is_empty());
            for k in 0..5u32 {
                assert_eq!(
                    spool.append(frame(f64::from(k), 100)).unwrap(),
                    u64::from(k)
                );
            }
            assert_eq!(spool.acknowledge_below(2).unwrap(), 2);
            assert_eq!(spool.pending(), 3);
            spool.update(|s| s.carry = b"X: 1.0".to_vec()).unwrap();
        }
        let (mut spool, messages) = Spool::open(&dir).unwrap();
        assert!(messages.is_empty(), "{messages:?}");
        // Batches 0 and 1 are still in the log (no compaction below 8 MiB) and are
        // pending again: resending them is answered as a duplicate, never lost.
        assert_eq!(spool.first_pending(), Some(0));
        assert_eq!(spool.next_seq(), 5);
        assert_eq!(spool.state().carry, b"X: 1.0");
        assert_eq!(spool.state().last_t_s, Some(4.0 + 99.0 * 0.01));
        let bytes = spool.read(3).unwrap().expect("batch 3");
        let back = BatchFrame::decode(&bytes).unwrap();
        assert_eq!((back.seq, back.t0_s, back.counts.len()), (3, 3.0, 100));
        assert_eq!(spool.read(5).unwrap(), None);
        // The server says 4 is next: 0..=3 go; all acknowledged truncates the log.
        spool.acknowledge_below(4).unwrap();
        assert_eq!(spool.first_pending(), Some(4));
        spool.acknowledge_below(5).unwrap();
        assert_eq!(spool.pending(), 0);
        assert_eq!(std::fs::metadata(dir.join(LOG)).unwrap().len(), 0);
        drop(spool);
        // Numbering continues after a restart with an empty log.
        let (mut spool, _) = Spool::open(&dir).unwrap();
        assert_eq!(spool.append(frame(10.0, 1)).unwrap(), 5);
        // A server that has committed more (the spool was lost) moves numbering on.
        spool.acknowledge_below(9).unwrap();
        assert_eq!(spool.append(frame(11.0, 1)).unwrap(), 9);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_torn_or_corrupt_tail_record_is_dropped_with_a_message() {
        let dir = dir("torn");
        {
            let (mut spool, _) = Spool::open(&dir).unwrap();
            for k in 0..3 {
                spool.append(frame(f64::from(k), 50)).unwrap();
            }
        }
        let log = dir.join(LOG);
        let whole = std::fs::read(&log).unwrap();
        let record = whole.len() / 3;
        // A crash mid-write: the last record is cut short.
        std::fs::write(&log, &whole[..whole.len() - 7]).unwrap();
        {
            let (spool, messages) = Spool::open(&dir).unwrap();
            assert_eq!(spool.pending(), 2);
            assert_eq!(messages.len(), 1, "{messages:?}");
            assert!(messages[0].contains("torn or corrupt"), "{messages:?}");
            assert_eq!(std::fs::metadata(&log).unwrap().len(), 2 * record as u64);
            // The lost batch was never acknowledged; its number is reused.
            assert_eq!(spool.next_seq(), 2);
        }
        // A flipped byte inside the second record: its checksum fails.
        let mut bytes = std::fs::read(&log).unwrap();
        bytes[record + 60] ^= 0x40;
        std::fs::write(&log, &bytes).unwrap();
        let (spool, messages) = Spool::open(&dir).unwrap();
        assert_eq!(spool.pending(), 1);
        assert_eq!(messages.len(), 1, "{messages:?}");
        // Garbage as the whole log, and an unreadable state: no panic, messages.
        drop(spool);
        std::fs::write(&log, [0xffu8; 13]).unwrap();
        std::fs::write(dir.join(STATE), b"{not json").unwrap();
        let (spool, messages) = Spool::open(&dir).unwrap();
        assert_eq!(spool.pending(), 0);
        assert_eq!(messages.len(), 2, "{messages:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_second_gateway_cannot_open_the_same_spool() {
        let dir = dir("lock");
        let (_spool, _) = Spool::open(&dir).unwrap();
        let err = Spool::open(&dir).unwrap_err();
        assert!(err.to_string().contains("in use"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_large_acknowledged_prefix_is_compacted() {
        let dir = dir("compact");
        let (mut spool, _) = Spool::open(&dir).unwrap();
        // 40 batches of 20 000 samples: 240 kB each, 9.6 MB in all.
        for k in 0..40 {
            spool.append(frame(f64::from(k) * 200.0, 20_000)).unwrap();
        }
        spool.acknowledge_below(38).unwrap();
        assert!(std::fs::metadata(dir.join(LOG)).unwrap().len() < 600_000);
        let back = BatchFrame::decode(&spool.read(39).unwrap().unwrap()).unwrap();
        assert_eq!(back.seq, 39);
        drop(spool);
        let (spool, messages) = Spool::open(&dir).unwrap();
        assert!(messages.is_empty(), "{messages:?}");
        assert_eq!((spool.first_pending(), spool.next_seq()), (Some(38), 40));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
