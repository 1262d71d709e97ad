//! Byte encoding of the messages: versioned, little-endian, CRC-protected.
//!
//! ```text
//! offset  size  field
//! 0       2     magic "GL"
//! 2       1     kind: 1 report, 2 broadcast
//! 3       1     format version (2)
//! 4       ...   payload (below)
//! end-4   4     CRC-32 (IEEE 802.3, as zlib's crc32) of every byte before it
//! ```
//! Report payload: `uav u8, step u32, status u8, position 3 x f32, velocity 3 x f32,
//! energy f32, targets_destroyed u32 mask, sightings u8, then per sighting: index u8,
//! state u8 (1 found, 2 destroyed), x f32, y f32`.
//! Broadcast payload: `step u32, uavs u8, then per UAV: heard_step u32, status u8,
//! position 3 x f32, velocity 3 x f32, energy f32; targets u8, targets_destroyed u32 mask,
//! mines u8, then per mine: state u8 (0 unknown, 1 found, 2 destroyed), x f32, y f32`
//! (x, y are 0 for an unknown mine).
//! A message carries at most [`WIRE_MAX_TARGETS`] (32) targets, since its
//! masks are 32 bits, and at most 255 UAVs and mines (its counts are bytes);
//! a decoder refuses more than the capacities of the type it decodes into.
//! A UAV's status is 0 destroyed, 1 flying, 2 landed (home); its energy is the
//! battery's charge in joules, `+inf` without batteries (never NaN or negative).
//!
//! Version 2 added the landed status and the energy (version 1 had a live flag
//! and no energy); a version-1 message is refused with
//! [`DecodeError::UnsupportedVersion`].

use core::fmt;

use crc::{CRC_32_ISO_HDLC, Crc};
use glam::Vec3;
use heapless::Vec;

use super::message::{Broadcast, KnownMine, MineSighting, Report, UavRecord};
use crate::state::UavStatus;
use crate::step::events::EntitySet;
use crate::{MAX_ENTITIES, MAX_MINES, MAX_UAVS};

const CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);
/// The two magic bytes that start every message.
pub const MAGIC: [u8; 2] = *b"GL";
/// The format version this code writes and reads.
pub const VERSION: u8 = 2;
const KIND_REPORT: u8 = 1;
const KIND_BROADCAST: u8 = 2;
const HEADER: usize = 4;
const TRAILER: usize = 4;
const SIGHTING: usize = 1 + 1 + 8;
const UAV_RECORD: usize = 4 + 1 + 24 + 4;
const MINE_RECORD: usize = 1 + 8;
const REPORT_FIXED: usize = 1 + 4 + 1 + 24 + 4 + 4 + 1;
const BROADCAST_FIXED: usize = 4 + 1 + 1 + 4 + 1;
/// Most targets a message carries: its target masks are 32 bits.
pub const WIRE_MAX_TARGETS: usize = 32;

/// Longest encoded report of a mission of `mines` mines, bytes.
pub const fn max_report_len(mines: usize) -> usize {
    HEADER + REPORT_FIXED + SIGHTING * mines + TRAILER
}

/// Longest encoded broadcast of a mission of `uavs` UAVs and `mines` mines, bytes.
pub const fn max_broadcast_len(uavs: usize, mines: usize) -> usize {
    HEADER + BROADCAST_FIXED + UAV_RECORD * uavs + MINE_RECORD * mines + TRAILER
}

/// Longest encoded report at the default capacities, bytes.
pub const MAX_REPORT_LEN: usize = max_report_len(MAX_MINES);
/// Longest encoded broadcast at the default capacities, bytes.
pub const MAX_BROADCAST_LEN: usize = max_broadcast_len(MAX_UAVS, MAX_MINES);

/// A message that cannot be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// The message does not fit the caller's buffer.
    BufferTooSmall {
        /// Bytes the message needs.
        needed: usize,
        /// Bytes the buffer holds.
        capacity: usize,
    },
    /// A target index the format cannot carry ([`WIRE_MAX_TARGETS`]).
    TooManyTargets {
        /// Targets of the message (a broadcast's count, or a report's
        /// highest destroyed target index plus one).
        targets: usize,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::BufferTooSmall { needed, capacity } => {
                write!(f, "message needs {needed} bytes, buffer holds {capacity}")
            }
            Self::TooManyTargets { targets } => write!(
                f,
                "the message has {targets} targets; the wire format carries at most {WIRE_MAX_TARGETS}"
            ),
        }
    }
}

