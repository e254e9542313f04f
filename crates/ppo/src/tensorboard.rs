//! TensorBoard event files, as stable-baselines3's `tensorboard_log` writes them: a run's
//! scalars (the `progress.csv` figures) per environment step in
//! `events.out.tfevents.<unix time>.<host>`, which `tensorboard --logdir runs/` shows.
//!
//! The format: TFRecord framing (a little-endian u64 length, its masked CRC-32C, the data,
//! the data's masked CRC-32C) around protobuf `Event` messages; the first carries the file
//! version, each later one a `Summary` of scalar values. [`read_scalars`] reads a file back.

use crate::callbacks::{PROGRESS_COLUMNS, progress_row};
use crate::learn::{Callback, Control, LearnError};
use crate::trainer::{IterationLog, Trainer};
use env::Env;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// TensorBoard's `Event` message (the fields used here).
#[derive(Clone, PartialEq, prost::Message)]
struct Event {
    #[prost(double, tag = "1")]
    wall_time: f64,
    #[prost(int64, tag = "2")]
    step: i64,
    #[prost(oneof = "What", tags = "3, 5")]
    what: Option<What>,
}

/// What an event carries.
#[derive(Clone, PartialEq, prost::Oneof)]
enum What {
    #[prost(string, tag = "3")]
    FileVersion(String),
    #[prost(message, tag = "5")]
    Summary(Summary),
}

/// TensorBoard's `Summary`: a list of tagged values.
#[derive(Clone, PartialEq, prost::Message)]
struct Summary {
    #[prost(message, repeated, tag = "1")]
    value: Vec<SummaryValue>,
}

/// One tagged scalar (`Summary.Value` with its `simple_value`).
#[derive(Clone, PartialEq, prost::Message)]
struct SummaryValue {
    #[prost(string, tag = "1")]
    tag: String,
    #[prost(float, tag = "2")]
    simple_value: f32,
}

/// TFRecord's masked CRC-32C.
fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// An open event file.
pub struct EventWriter {
    file: std::fs::File,
    path: PathBuf,
}

impl EventWriter {
    /// Creates a new event file in `dir` (created if needed) and writes its version record.
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let host = std::env::var("HOSTNAME").unwrap_or_else(|_| "localhost".into());
        let stamp = now();
        let path = dir.join(format!(
            "events.out.tfevents.{}.{host}.{}",
            stamp as u64,
            std::process::id()
        ));
        let mut writer = EventWriter {
            file: std::fs::File::create(&path)?,
            path,
        };
        writer.write(&Event {
            wall_time: stamp,
            step: 0,
            what: Some(What::FileVersion("brain.Event:2".into())),
        })?;
        Ok(writer)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes one event of scalars at `step` and flushes it (a killed run keeps what it wrote).
    pub fn scalars(&mut self, step: i64, values: &[(&str, f64)]) -> std::io::Result<()> {
        let value = values
            .iter()
            .filter(|(_, v)| v.is_finite())
            .map(|(tag, v)| SummaryValue {
                tag: (*tag).to_string(),
                simple_value: *v as f32,
            })
            .collect();
        self.write(&Event {
            wall_time: now(),
            step,
            what: Some(What::Summary(Summary { value })),
        })
    }

    fn write(&mut self, event: &Event) -> std::io::Result<()> {
        let data = prost::Message::encode_to_vec(event);
        let len = (data.len() as u64).to_le_bytes();
        let mut record = Vec::with_capacity(data.len() + 16);
        record.extend_from_slice(&len);
        record.extend_from_slice(&masked_crc(&len).to_le_bytes());
        record.extend_from_slice(&data);
        record.extend_from_slice(&masked_crc(&data).to_le_bytes());
        self.file.write_all(&record)?;
        self.file.flush()
    }
}

/// The scalars of an event file as (step, tag, value), in file order; checks every record's
/// checksums. The error names the file and the byte offset.
pub fn read_scalars(path: &Path) -> Result<Vec<(i64, String, f32)>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let bad = |at: usize, what: &str| format!("{}: byte {at}: {what}", path.display());
    let mut scalars = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let header = bytes
            .get(at..at + 12)
            .ok_or_else(|| bad(at, "cut record header"))?;
        let len_bytes: [u8; 8] = header[..8].try_into().expect("8 bytes");
        if masked_crc(&len_bytes).to_le_bytes() != header[8..12] {
            return Err(bad(at, "length checksum"));
        }
        let len = usize::try_from(u64::from_le_bytes(len_bytes)).map_err(|_| bad(at, "length"))?;
        let data = bytes
            .get(at + 12..at + 12 + len)
            .ok_or_else(|| bad(at, "cut record"))?;
        let crc = bytes
            .get(at + 12 + len..at + 16 + len)
            .ok_or_else(|| bad(at, "cut record checksum"))?;
        if masked_crc(data).to_le_bytes() != crc {
            return Err(bad(at, "data checksum"));
        }
        let event: Event =
            prost::Message::decode(data).map_err(|e| bad(at, &format!("not an event: {e}")))?;
        if let Some(What::Summary(s)) = event.what {
            scalars.extend(
                s.value
                    .into_iter()
                    .map(|v| (event.step, v.tag, v.simple_value)),
            );
        }
        at += 16 + len;
    }
    Ok(scalars)
}

/// Writes every iteration's `progress.csv` figures (but the step count, which is the
/// event's step) to an event file.
pub struct TensorBoardLog {
    writer: EventWriter,
}

impl TensorBoardLog {
    /// A new event file in `dir`.
    pub fn create(dir: &Path) -> Result<Self, LearnError> {
        let writer = EventWriter::create(dir)
            .map_err(|e| LearnError::callback(format!("cannot create {}", dir.display()), e))?;
        Ok(TensorBoardLog { writer })
    }
}

impl<E: Env> Callback<E> for TensorBoardLog {
    fn on_iteration(
        &mut self,
        _: &Trainer<E>,
        log: &IterationLog,
        _: u64,
    ) -> Result<Control, LearnError> {
        let row = progress_row(log);
        let values: Vec<(&str, f64)> = PROGRESS_COLUMNS.iter().copied().zip(row).skip(1).collect();
        self.writer
            .scalars(log.timesteps as i64, &values)
            .map_err(|e| {
                LearnError::callback(format!("cannot write {}", self.writer.path().display()), e)
            })?;
        Ok(Control::Continue)
    }
}
