//! Issue 27's figures (`glide swarm-figure`): each metric against the fleet,
//! one set policy per seed (trained once on mixed fleets) beside the
//! per-size MLPs of a sweep, the planner, the scripted pilot and random play.
//!
//! - `fleet-sweep.png`: the paper's sweep (one count of 1 to 6, the others 4;
//!   Figs 6-9), success rate, mines triggered and UAVs alive against the
//!   varied count;
//! - `fleet-beyond.png`: fleets of N UAVs, N mines and N targets (2 to 64),
//!   to beyond the fleets trained on, with C-GLIDE trained on mixed fleets
//!   where given.
//!
//! Every point is an evaluation file's mean with its 95% interval as an
//! error bar; a file that is missing leaves its point out.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::figures::{Area, canvas, write_png};
use crate::plot::TAB10;
use glide_learn::error::{Result, TrainError};

/// Where the evaluations lie.
#[derive(Clone, Debug)]
pub struct SwarmInputs {
    /// Set-policy runs: `<run>/eval-u<U>m<M>t<T>.json` (scripts/swarm_eval.sh).
    pub set_runs: Vec<PathBuf>,
    /// A sweep of per-size MLPs: `<sweep>/manifest.tsv` and `<sweep>/runs/<name>/eval.json`.
    pub sweep: Option<PathBuf>,
    /// C-GLIDE runs trained on mixed fleets, each flown on its largest fleet
    /// (`<run>/eval-u<N>m<N>t<N>.json`): one line through their points (the
    /// first run with a fleet's file gives its point).
    pub mixed_runs: Vec<PathBuf>,
    /// `baseline-<planner|scripted|random>-u<U>m<M>t<T>.json`.
    pub baselines: PathBuf,
}

/// A metric drawn: the key of the evaluation file, its axis label.
const METRICS: [(&str, &str); 3] = [
    ("success_rate", "success rate"),
    ("mines_triggered", "mines triggered"),
    ("live_uavs", "UAVs alive at the end"),
];

/// (mean, low, high) of `key` in the evaluation file at `path`, if it exists.
fn estimate(path: &Path, key: &str) -> Result<Option<(f64, f64, f64)>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(TrainError::io(path, e)),
    };
    let bad = |what: &str| TrainError::Plot(format!("{}: {what}", path.display()));
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(&e.to_string()))?;
    let e = &v[key];
    let (mean, lo, hi) = (
        e["mean"].as_f64(),
        e["ci95"][0].as_f64(),
        e["ci95"][1].as_f64(),
    );
    match (mean, lo, hi) {
        (Some(m), Some(l), Some(h)) => Ok(Some((m, l, h))),
        _ => Err(bad(&format!("no {key} estimate"))),
    }
}

fn tag((u, m, t): Fleet) -> String {
    format!("u{u}m{m}t{t}")
}

/// A fleet: UAVs, mines, targets.
type Fleet = (usize, usize, usize);

/// A line: its label, colour and the file of each fleet.
struct Series {
    label: String,
    color: RGBColor,
    file: Box<dyn Fn(Fleet) -> Option<PathBuf>>,
}

