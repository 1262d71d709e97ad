//! TensorBoard event files beside `metrics.csv`: every column of each
//! update's row as a scalar (`glide/<column>`, at the step `env_steps`), so
//! that `tensorboard --logdir runs` shows a run, or a sweep's runs, while
//! they train. The CSV stays the record; the events are a view of it.
//!
//! The format is TensorFlow's record file of `Event` protobufs: each record
//! `length (u64 LE)`, the masked CRC-32C of the length, the event's bytes,
//! their masked CRC-32C; an event holds its wall time (f64 seconds), its step
//! and a `Summary` of tagged float values (`simple_value`). The first event
//! names the file's version, `brain.Event:2`; the second is a session start
//! at step 0, on which a TensorBoard already watching the run drops what it
//! had read before (the run's events are rewritten from `metrics.csv` at each
//! start, `run.rs`). Written by hand: four message types, a few fields each.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::protobuf::{bytes, fixed32, fixed64, string, varint_field};

/// An open event file.
pub(crate) struct EventWriter {
    file: File,
    path: PathBuf,
}

impl EventWriter {
    /// A new event file in `dir`, `events.out.tfevents.<seconds>.glide.<pid>`
    /// (the name TensorBoard looks for), with its version event.
    pub fn create(dir: &Path) -> io::Result<Self> {
        let now = wall_time();
        let path = dir.join(format!(
            "events.out.tfevents.{}.glide.{}",
            now as u64,
            std::process::id()
        ));
        let file = File::options().create_new(true).write(true).open(&path)?;
        let mut w = Self { file, path };
        let mut event = Vec::new();
        fixed64(&mut event, 1, now);
        string(&mut event, 3, "brain.Event:2");
        w.record(&event)?;
        // SessionLog { status: START } at step 0: a reader purges its older
        // points of every step from 0 on.
        let mut start = Vec::new();
        fixed64(&mut start, 1, now);
        varint_field(&mut start, 2, 0);
        let mut session = Vec::new();
        varint_field(&mut session, 1, SESSION_START);
        bytes(&mut start, 7, &session);
        w.record(&start)?;
        Ok(w)
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// One event at `step` holding each `(tag, value)` as a scalar, flushed
    /// (a crash loses at most the event being written).
    pub fn scalars(&mut self, step: u64, values: &[(&str, f64)]) -> io::Result<()> {
        let mut summary = Vec::new();
        for (tag, v) in values {
            let mut value = Vec::new();
            string(&mut value, 1, tag);
            fixed32(&mut value, 2, *v as f32);
            bytes(&mut summary, 1, &value);
        }
        let mut event = Vec::new();
        fixed64(&mut event, 1, wall_time());
        varint_field(&mut event, 2, step);
        bytes(&mut event, 5, &summary);
        self.record(&event)
    }

    /// Each numeric cell of a `metrics.csv` row under its column's name, at
    /// the row's `env_steps`; empty cells (means of no episodes) are left out.
    pub(crate) fn csv_row(&mut self, columns: &[&str], row: &str) -> io::Result<()> {
        let cells: Vec<&str> = row.split(',').collect();
        let step = columns
            .iter()
            .position(|c| *c == "env_steps")
            .and_then(|i| cells.get(i)?.parse().ok())
            .unwrap_or(0);
        let tags: Vec<String> = columns.iter().map(|c| format!("glide/{c}")).collect();
        let values: Vec<(&str, f64)> = tags
            .iter()
            .zip(&cells)
            .filter_map(|(t, c)| Some((t.as_str(), c.parse::<f64>().ok()?)))
            .collect();
        self.scalars(step, &values)
    }

    fn record(&mut self, data: &[u8]) -> io::Result<()> {
        let len = (data.len() as u64).to_le_bytes();
        let mut out = Vec::with_capacity(data.len() + 16);
        out.extend_from_slice(&len);
        out.extend_from_slice(&masked_crc(&len).to_le_bytes());
        out.extend_from_slice(data);
        out.extend_from_slice(&masked_crc(data).to_le_bytes());
        self.file.write_all(&out)?;
        self.file.flush()
    }
}

/// `SessionLog.SessionStatus.START`.
const SESSION_START: u64 = 1;

/// Seconds since the Unix epoch (0 before it).
fn wall_time() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// TensorFlow's masked CRC-32C: rotated right by 15, plus a constant.
fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISCSI).checksum(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CRC-32C's check value, and TensorFlow's mask of it.
    #[test]
    fn the_crc_is_crc32c_masked() {
        let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISCSI).checksum(b"123456789");
        assert_eq!(crc, 0xe306_9283);
        assert_eq!(
            masked_crc(b"123456789"),
            0xe306_9283u32.rotate_right(15).wrapping_add(0xa282_ead8)
        );
    }
}