impl core::error::Error for EncodeError {}

/// Why bytes are not a valid message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// Fewer bytes than the message needs.
    Truncated {
        /// Bytes needed so far.
        needed: usize,
        /// Bytes given.
        got: usize,
    },
    /// The first two bytes are not "GL".
    BadMagic,
    /// Not the kind of message asked for (1 report, 2 broadcast).
    WrongKind {
        /// Kind byte found.
        found: u8,
    },
    /// A format version this code does not read.
    UnsupportedVersion {
        /// Version byte found.
        found: u8,
    },
    /// The CRC-32 does not match: the bytes were corrupted.
    Checksum {
        /// CRC stored in the message.
        stored: u32,
        /// CRC of the bytes received.
        computed: u32,
    },
    /// A count exceeds the capacity of the type decoded into (or the wire's 32 targets).
    CountOverCapacity {
        /// Which count.
        field: &'static str,
        /// Value found.
        value: u8,
        /// Capacity.
        capacity: usize,
    },
    /// A field holds a value outside its domain (bad flag, index, state, mask bit, or a non-finite number).
    BadValue {
        /// Which field.
        field: &'static str,
    },
    /// Bytes left over after the message.
    TrailingBytes {
        /// Extra bytes.
        extra: usize,
    },
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Truncated { needed, got } => {
                write!(
                    f,
                    "truncated message: needs at least {needed} bytes, got {got}"
                )
            }
            Self::BadMagic => f.write_str("not a glide message (bad magic)"),
            Self::WrongKind { found } => write!(f, "unexpected message kind {found}"),
            Self::UnsupportedVersion { found } => {
                write!(
                    f,
                    "message format version {found} is not supported (this build reads {VERSION})"
                )
            }
            Self::Checksum { stored, computed } => write!(
                f,
                "checksum mismatch: stored {stored:#010x}, computed {computed:#010x}"
            ),
            Self::CountOverCapacity {
                field,
                value,
                capacity,
            } => write!(f, "{field} = {value} exceeds the capacity of {capacity}"),
            Self::BadValue { field } => write!(f, "invalid value in field {field}"),
            Self::TrailingBytes { extra } => {
                write!(f, "{extra} bytes after the end of the message")
            }
        }
    }
}

impl core::error::Error for DecodeError {}

/// Appends little-endian values to a caller's buffer.
struct Writer<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl Writer<'_> {
    fn put(&mut self, bytes: &[u8]) {
        // Callers size the buffer first; this never goes out of bounds.
        self.buf[self.len..self.len + bytes.len()].copy_from_slice(bytes);
        self.len += bytes.len();
    }
    fn u8(&mut self, v: u8) {
        self.put(&[v]);
    }
    fn u32(&mut self, v: u32) {
        self.put(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    fn vec3(&mut self, v: Vec3) {
        self.f32(v.x);
        self.f32(v.y);
        self.f32(v.z);
    }
    fn finish(mut self) -> usize {
        let crc = CRC32.checksum(&self.buf[..self.len]);
        self.u32(crc);
        self.len
    }
}

/// Reads little-endian values, never past the end.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self.pos + n;
        let got = self
            .bytes
            .get(self.pos..end)
            .ok_or(DecodeError::Truncated {
                needed: end + TRAILER,
                got: self.bytes.len() + TRAILER,
            })?;
        self.pos = end;
        Ok(got)
    }
    fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, DecodeError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn f32(&mut self, field: &'static str) -> Result<f32, DecodeError> {
        let v = f32::from_bits(self.u32()?);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(DecodeError::BadValue { field })
        }
    }
    fn vec3(&mut self, field: &'static str) -> Result<Vec3, DecodeError> {
        Ok(Vec3::new(
            self.f32(field)?,
            self.f32(field)?,
            self.f32(field)?,
        ))
    }
    /// A battery charge: not NaN, not negative; `+inf` means no battery.
    fn energy(&mut self, field: &'static str) -> Result<f32, DecodeError> {
        let v = f32::from_bits(self.u32()?);
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(DecodeError::BadValue { field })
        }
    }
    fn status(&mut self, field: &'static str) -> Result<UavStatus, DecodeError> {
        status_from_code(self.u8()?).ok_or(DecodeError::BadValue { field })
    }
    fn count(&mut self, field: &'static str, capacity: usize) -> Result<usize, DecodeError> {
        let value = self.u8()?;
        if value as usize > capacity {
            return Err(DecodeError::CountOverCapacity {
                field,
                value,
                capacity,
            });
        }
        Ok(value as usize)
    }
}

