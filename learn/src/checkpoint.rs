//! Checkpoints: everything a run needs to continue bit for bit, written
//! atomically (temporary file, fsync, rename, fsync of the directory).
//!
//! Little-endian: magic "GLCK", version u32 (2; 1 is read too), the configuration as TOML
//! (u32 length + UTF-8), updates done u64, parameters, Adam m and v
//! (u32 count + f32 each), Adam steps u64, reward-scaling statistics
//! (mean, var, count f64) and per-environment return f64s, the
//! value-normalization statistics (mean, var, count f64; version 2 on), then per
//! environment: episode u64, steps u64, the current episode's actions
//! (u32 count + f32 each); a CRC-32 of everything before it.
//! Environments are rebuilt by replaying their episode's actions: the kernel
//! is deterministic, so the replay lands on the same bits.

use std::fs;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use crc::{CRC_32_ISO_HDLC, Crc};

use crate::error::TrainError;
use crate::pause::{self, Point};
use crate::ppo::{Adam, RunningMeanStd};

const CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);
const MAGIC: &[u8; 4] = b"GLCK";
const VERSION: u32 = 2;

/// One environment's place in its episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvCheckpoint {
    /// Episodes started (the current one included).
    pub episode: u64,
    /// Steps since the run began.
    pub steps: u64,
    /// Actions of the current episode.
    pub episode_actions: Vec<f32>,
}

/// The state of a run between two updates.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The run's configuration (TOML).
    pub config_toml: String,
    /// Updates completed.
    pub updates: u64,
    /// Parameters.
    pub params: Vec<f32>,
    /// Optimizer state.
    pub adam: Adam,
    /// Reward scaling statistics.
    pub reward_rms: RunningMeanStd,
    /// Per-environment discounted returns of the reward scaling.
    pub reward_returns: Vec<f64>,
    /// Value-normalization statistics (the default where the run has none).
    pub value_rms: RunningMeanStd,
    /// Environments.
    pub envs: Vec<EnvCheckpoint>,
}

struct ByteWriter(Vec<u8>);

impl ByteWriter {
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32s(&mut self, v: &[f32]) {
        self.u32(v.len() as u32);
        for x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
}

struct ByteReader<'a>(&'a [u8], usize);

impl ByteReader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let s = self
            .0
            .get(self.1..self.1 + n)
            .ok_or("the checkpoint is truncated")?;
        self.1 += n;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn f32s(&mut self) -> Result<Vec<f32>, String> {
        let n = self.u32()? as usize;
        let b = self.take(4 * n)?;
        Ok(b.chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect())
    }
}

impl Checkpoint {
    /// The encoded bytes.
    pub(crate) fn to_bytes(&self) -> Vec<u8> {
        let mut w = ByteWriter(MAGIC.to_vec());
        w.u32(VERSION);
        w.u32(self.config_toml.len() as u32);
        w.0.extend_from_slice(self.config_toml.as_bytes());
        w.u64(self.updates);
        w.f32s(&self.params);
        w.f32s(&self.adam.m);
        w.f32s(&self.adam.v);
        w.u64(self.adam.t);
        w.f64(self.adam.eps as f64);
        w.f64(self.reward_rms.mean);
        w.f64(self.reward_rms.var);
        w.f64(self.reward_rms.count);
        w.u32(self.reward_returns.len() as u32);
        for r in &self.reward_returns {
            w.f64(*r);
        }
        w.f64(self.value_rms.mean);
        w.f64(self.value_rms.var);
        w.f64(self.value_rms.count);
        w.u32(self.envs.len() as u32);
        for e in &self.envs {
            w.u64(e.episode);
            w.u64(e.steps);
            w.f32s(&e.episode_actions);
        }
        let crc = CRC32.checksum(&w.0);
        w.u32(crc);
        w.0
    }

    /// Decodes a checkpoint; every defect is an error naming it.
    pub fn from_bytes(b: &[u8]) -> Result<Self, TrainError> {
        Self::decode(b).map_err(|problem| TrainError::Checkpoint {
            path: None,
            problem,
        })
    }

    fn decode(b: &[u8]) -> Result<Self, String> {
        if b.len() < 12 || &b[..4] != MAGIC {
            return Err("not a glide checkpoint".into());
        }
        let (body, crc) = b.split_at(b.len() - 4);
        let stored = u32::from_le_bytes(crc.try_into().expect("4 bytes"));
        if CRC32.checksum(body) != stored {
            return Err("the checkpoint is corrupted (checksum mismatch)".into());
        }
        let mut r = ByteReader(body, 4);
        let version = r.u32()?;
        if version != VERSION && version != 1 {
            return Err(format!("checkpoint version {version} is not supported"));
        }
        let n = r.u32()? as usize;
        let config_toml =
            String::from_utf8(r.take(n)?.to_vec()).map_err(|_| "bad configuration text")?;
        let updates = r.u64()?;
        let params = r.f32s()?;
        let m = r.f32s()?;
        let v = r.f32s()?;
        let t = r.u64()?;
        let eps = r.f64()? as f32;
        let reward_rms = RunningMeanStd {
            mean: r.f64()?,
            var: r.f64()?,
            count: r.f64()?,
        };
        let k = r.u32()? as usize;
        let reward_returns = (0..k).map(|_| r.f64()).collect::<Result<_, _>>()?;
        let value_rms = if version >= 2 {
            RunningMeanStd {
                mean: r.f64()?,
                var: r.f64()?,
                count: r.f64()?,
            }
        } else {
            RunningMeanStd::default()
        };
        let e = r.u32()? as usize;
        let mut envs = Vec::with_capacity(e.min(4096));
        for _ in 0..e {
            envs.push(EnvCheckpoint {
                episode: r.u64()?,
                steps: r.u64()?,
                episode_actions: r.f32s()?,
            });
        }
        if r.1 != body.len() {
            return Err("the checkpoint has trailing bytes".into());
        }
        if m.len() != params.len() || v.len() != params.len() {
            return Err("the checkpoint's optimizer state does not match its parameters".into());
        }
        Ok(Self {
            config_toml,
            updates,
            params,
            adam: Adam { m, v, t, eps },
            reward_rms,
            reward_returns,
            value_rms,
            envs,
        })
    }

