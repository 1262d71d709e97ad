//! Any bytes: the D-GLIDE message decoders never panic, and what decodes
//! encodes back to the same bytes.
#![no_main]

use glide::kernel::comm::{Broadcast, Report};
use glide::kernel::comm::{MAX_BROADCAST_LEN, MAX_REPORT_LEN};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(r) = <Report>::decode(data) {
        let mut buf = [0u8; MAX_REPORT_LEN];
        let n = r.encode(&mut buf).expect("a decoded report fits");
        assert_eq!(&buf[..n], data);
    }
    if let Ok(b) = <Broadcast>::decode(data) {
        let mut buf = [0u8; MAX_BROADCAST_LEN];
        let n = b.encode(&mut buf).expect("a decoded broadcast fits");
        assert_eq!(&buf[..n], data);
    }
});