/// A writer over `buf` with the header of `kind` written, once `buf` holds `needed` bytes.
fn start(buf: &mut [u8], needed: usize, kind: u8) -> Result<Writer<'_>, EncodeError> {
    if buf.len() < needed {
        return Err(EncodeError::BufferTooSmall {
            needed,
            capacity: buf.len(),
        });
    }
    let mut w = Writer { buf, len: 0 };
    w.put(&MAGIC);
    w.u8(kind);
    w.u8(VERSION);
    Ok(w)
}

/// The byte at `offset`, or the truncation error.
fn byte_at(bytes: &[u8], offset: usize) -> Result<u8, DecodeError> {
    bytes.get(offset).copied().ok_or(DecodeError::Truncated {
        needed: offset + 1,
        got: bytes.len(),
    })
}

/// Total length the counts inside `bytes` announce.
fn announced_len(bytes: &[u8], kind: u8) -> Result<usize, DecodeError> {
    Ok(if kind == KIND_REPORT {
        let sightings = byte_at(bytes, HEADER + REPORT_FIXED - 1)? as usize;
        HEADER + REPORT_FIXED + SIGHTING * sightings + TRAILER
    } else {
        let uavs = byte_at(bytes, HEADER + 4)? as usize;
        let mines = byte_at(bytes, HEADER + 4 + 1 + UAV_RECORD * uavs + 1 + 4)? as usize;
        HEADER + BROADCAST_FIXED + UAV_RECORD * uavs + MINE_RECORD * mines + TRAILER
    })
}

/// Checks header, length and CRC, in that order; returns a reader over the payload.
fn open(bytes: &[u8], kind: u8) -> Result<Reader<'_>, DecodeError> {
    if bytes.len() < HEADER {
        return Err(DecodeError::Truncated {
            needed: HEADER,
            got: bytes.len(),
        });
    }
    if bytes[..2] != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    if bytes[2] != kind {
        return Err(DecodeError::WrongKind { found: bytes[2] });
    }
    if bytes[3] != VERSION {
        return Err(DecodeError::UnsupportedVersion { found: bytes[3] });
    }
    let needed = announced_len(bytes, kind)?;
    if bytes.len() < needed {
        return Err(DecodeError::Truncated {
            needed,
            got: bytes.len(),
        });
    }
    if bytes.len() > needed {
        return Err(DecodeError::TrailingBytes {
            extra: bytes.len() - needed,
        });
    }
    let (body, crc) = bytes.split_at(needed - TRAILER);
    let stored = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
    let computed = CRC32.checksum(body);
    if stored != computed {
        return Err(DecodeError::Checksum { stored, computed });
    }
    Ok(Reader {
        bytes: body,
        pos: HEADER,
    })
}

fn close(r: Reader<'_>) -> Result<(), DecodeError> {
    let extra = r.bytes.len() - r.pos;
    if extra == 0 {
        Ok(())
    } else {
        Err(DecodeError::TrailingBytes { extra })
    }
}

/// A UAV status's code on the wire (and in the C ABI): 0 destroyed, 1 flying, 2 landed.
pub const fn status_code(s: UavStatus) -> u8 {
    match s {
        UavStatus::Destroyed => 0,
        UavStatus::Operational => 1,
        UavStatus::Landed => 2,
    }
}

/// The status of a wire code, if it is one ([`status_code`]).
pub const fn status_from_code(code: u8) -> Option<UavStatus> {
    match code {
        0 => Some(UavStatus::Destroyed),
        1 => Some(UavStatus::Operational),
        2 => Some(UavStatus::Landed),
        _ => None,
    }
}

fn check_mask(mask: u32, count: usize, field: &'static str) -> Result<EntitySet, DecodeError> {
    if count < 32 && mask >> count != 0 {
        return Err(DecodeError::BadValue { field });
    }
    Ok(EntitySet::from_bits(u64::from(mask)))
}

/// A target mask as the wire writes it.
fn wire_mask(set: EntitySet) -> Result<u32, EncodeError> {
    u32::try_from(set.bits()).map_err(|_| EncodeError::TooManyTargets {
        targets: 64 - set.bits().leading_zeros() as usize,
    })
}

impl<const MINES: usize> Report<MINES> {
    /// Encoded length, bytes.
    pub fn encoded_len(&self) -> usize {
        HEADER + REPORT_FIXED + SIGHTING * self.mines.len() + TRAILER
    }

