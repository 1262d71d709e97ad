//! Named pause points for crash tests: `GLIDE_PAUSE_AT=<point>:<n>` makes the
//! process stop at the n-th time it reaches `point`, say so on stderr and wait
//! there until it is killed. The crash test (`tools/tests/crash.rs`) kills
//! the real `glide` binary with SIGKILL at these points, which a timer alone
//! would hit only by luck. Unset (the normal case), a point costs one load.
//!
//! Points, each counted from 1 within one process: `update` (inside the
//! n-th update, after its rollout, before the optimization), `checkpoint`
//! (inside the n-th checkpoint write, with half the temporary file written;
//! a fresh run's initial checkpoint is the first), `export` (inside the n-th
//! policy export, after its first file).

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

/// A place in the code a crash test can stop at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Point {
    /// Inside an update, between its rollout and its optimization.
    Update,
    /// Inside a checkpoint write, with half the temporary file on disk.
    Checkpoint,
    /// Inside a policy export, after its first file.
    Export,
}

impl Point {
    const ALL: [Point; 3] = [Point::Update, Point::Checkpoint, Point::Export];

    fn name(self) -> &'static str {
        match self {
            Point::Update => "update",
            Point::Checkpoint => "checkpoint",
            Point::Export => "export",
        }
    }
}

static TARGET: OnceLock<Option<(Point, u64)>> = OnceLock::new();
static REACHED: [AtomicU64; 3] = [AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0)];

fn target() -> Option<(Point, u64)> {
    *TARGET.get_or_init(|| {
        let spec = std::env::var("GLIDE_PAUSE_AT").ok()?;
        let (name, n) = spec.split_once(':')?;
        let point = Point::ALL.into_iter().find(|p| p.name() == name)?;
        Some((point, n.parse().ok()?))
    })
}

/// Marks reaching `point`; pauses forever if it is the one `GLIDE_PAUSE_AT` names.
pub fn reached(point: Point) {
    let Some((want, n)) = target() else { return };
    let count = REACHED[point as usize].fetch_add(1, Ordering::SeqCst) + 1;
    if want == point && count == n {
        eprintln!(
            "glide: paused at {}:{n} (GLIDE_PAUSE_AT), pid {}",
            point.name(),
            std::process::id()
        );
        loop {
            std::thread::park();
        }
    }
}