    /// Writes atomically to `path`.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        write_atomic_pausing(path, &self.to_bytes(), Some(Point::Checkpoint))
    }

    /// Reads `path`.
    pub fn load(path: &Path) -> Result<Self, TrainError> {
        let bytes = fs::read(path).map_err(|e| TrainError::io(path, e))?;
        Self::decode(&bytes).map_err(|problem| TrainError::Checkpoint {
            path: Some(path.to_path_buf()),
            problem,
        })
    }
}

/// Writes `bytes` to `path` so that a crash leaves the old file or the new
/// one, never a mix: a temporary file beside it (a name no other writer
/// uses), fsync, rename, fsync of the directory. Any failure is returned and
/// the temporary file removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_pausing(path, bytes, None)
}

/// [`write_atomic`], stopping at `pause` half-way through the temporary file.
pub(crate) fn write_atomic_pausing(
    path: &Path,
    bytes: &[u8],
    pause: Option<Point>,
) -> std::io::Result<()> {
    replace_atomically(path, TEMPORARY_SUFFIX, |tmp| {
        let mut f = fs::File::create(tmp)?;
        let (first, second) = bytes.split_at(bytes.len() / 2);
        f.write_all(first)?;
        if let Some(point) = pause {
            f.flush()?;
            pause::reached(point);
        }
        f.write_all(second)
    })
}

/// Replaces `path` with what `write` puts into a temporary file beside it
/// (named `.<name>.<pid>-<k><suffix>`, unique among this process's writers and
/// any other's): `write`, fsync, rename, fsync of the directory. A crash
/// leaves the old file or the new one; any failure is returned and the
/// temporary file removed.
pub fn replace_atomically(
    path: &Path,
    suffix: &str,
    write: impl FnOnce(&Path) -> std::io::Result<()>,
) -> std::io::Result<()> {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let k = NEXT.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}-{k}{suffix}", std::process::id()));
    let result = (|| {
        write(&tmp)?;
        fs::File::open(&tmp)?.sync_all()?;
        fs::rename(&tmp, path)?;
        sync_directory(path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// How the temporary files of [`write_atomic`] end; a crash can leave them
/// behind, and [`remove_temporaries`] removes them.
const TEMPORARY_SUFFIX: &str = ".tmp";

/// Removes the temporary files an interrupted [`write_atomic`] left in `dir`.
pub(crate) fn remove_temporaries(dir: &Path) -> std::io::Result<()> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Ok(());
    };
    for entry in entries {
        let path = entry?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        if name.is_some_and(|n| n.starts_with('.') && n.ends_with(TEMPORARY_SUFFIX)) {
            fs::remove_file(&path)?;
        }
    }
    Ok(())
}

/// Makes a rename in `path`'s directory durable.
fn sync_directory(path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        fs::File::open(dir)?.sync_all()?;
    }
    #[cfg(not(unix))]
    let _ = path; // directories cannot be opened for fsync here; the rename stands
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Concurrent writers of one file never mix (each has its own temporary
    /// file): the result is one writer's bytes, and nothing is left behind.
    #[test]
    fn concurrent_atomic_writes_never_mix() {
        let dir = std::env::temp_dir().join(format!("glide-atomic-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("file.bin");
        let contents: Vec<Vec<u8>> = (0..6u8).map(|k| vec![k; 200_000 + k as usize]).collect();
        std::thread::scope(|s| {
            for c in &contents {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_atomic(path, c).unwrap();
                    }
                });
            }
        });
        let got = fs::read(&path).unwrap();
        assert!(contents.contains(&got), "a mix of writers");
        let names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["file.bin"]);
        // A failure is returned, not a panic, and leaves no temporary file.
        let missing = dir.join("no-such-dir").join("x.bin");
        assert!(write_atomic(&missing, b"x").is_err());
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn round_trip_and_corruption() {
        let c = Checkpoint {
            config_toml: "name = \"x\"".into(),
            updates: 3,
            params: vec![1.0, -2.5],
            adam: Adam {
                m: vec![0.1, 0.2],
                v: vec![0.3, 0.4],
                t: 7,
                eps: 1e-5,
            },
            reward_rms: RunningMeanStd::default(),
            reward_returns: vec![0.5, -1.0],
            value_rms: RunningMeanStd {
                mean: -3.5,
                var: 2.0,
                count: 77.0,
            },
            envs: vec![EnvCheckpoint {
                episode: 2,
                steps: 99,
                episode_actions: vec![0.25; 6],
            }],
        };
        let b = c.to_bytes();
        assert_eq!(Checkpoint::from_bytes(&b).unwrap(), c);
        let mut bad = b.clone();
        bad[20] ^= 1;
        assert!(
            Checkpoint::from_bytes(&bad)
                .unwrap_err()
                .to_string()
                .contains("corrupted")
        );
        assert!(Checkpoint::from_bytes(&b[..10]).is_err());
        assert!(
            Checkpoint::from_bytes(b"hello world!")
                .unwrap_err()
                .to_string()
                .contains("not a glide")
        );
    }
}