    /// Writes the report into `buf`; returns the bytes written.
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let mask = wire_mask(self.targets_destroyed)?;
        let mut w = start(buf, self.encoded_len(), KIND_REPORT)?;
        w.u8(self.uav);
        w.u32(self.step);
        w.u8(status_code(self.status));
        w.vec3(self.position);
        w.vec3(self.velocity);
        w.f32(self.energy_j);
        w.u32(mask);
        w.u8(self.mines.len() as u8);
        for s in &self.mines {
            w.u8(s.index);
            w.u8(if s.destroyed { 2 } else { 1 });
            w.f32(s.position[0]);
            w.f32(s.position[1]);
        }
        Ok(w.finish())
    }

    /// Reads a report; every defect is an error, never a panic. Its UAV index
    /// is below [`MAX_ENTITIES`], its sightings at most `MINES`.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let mut r = open(bytes, KIND_REPORT)?;
        let uav = r.u8()?;
        if uav as usize >= MAX_ENTITIES {
            return Err(DecodeError::BadValue { field: "uav" });
        }
        let step = r.u32()?;
        let status = r.status("status")?;
        let position = r.vec3("position")?;
        let velocity = r.vec3("velocity")?;
        let energy_j = r.energy("energy")?;
        let targets_destroyed = check_mask(r.u32()?, WIRE_MAX_TARGETS, "targets_destroyed")?;
        let n = r.count("sightings", MINES)?;
        let mut mines = Vec::new();
        for _ in 0..n {
            let index = r.u8()?;
            if index as usize >= MINES {
                return Err(DecodeError::BadValue {
                    field: "sighting.index",
                });
            }
            let destroyed = match r.u8()? {
                1 => false,
                2 => true,
                _ => {
                    return Err(DecodeError::BadValue {
                        field: "sighting.state",
                    });
                }
            };
            let position = [r.f32("sighting.position")?, r.f32("sighting.position")?];
            let _ = mines.push(MineSighting {
                index,
                position,
                destroyed,
            });
        }
        close(r)?;
        Ok(Self {
            uav,
            step,
            status,
            energy_j,
            position,
            velocity,
            mines,
            targets_destroyed,
        })
    }
}

impl<const UAVS: usize, const MINES: usize> Broadcast<UAVS, MINES> {
    /// Encoded length, bytes.
    pub fn encoded_len(&self) -> usize {
        HEADER
            + BROADCAST_FIXED
            + UAV_RECORD * self.uavs.len()
            + MINE_RECORD * self.mines.len()
            + TRAILER
    }

