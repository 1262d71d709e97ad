//! Helpers shared by the integration tests of glide-learn and glide-tools.
#![allow(dead_code)] // each test binary uses its own subset

use glide_learn::engine::Batch;
use glide_learn::model::{self, Observations};
use glide_learn::nets::NetLayout;
use glide_learn::train::UpdateRow;

/// `n` values in [-1, 1), a pure function of `seed`.
pub fn pseudo(n: usize, seed: u64) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let z = glide_learn::rng::mix(seed ^ (i as u64).wrapping_mul(0x9e37_79b9));
            (z >> 40) as f32 / 8_388_608.0 - 1.0
        })
        .collect()
}

/// Pseudo-random local views `[rows, N, local_dim]` (seed 2), as [`batch`] uses them.
pub fn local_views(l: &NetLayout, rows: usize) -> Vec<f32> {
    pseudo(rows * l.num_uavs * l.local_dim, 2)
}

/// A batch of `rows` pseudo-random observations laid out for `l`'s actors
/// (by its model, as training lays them out); UAVs marked dead where
/// `dead(row, uav)`.
pub fn batch(l: &NetLayout, rows: usize, dead: impl Fn(usize, usize) -> bool) -> Batch {
    let n = l.num_uavs;
    let global = pseudo(rows * l.global_dim, 1);
    let local = local_views(l, rows);
    let mut actor_obs = Vec::new();
    let obs = Observations {
        global: &global,
        local: &local,
    };
    let samples: Vec<usize> = (0..rows).collect();
    model::for_layout(l.clone()).actor_inputs(obs, &samples, &mut actor_obs);
    let mask = (0..rows * 3 * n)
        .map(|k| {
            if dead(k / (3 * n), (k / 3) % n) {
                0.0
            } else {
                1.0
            }
        })
        .collect();
    Batch {
        rows,
        actor_obs,
        global_obs: global,
        actions: pseudo(rows * 3 * n, 3).iter().map(|a| 0.8 * a).collect(),
        mask,
    }
}

/// The rows of a metrics file without its timing columns, which differ
/// between any two runs.
pub fn rows_without_timing(path: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|line| {
            line.split(',')
                .enumerate()
                .filter(|(i, _)| !UpdateRow::TIMING_COLUMNS.contains(i))
                .map(|(_, v)| v)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

/// Runs `cmd` to the end, as `Command::output` does, but for at most
/// `limit`: an external program that stalls (a browser, a cluster's CLI) is
/// killed and the test fails saying so, rather than waiting forever.
pub fn output_within(
    cmd: &mut std::process::Command,
    limit: std::time::Duration,
    what: &str,
) -> std::process::Output {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{what} does not start: {e}"));
    // Drained on their own threads, so that a full pipe cannot stall the child.
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            v
        })
    };
    let out = drain(Box::new(child.stdout.take().unwrap()));
    let err = drain(Box::new(child.stderr.take().unwrap()));
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("the child is waitable") {
            break status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            let err = String::from_utf8_lossy(&err.join().unwrap_or_default()).into_owned();
            panic!("{what} did not finish within {limit:?} and was killed; its stderr:\n{err}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    std::process::Output {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    }
}

/// Starts `cmd` (which names a pause point in `GLIDE_PAUSE_AT`; its stderr
/// is taken here) and returns it once it says it has paused there, within
/// `limit`; kills it and panics with what it said otherwise.
pub fn spawn_until_paused(
    cmd: &mut std::process::Command,
    limit: std::time::Duration,
) -> std::process::Child {
    use std::io::BufRead;
    let mut child = cmd
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{cmd:?} does not start: {e}"));
    let (tx, rx) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let paused = line.contains("paused at");
            let _ = tx.send(line);
            if paused {
                return;
            }
        }
    });
    let deadline = std::time::Instant::now() + limit;
    let mut said = Vec::new();
    loop {
        match rx.recv_timeout(deadline.saturating_duration_since(std::time::Instant::now())) {
            Ok(line) if line.contains("paused at") => return child,
            Ok(line) => said.push(line),
            Err(_) => {
                let _ = child.kill();
                let status = child.wait().unwrap();
                panic!("{cmd:?} never paused ({status}): {}", said.join("\n"));
            }
        }
    }
}

/// A child process killed (SIGKILL) and reaped when this is dropped, also
/// when the test fails first: no paused `glide` outlives its test.
pub struct KillOnDrop(pub std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}