fn series(inputs: &SwarmInputs) -> Result<Vec<Series>> {
    let mut out = Vec::new();
    for (i, run) in inputs.set_runs.iter().enumerate() {
        let dir = run.clone();
        let name = run
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        out.push(Series {
            label: format!("set policy, one for all fleets ({name})"),
            color: TAB10[i % 3],
            file: Box::new(move |p| Some(dir.join(format!("eval-{}.json", tag(p))))),
        });
    }
    if let Some(sweep) = &inputs.sweep {
        let manifest = sweep.join("manifest.tsv");
        let text = std::fs::read_to_string(&manifest).map_err(|e| TrainError::io(&manifest, e))?;
        let rows: Vec<Vec<String>> = text
            .lines()
            .skip(1)
            .map(|l| l.split('\t').map(str::to_owned).collect())
            .collect();
        for (k, (arch, label)) in [
            ("dglide-shared", "D-GLIDE MLP, one per fleet"),
            ("cglide", "C-GLIDE MLP, one per fleet"),
        ]
        .into_iter()
        .enumerate()
        {
            let runs: Vec<(Fleet, PathBuf)> = rows
                .iter()
                .filter(|r| r.len() >= 6 && r[2] == arch)
                .filter_map(|r| {
                    let n = |i: usize| r[i].parse::<usize>().ok();
                    Some((
                        (n(3)?, n(4)?, n(5)?),
                        sweep.join("runs").join(&r[1]).join("eval.json"),
                    ))
                })
                .collect();
            let name = sweep
                .file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned());
            out.push(Series {
                label: format!("{label} ({name})"),
                color: TAB10[3 + k],
                file: Box::new(move |p| runs.iter().find(|(q, _)| *q == p).map(|(_, f)| f.clone())),
            });
        }
    }
    if !inputs.mixed_runs.is_empty() {
        let runs = inputs.mixed_runs.clone();
        out.push(Series {
            label: "C-GLIDE on mixed fleets of 1 to N of each, flown on N".into(),
            color: TAB10[8],
            file: Box::new(move |p| {
                runs.iter()
                    .map(|d| d.join(format!("eval-{}.json", tag(p))))
                    .find(|f| f.is_file())
            }),
        });
    }
    for (k, (p, label)) in [
        ("planner", "planner"),
        ("scripted", "scripted pilot"),
        ("random", "random play"),
    ]
    .into_iter()
    .enumerate()
    {
        let dir = inputs.baselines.clone();
        out.push(Series {
            label: label.to_string(),
            color: TAB10[5 + k],
            file: Box::new(move |q| Some(dir.join(format!("baseline-{p}-{}.json", tag(q))))),
        });
    }
    Ok(out)
}

fn err(e: &dyn std::fmt::Display) -> TrainError {
    TrainError::Plot(e.to_string())
}

/// One panel: `metric` of every series at the fleets `points`, drawn at `xs`.
#[allow(clippy::too_many_arguments)]
fn panel(
    area: &Area<'_>,
    title: &str,
    x_label: &str,
    xs: &[f64],
    x_names: &[String],
    points: &[Fleet],
    metric: (&str, &str),
    all: &[Series],
    legend: Option<SeriesLabelPosition>,
) -> Result<()> {
    let mut lines = Vec::new();
    let mut top: f64 = if metric.0 == "success_rate" { 1.0 } else { 0.0 };
    for s in all {
        let mut pts = Vec::new();
        for (&x, &p) in xs.iter().zip(points) {
            if let Some(file) = (s.file)(p)
                && let Some(e) = estimate(&file, metric.0)?
            {
                top = top.max(e.2);
                pts.push((x, e));
            }
        }
        lines.push(pts);
    }
    let (x0, x1) = (xs[0] - 0.5, xs[xs.len() - 1] + 0.5);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, 0.0..top * 1.05 + 1e-9)
        .map_err(|e| err(&e))?;
    let names = x_names.to_vec();
    let at = xs.to_vec();
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(metric.1)
        .x_labels(xs.len())
        .x_label_formatter(&move |x| {
            at.iter()
                .position(|a| (a - x).abs() < 1e-6)
                .map_or(String::new(), |i| names[i].clone())
        })
        .draw()
        .map_err(|e| err(&e))?;
    // The set policies, first in the legend, are drawn last: on top.
    for (k, (s, pts)) in all.iter().zip(&lines).enumerate().rev() {
        if pts.is_empty() {
            continue;
        }
        // Series side by side at each point, so their bars do not hide each other.
        let shift = (k as f64 - (all.len() as f64 - 1.0) / 2.0) * 0.06;
        let color = s.color;
        let drawn = chart
            .draw_series(LineSeries::new(
                pts.iter().map(|&(x, e)| (x + shift, e.0)),
                color.stroke_width(2),
            ))
            .map_err(|e| err(&e))?;
        if legend.is_some() {
            drawn.label(&s.label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(3))
            });
        }
        // The interval: a bar with caps, and the mean a dot.
        let cap = 0.025;
        for &(x, (m, lo, hi)) in pts {
            let x = x + shift;
            let bar = [
                vec![(x, lo), (x, hi)],
                vec![(x - cap, lo), (x + cap, lo)],
                vec![(x - cap, hi), (x + cap, hi)],
            ];
            chart
                .draw_series(
                    bar.into_iter()
                        .map(|p| PathElement::new(p, color.stroke_width(1))),
                )
                .map_err(|e| err(&e))?;
            chart
                .draw_series(std::iter::once(Circle::new((x, m), 3, color.filled())))
                .map_err(|e| err(&e))?;
        }
    }
    if let Some(position) = legend {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(position)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
    }
    Ok(())
}