    /// Writes the broadcast into `buf`; returns the bytes written.
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let targets = usize::from(self.num_targets);
        if targets > WIRE_MAX_TARGETS {
            return Err(EncodeError::TooManyTargets { targets });
        }
        let mask = wire_mask(self.targets_destroyed)?;
        let mut w = start(buf, self.encoded_len(), KIND_BROADCAST)?;
        w.u32(self.step);
        w.u8(self.uavs.len() as u8);
        for u in &self.uavs {
            w.u32(u.heard_step);
            w.u8(status_code(u.status));
            w.vec3(u.position);
            w.vec3(u.velocity);
            w.f32(u.energy_j);
        }
        w.u8(self.num_targets);
        w.u32(mask);
        w.u8(self.mines.len() as u8);
        for m in &self.mines {
            let (state, [x, y]) = match *m {
                KnownMine::Unknown => (0, [0.0, 0.0]),
                KnownMine::Found(p) => (1, p),
                KnownMine::Destroyed(p) => (2, p),
            };
            w.u8(state);
            w.f32(x);
            w.f32(y);
        }
        Ok(w.finish())
    }

    /// Reads a broadcast; every defect is an error, never a panic.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let mut r = open(bytes, KIND_BROADCAST)?;
        let step = r.u32()?;
        let n = r.count("uavs", UAVS)?;
        let mut uavs = Vec::new();
        for _ in 0..n {
            let heard_step = r.u32()?;
            let status = r.status("uav.status")?;
            let position = r.vec3("uav.position")?;
            let velocity = r.vec3("uav.velocity")?;
            let energy_j = r.energy("uav.energy")?;
            let _ = uavs.push(UavRecord {
                heard_step,
                status,
                energy_j,
                position,
                velocity,
            });
        }
        let num_targets = r.count("targets", WIRE_MAX_TARGETS)? as u8;
        let targets_destroyed = check_mask(r.u32()?, num_targets as usize, "targets_destroyed")?;
        let m = r.count("mines", MINES)?;
        let mut mines = Vec::new();
        for _ in 0..m {
            let state = r.u8()?;
            let p = [r.f32("mine.position")?, r.f32("mine.position")?];
            let known = match state {
                // Canonical: an unknown mine carries no position.
                0 if p[0].to_bits() != 0 || p[1].to_bits() != 0 => {
                    return Err(DecodeError::BadValue {
                        field: "mine.position",
                    });
                }
                0 => KnownMine::Unknown,
                1 => KnownMine::Found(p),
                2 => KnownMine::Destroyed(p),
                _ => {
                    return Err(DecodeError::BadValue {
                        field: "mine.state",
                    });
                }
            };
            let _ = mines.push(known);
        }
        close(r)?;
        Ok(Self {
            step,
            uavs,
            num_targets,
            targets_destroyed,
            mines,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report() -> Report {
        let mut mines = Vec::new();
        let _ = mines.push(MineSighting {
            index: 3,
            position: [12.5, -40.0],
            destroyed: false,
        });
        Report {
            uav: 2,
            step: 17,
            status: UavStatus::Landed,
            energy_j: 1234.5,
            position: Vec3::new(1.0, 2.0, 3.0),
            velocity: Vec3::new(-9.0, 0.5, 0.0),
            mines,
            targets_destroyed: EntitySet::from_bits(0b101),
        }
    }

    #[test]
    fn report_round_trip_and_layout() {
        let r = report();
        let mut buf = [0u8; MAX_REPORT_LEN];
        let n = r.encode(&mut buf).unwrap();
        assert_eq!(n, r.encoded_len());
        assert_eq!(&buf[..4], &[b'G', b'L', 1, 2]);
        assert_eq!(buf[4], 2); // uav
        assert_eq!(&buf[5..9], &17u32.to_le_bytes());
        assert_eq!(buf[9], 2); // landed
        assert_eq!(&buf[34..38], &1234.5f32.to_le_bytes());
        assert_eq!(<Report>::decode(&buf[..n]), Ok(r.clone()));
        let mut flying = r.clone();
        flying.status = UavStatus::Operational;
        flying.energy_j = f32::INFINITY;
        let n = flying.encode(&mut buf).unwrap();
        assert_eq!(buf[9], 1);
        assert_eq!(<Report>::decode(&buf[..n]), Ok(flying));
    }

    /// A status byte past 2, a NaN or negative energy: each named.
    #[test]
    fn status_and_energy_are_checked() {
        let r = report();
        let mut buf = [0u8; MAX_REPORT_LEN];
        let n = r.encode(&mut buf).unwrap();
        let reseal = |b: &mut [u8]| {
            let crc = CRC32.checksum(&b[..n - 4]);
            b[n - 4..n].copy_from_slice(&crc.to_le_bytes());
        };
        let mut bad = buf;
        bad[9] = 3;
        reseal(&mut bad);
        assert_eq!(
            <Report>::decode(&bad[..n]),
            Err(DecodeError::BadValue { field: "status" })
        );
        for energy in [f32::NAN, -1.0] {
            let mut bad = buf;
            bad[34..38].copy_from_slice(&energy.to_le_bytes());
            reseal(&mut bad);
            assert_eq!(
                <Report>::decode(&bad[..n]),
                Err(DecodeError::BadValue { field: "energy" })
            );
        }
    }

    #[test]
    fn precise_errors() {
        let r = report();
        let mut buf = [0u8; MAX_REPORT_LEN];
        let n = r.encode(&mut buf).unwrap();
        let bytes = &mut buf[..n];
        assert!(matches!(
            <Report>::decode(&bytes[..3]),
            Err(DecodeError::Truncated { .. })
        ));
        assert_eq!(
            <Broadcast>::decode(bytes),
            Err(DecodeError::WrongKind { found: 1 })
        );
        for version in [1, 3] {
            let mut other = [0u8; MAX_REPORT_LEN];
            other[..n].copy_from_slice(bytes);
            other[3] = version;
            assert_eq!(
                <Report>::decode(&other[..n]),
                Err(DecodeError::UnsupportedVersion { found: version })
            );
        }
        bytes[10] ^= 0x40;
        assert!(matches!(
            <Report>::decode(bytes),
            Err(DecodeError::Checksum { .. })
        ));
        let mut small = [0u8; 8];
        assert_eq!(
            r.encode(&mut small),
            Err(EncodeError::BufferTooSmall {
                needed: n,
                capacity: 8
            })
        );
    }
}
