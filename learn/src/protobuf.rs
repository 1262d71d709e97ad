//! The few protobuf encodings the ONNX models and the TensorBoard events are
//! written with (`onnx.rs`, `tensorboard.rs`): varints, length-delimited
//! bytes and strings, and fixed 32- and 64-bit values, each after its field's
//! key; and [`fields`], the reader the ONNX import walks a model with.
//! Hand-written because two writers and one reader of a handful of messages
//! do not pay for a code generator and its schemas.

/// `v` as a base-128 varint.
pub(crate) fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Field `field` holding the varint `v`.
pub(crate) fn varint_field(out: &mut Vec<u8>, field: u64, v: u64) {
    varint(out, field << 3);
    varint(out, v);
}

/// Field `field` holding the bytes `b` (a message, a string, packed data).
pub(crate) fn bytes(out: &mut Vec<u8>, field: u64, b: &[u8]) {
    varint(out, (field << 3) | 2);
    varint(out, b.len() as u64);
    out.extend_from_slice(b);
}

/// Field `field` holding the string `s`.
pub(crate) fn string(out: &mut Vec<u8>, field: u64, s: &str) {
    bytes(out, field, s.as_bytes());
}

/// Field `field` holding the double `v`.
pub(crate) fn fixed64(out: &mut Vec<u8>, field: u64, v: f64) {
    varint(out, (field << 3) | 1);
    out.extend_from_slice(&v.to_le_bytes());
}

/// Field `field` holding the float `v`.
pub(crate) fn fixed32(out: &mut Vec<u8>, field: u64, v: f32) {
    varint(out, (field << 3) | 5);
    out.extend_from_slice(&v.to_le_bytes());
}

/// One field's value as the wire holds it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Wire<'a> {
    /// Wire type 0.
    Varint(u64),
    /// Wire type 1, little-endian.
    Fixed64([u8; 8]),
    /// Wire type 2: a message, a string or packed values.
    Bytes(&'a [u8]),
    /// Wire type 5, little-endian.
    Fixed32([u8; 4]),
}

/// Why bytes are not a protobuf message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Malformed(pub(crate) String);

/// Every field of the message `b`, in order: `(field number, value)`.
/// Refused: a truncated key, varint or value, a varint of more than 10
/// bytes, and the group wire types (3, 4) and unknown ones.
pub(crate) fn fields(b: &[u8]) -> Result<Vec<(u64, Wire<'_>)>, Malformed> {
    let mut at = 0;
    let mut out = Vec::new();
    while at < b.len() {
        let key = read_varint(b, &mut at)?;
        let (field, wire) = (key >> 3, key & 7);
        let take = |at: &mut usize, n: usize| -> Result<&[u8], Malformed> {
            let end = at
                .checked_add(n)
                .filter(|&e| e <= b.len())
                .ok_or_else(|| Malformed(format!("field {field} runs past the end")))?;
            let v = &b[*at..end];
            *at = end;
            Ok(v)
        };
        let value = match wire {
            0 => Wire::Varint(read_varint(b, &mut at)?),
            1 => Wire::Fixed64(take(&mut at, 8)?.try_into().expect("8 bytes")),
            2 => {
                let n = read_varint(b, &mut at)?;
                let n = usize::try_from(n)
                    .map_err(|_| Malformed(format!("field {field}: length {n}")))?;
                Wire::Bytes(take(&mut at, n)?)
            }
            5 => Wire::Fixed32(take(&mut at, 4)?.try_into().expect("4 bytes")),
            w => return Err(Malformed(format!("field {field} has wire type {w}"))),
        };
        out.push((field, value));
    }
    Ok(out)
}

/// The varint at `*at`, advancing past it.
pub(crate) fn read_varint(b: &[u8], at: &mut usize) -> Result<u64, Malformed> {
    let mut v = 0u64;
    for k in 0..10 {
        let Some(&c) = b.get(*at) else {
            return Err(Malformed("a varint runs past the end".into()));
        };
        *at += 1;
        v |= u64::from(c & 0x7f) << (7 * k);
        if c < 0x80 {
            return Ok(v);
        }
    }
    Err(Malformed("a varint longer than 10 bytes".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the writers write, the reader reads back; what is cut off or of
    /// a wire type the format no longer has is refused.
    #[test]
    fn the_reader_reads_what_the_writers_write() {
        let mut m = Vec::new();
        varint_field(&mut m, 1, 300);
        string(&mut m, 2, "ab");
        fixed32(&mut m, 3, 1.5);
        fixed64(&mut m, 4, -2.0);
        varint_field(&mut m, 5, u64::MAX);
        let f = fields(&m).unwrap();
        assert_eq!(
            f,
            [
                (1, Wire::Varint(300)),
                (2, Wire::Bytes(b"ab")),
                (3, Wire::Fixed32(1.5f32.to_le_bytes())),
                (4, Wire::Fixed64((-2.0f64).to_le_bytes())),
                (5, Wire::Varint(u64::MAX)),
            ]
        );
        for cut in 1..m.len() {
            // A cut inside a field is refused (between fields it is a shorter message).
            let ends = [0, 3, 7, 12, 21];
            assert_eq!(
                fields(&m[..cut]).is_err(),
                !ends.contains(&cut),
                "cut at {cut}"
            );
        }
        assert!(fields(&[0x0b]).is_err()); // wire type 3, a group
        let mut long = vec![0x08];
        long.extend([0xff; 11]);
        assert!(fields(&long).is_err()); // an 11-byte varint
    }

    #[test]
    fn encodings_are_protobufs() {
        let mut v = Vec::new();
        varint(&mut v, 300);
        assert_eq!(v, [0xac, 0x02]);
        let mut f = Vec::new();
        string(&mut f, 2, "ab");
        assert_eq!(f, [0x12, 2, b'a', b'b']);
        let mut d = Vec::new();
        fixed32(&mut d, 2, 1.0);
        assert_eq!(d, [0x15, 0, 0, 0x80, 0x3f]);
    }
}