/// Draws both figures into `out`; returns the files written.
pub fn swarm_figures(inputs: &SwarmInputs, out: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).map_err(|e| TrainError::io(out, e))?;
    let _ = plotters::style::register_font(
        "sans-serif",
        plotters::style::FontStyle::Normal,
        dejavu::sans::regular(),
    );
    let all = series(inputs)?;
    let caption = [
        "Each point: the mean of an evaluation file's episodes (scripts/swarm_eval.sh: 500; glide sweep: its eval_episodes), on layouts disjoint from training; bars: its 95% interval.",
        "Each set policy is one parameter set for every fleet (its run's [fleet] says what it trained on); each MLP was trained on its one fleet.",
    ];
    let mut written = Vec::new();

    let path = out.join("fleet-sweep.png");
    let draw = |p: &Path| -> Result<()> {
        let root = BitMapBackend::new(p, (1500, 1150)).into_drawing_area();
        let body = canvas(
            &root,
            "One policy for every fleet: the paper's sweep (one count varied, the others 4)",
            &caption,
        )?;
        let cells = body.split_evenly((METRICS.len(), 3));
        let xs: Vec<f64> = (1..=6).map(f64::from).collect();
        let names: Vec<String> = (1..=6).map(|n| n.to_string()).collect();
        for (r, &metric) in METRICS.iter().enumerate() {
            for (c, (axis, at)) in [("targets", 2usize), ("mines", 1), ("UAVs", 0)]
                .into_iter()
                .enumerate()
            {
                let points: Vec<Fleet> = (1..=6)
                    .map(|n| {
                        let mut p = [4, 4, 4];
                        p[at] = n;
                        (p[0], p[1], p[2])
                    })
                    .collect();
                panel(
                    &cells[r * 3 + c],
                    &format!("{} against {axis}", metric.1),
                    axis,
                    &xs,
                    &names,
                    &points,
                    metric,
                    &all,
                    (r == 0 && c == 0).then_some(SeriesLabelPosition::LowerLeft),
                )?;
            }
        }
        root.present().map_err(|e| err(&e))
    };
    write_png(&path, &draw)?;
    written.push(path);

    let path = out.join("fleet-beyond.png");
    let draw = |p: &Path| -> Result<()> {
        let root = BitMapBackend::new(p, (1500, 480)).into_drawing_area();
        let body = canvas(
            &root,
            "Beyond the fleets trained on: N UAVs, N mines and N targets",
            &caption,
        )?;
        let cells = body.split_evenly((1, METRICS.len()));
        let ns = [2usize, 4, 8, 16, 32, 64];
        let xs: Vec<f64> = (0..ns.len()).map(|i| i as f64).collect();
        let names: Vec<String> = ns.iter().map(|n| n.to_string()).collect();
        let points: Vec<Fleet> = ns.iter().map(|&n| (n, n, n)).collect();
        for (c, &metric) in METRICS.iter().enumerate() {
            panel(
                &cells[c],
                metric.1,
                "N of each",
                &xs,
                &names,
                &points,
                metric,
                &all,
                // Where no line runs: the upper left of the UAVs alive.
                (c + 1 == METRICS.len()).then_some(SeriesLabelPosition::UpperLeft),
            )?;
        }
        root.present().map_err(|e| err(&e))
    };
    write_png(&path, &draw)?;
    written.push(path);
    Ok(written)
}
