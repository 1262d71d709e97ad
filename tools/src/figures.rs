//! The paper's figures from a sweep's runs (`glide figures`): Fig 5, the
//! learning curves at the extremes of each varied count; Figs 6-8, box plots
//! of the evaluation episodes' targets destroyed, mines triggered, live UAVs
//! and task time per count; Fig 9, mines discovered. Each states its budget,
//! seeds and evaluation layouts in its caption. Also `summary.md`, the
//! evaluation means with their confidence intervals, per run.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::plot::{Curves, TAB10, read as read_curves, seed_bands};
use crate::sweep::{SweepDir, SweepRun, SweepSpec};
use glide_learn::config::Architecture;
use glide_learn::error::{Result, TrainError};
use glide_learn::eval::{EpisodeMetrics, Report, parse_episodes_csv};

/// The count an axis varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Axis {
    Targets,
    Mines,
    Uavs,
}

impl Axis {
    const ALL: [Axis; 3] = [Axis::Targets, Axis::Mines, Axis::Uavs];

    fn name(self) -> &'static str {
        match self {
            Axis::Targets => "targets",
            Axis::Mines => "mines",
            Axis::Uavs => "UAVs",
        }
    }

    /// `n` of them, in words: "1 target", "6 targets".
    fn count(self, n: usize) -> String {
        let name = self.name();
        if n == 1 {
            format!("1 {}", name.trim_end_matches('s'))
        } else {
            format!("{n} {name}")
        }
    }

    fn values(self, spec: &SweepSpec) -> &[usize] {
        match self {
            Axis::Targets => &spec.vary.targets,
            Axis::Mines => &spec.vary.mines,
            Axis::Uavs => &spec.vary.uavs,
        }
    }

    /// (uavs, mines, targets) with this axis at `n`, the others at `base`'s.
    fn point(self, base: (usize, usize, usize), n: usize) -> (usize, usize, usize) {
        match self {
            Axis::Targets => (base.0, base.1, n),
            Axis::Mines => (base.0, n, base.2),
            Axis::Uavs => (n, base.1, base.2),
        }
    }
}

/// The name a figure gives an architecture.
fn algorithm(a: Architecture) -> &'static str {
    match a {
        Architecture::Joint => "C-GLIDE",
        Architecture::PerUav => "D-GLIDE",
        Architecture::Shared => "D-GLIDE (shared actor)",
    }
}

/// A finished run's data.
struct Done {
    architecture: Architecture,
    point: (usize, usize, usize),
    curves: Curves,
    episodes: Vec<EpisodeMetrics>,
    report: Report,
    name: String,
}

/// What the figures were drawn from, for their captions.
struct Context {
    spec: SweepSpec,
    base: (usize, usize, usize),
    architectures: Vec<Architecture>,
    done: Vec<Done>,
    caption: String,
}

impl Context {
    fn runs_at(&self, a: Architecture, point: (usize, usize, usize)) -> Vec<&Done> {
        self.done
            .iter()
            .filter(|d| d.architecture == a && d.point == point)
            .collect()
    }
}

/// Draws the figures of the sweep in `dir` into `out`; returns the files
/// written. Runs not yet evaluated are left out (and named on stderr); a
/// sweep with no evaluated run is an error.
pub fn figures(dir: &SweepDir, out: &Path) -> Result<Vec<PathBuf>> {
    let (spec, runs) = dir.load()?;
    let (done, missing): (Vec<&SweepRun>, Vec<&SweepRun>) =
        runs.iter().partition(|r| dir.is_done(r));
    if done.is_empty() {
        return Err(TrainError::Run {
            dir: dir.dir.clone(),
            problem: "no run of the sweep is evaluated yet (glide sweep run first)".into(),
        });
    }
    for r in &missing {
        eprintln!(
            "glide figures: leaving out {} (not evaluated yet)",
            r.name()
        );
    }
    let done = done
        .into_iter()
        .map(|r| load(dir, r))
        .collect::<Result<Vec<_>>>()?;
    let s = spec.base.scenario.scenario();
    let mut architectures: Vec<Architecture> = Vec::new();
    for r in &runs {
        if !architectures.contains(&r.config.architecture) {
            architectures.push(r.config.architecture);
        }
    }
    let seeds: Vec<String> = spec.seeds.iter().map(u64::to_string).collect();
    let caption = format!(
        "{} steps per run, seed{} {}; {} evaluation episodes per run on layouts {}.. (disjoint from training); {} of {} runs",
        millions(spec.total_steps),
        if seeds.len() > 1 { "s" } else { "" },
        seeds.join(", "),
        spec.eval_episodes,
        spec.eval_seed,
        done.len(),
        runs.len()
    );
    let ctx = Context {
        base: (s.num_uavs, s.num_mines, s.num_targets),
        spec,
        architectures,
        done,
        caption,
    };
    std::fs::create_dir_all(out).map_err(|e| TrainError::io(out, e))?;
    let _ =
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    let mut written = Vec::new();
    let mut png = |name: &str, draw: &dyn Fn(&Path) -> Result<()>| -> Result<()> {
        let path = out.join(name);
        write_png(&path, draw)?;
        written.push(path);
        Ok(())
    };
    png("fig5-learning.png", &|p| fig5(&ctx, p))?;
    for (fig, axis) in [(6, Axis::Targets), (7, Axis::Mines), (8, Axis::Uavs)] {
        if !axis.values(&ctx.spec).is_empty() {
            png(
                &format!("fig{fig}-{}.png", axis.name().to_lowercase()),
                &|p| fig_metrics(&ctx, fig, axis, p),
            )?;
        }
    }
    png("fig9-mines-discovered.png", &|p| fig9(&ctx, p))?;
    let summary = out.join("summary.md");
    glide_learn::checkpoint::write_atomic(&summary, summary_md(&ctx).as_bytes())
        .map_err(|e| TrainError::io(&summary, e))?;
    written.push(summary);
    Ok(written)
}

fn load(dir: &SweepDir, r: &SweepRun) -> Result<Done> {
    let csv = dir.episodes_csv(r);
    let text = std::fs::read_to_string(&csv).map_err(|e| TrainError::io(&csv, e))?;
    let episodes = parse_episodes_csv(&text)
        .map_err(|e| TrainError::Plot(format!("{}: {e}", csv.display())))?;
    let s = r.config.scenario.scenario();
    Ok(Done {
        architecture: r.config.architecture,
        point: (s.num_uavs, s.num_mines, s.num_targets),
        curves: read_curves(&dir.run(r).metrics(), algorithm(r.config.architecture))?,
        report: Report::of(&episodes),
        episodes,
        name: r.name().to_string(),
    })
}

fn millions(steps: u64) -> String {
    if steps.is_multiple_of(1_000_000) {
        format!("{}M", steps / 1_000_000)
    } else {
        format!("{:.2}M", steps as f64 / 1e6)
    }
}

fn err(e: &dyn std::fmt::Display) -> TrainError {
    TrainError::Plot(e.to_string())
}

/// Draws into a temporary file and renames it over `path`.
pub(crate) fn write_png(path: &Path, draw: &dyn Fn(&Path) -> Result<()>) -> Result<()> {
    let mut failure = None;
    let written = glide_learn::checkpoint::replace_atomically(path, ".tmp.png", |tmp| {
        draw(tmp).map_err(|e| {
            let message = e.to_string();
            failure = Some(e);
            std::io::Error::other(message)
        })
    });
    match (written, failure) {
        (Ok(()), _) => Ok(()),
        (Err(_), Some(e)) => Err(e),
        (Err(e), None) => Err(TrainError::io(path, e)),
    }
}

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A white canvas with the figure's title and caption lines; returns the area below.
pub(crate) fn canvas<'a>(root: &Area<'a>, title: &str, caption: &[&str]) -> Result<Area<'a>> {
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (head, body) = root.split_vertically(48 + 22 * caption.len() as u32);
    head.draw_text(title, &("sans-serif", 26).into_text_style(&head), (20, 8))
        .map_err(|e| err(&e))?;
    for (i, line) in caption.iter().enumerate() {
        let y = 42 + 22 * i as i32;
        head.draw_text(line, &("sans-serif", 16).into_text_style(&head), (20, y))
            .map_err(|e| err(&e))?;
    }
    Ok(body)
}

/// The caption line of the box plots.
const BOXES: &str = "Boxes: quartiles of the evaluation episodes (every seed's), a thick line at the median; whiskers: the extremes within 1.5 IQR of the box; dots: beyond.";

/// Fig 5: the mean training return of each architecture at the smallest
/// and largest value of each varied count, in the band of its seeds.
fn fig5(ctx: &Context, out: &Path) -> Result<()> {
    let mut panels: Vec<(String, (usize, usize, usize))> = Vec::new();
    for axis in Axis::ALL {
        let v = axis.values(&ctx.spec);
        for n in [v.iter().min(), v.iter().max()].into_iter().flatten() {
            let label = axis.count(*n);
            if !panels.iter().any(|p| p.0 == label) {
                panels.push((label, axis.point(ctx.base, *n)));
            }
        }
    }
    if panels.is_empty() {
        panels.push(("the base scenario".into(), ctx.base));
    }
    let cols = panels.len().min(2);
    let rows = panels.len().div_ceil(cols);
    let root =
        BitMapBackend::new(out, (700 * cols as u32, 380 * rows as u32 + 70)).into_drawing_area();
    let body = canvas(
        &root,
        "Fig 5. Convergence of C-GLIDE and D-GLIDE",
        &[
            &ctx.caption,
            "Mean training episode return over the seeds; band: the lowest to the highest seed.",
        ],
    )?;
    let areas = body.split_evenly((rows, cols));
    let x_max = ctx.spec.total_steps as f64;
    for (area, (label, point)) in areas.iter().zip(&panels) {
        let (u, m, t) = *point;
        let mut series: Vec<(String, RGBColor, Vec<BandPoint>)> = Vec::new();
        for (i, &a) in ctx.architectures.iter().enumerate() {
            let runs: Vec<Curves> = ctx
                .runs_at(a, *point)
                .iter()
                .map(|d| Curves {
                    label: format!("{}-s0", algorithm(a)),
                    ret: d.curves.ret.clone(),
                    ..Curves::default()
                })
                .collect();
            if runs.is_empty() {
                continue;
            }
            let n = runs.len();
            for (_, pts) in seed_bands(&runs, |c| &c.ret, x_max) {
                let seeds = if n == 1 {
                    String::new()
                } else {
                    format!(" ({n} seeds)")
                };
                series.push((
                    format!("{}{seeds}", algorithm(a)),
                    TAB10[i % TAB10.len()],
                    pts,
                ));
            }
        }
        let (lo, hi) = series
            .iter()
            .flat_map(|s| s.2.iter().flat_map(|p| [p.2, p.3]))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                (a.min(y), b.max(y))
            });
        let (lo, hi) = if lo.is_finite() {
            (lo, hi.max(lo + 1.0))
        } else {
            (0.0, 1.0)
        };
        let pad = 0.05 * (hi - lo);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "{label} ({}, {}, {})",
                    Axis::Uavs.count(u),
                    Axis::Mines.count(m),
                    Axis::Targets.count(t)
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..x_max, (lo - pad)..(hi + pad))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("environment steps")
            .y_desc("episode return")
            .label_style(("sans-serif", 13))
            .x_label_formatter(&|x| {
                if x_max >= 2e6 {
                    format!("{:.0}M", x / 1e6)
                } else if x_max >= 2e5 {
                    format!("{:.1}M", x / 1e6)
                } else {
                    format!("{:.0}k", x / 1e3)
                }
            })
            .draw()
            .map_err(|e| err(&e))?;
        for (label, color, pts) in series {
            let mut band: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.3)).collect();
            band.extend(pts.iter().rev().map(|p| (p.0, p.2)));
            chart
                .draw_series(std::iter::once(Polygon::new(band, color.mix(0.2).filled())))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p.0, p.1)),
                    color.stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))
}

/// A point of a seed band: (x, mean, lowest seed, highest seed).
type BandPoint = (f64, f64, f64, f64);

/// A metric of an episode, for box plots.
type Pick = fn(&EpisodeMetrics) -> f64;

/// A box plot's numbers (Tukey's): the quartiles (linear interpolation
/// between order statistics), the whiskers at the most extreme values within
/// 1.5 IQR of the box, and the values beyond them.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxStats {
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// The lowest value at or above `q1 - 1.5 IQR`.
    pub low: f64,
    /// The highest value at or below `q3 + 1.5 IQR`.
    pub high: f64,
    /// The values outside the whiskers.
    pub outliers: Vec<f64>,
}

impl BoxStats {
    /// The numbers of `values` (not empty, finite).
    pub fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |p: f64| {
            let r = p * (v.len() - 1) as f64;
            let (i, f) = (r.floor() as usize, r - r.floor());
            if i + 1 < v.len() {
                v[i] + f * (v[i + 1] - v[i])
            } else {
                v[i]
            }
        };
        let (q1, median, q3) = (at(0.25), at(0.5), at(0.75));
        let (lo_fence, hi_fence) = (q1 - 1.5 * (q3 - q1), q3 + 1.5 * (q3 - q1));
        let inside = || {
            v.iter()
                .copied()
                .filter(|&x| x >= lo_fence && x <= hi_fence)
        };
        Self {
            q1,
            median,
            q3,
            low: inside().fold(f64::INFINITY, f64::min),
            high: inside().fold(f64::NEG_INFINITY, f64::max),
            outliers: v
                .iter()
                .copied()
                .filter(|&x| x < lo_fence || x > hi_fence)
                .collect(),
        }
    }
}

/// One box plot panel: for each x value (a count), a box per series, side
/// by side. `series[k].2[i]` holds series k's values at x value i.
fn box_panel(
    area: &Area<'_>,
    title: &str,
    x_desc: &str,
    xs: &[usize],
    series: &[(String, RGBColor, Vec<Vec<f64>>)],
) -> Result<()> {
    let all = series.iter().flat_map(|s| s.2.iter().flatten().copied());
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo, hi.max(lo + 1.0))
    } else {
        (0.0, 1.0)
    };
    let pad = 0.08 * (hi - lo);
    let labels: Vec<String> = xs.iter().map(usize::to_string).collect();
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.5..(xs.len() as f64 - 0.5), (lo - pad)..(hi + pad))
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .label_style(("sans-serif", 13))
        .x_labels(xs.len())
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                labels.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .disable_x_mesh()
        .draw()
        .map_err(|e| err(&e))?;
    let k = series.len().max(1) as f64;
    let slot = 0.8 / k;
    let half = 0.35 * slot;
    for (j, (label, color, values)) in series.iter().enumerate() {
        let color = *color;
        let style = color.stroke_width(2);
        let mut shapes: Vec<DynElement<'static, BitMapBackend<'_>, (f64, f64)>> = Vec::new();
        for (i, v) in values.iter().enumerate().filter(|(_, v)| !v.is_empty()) {
            let b = BoxStats::of(v);
            let x = i as f64 + (j as f64 - (k - 1.0) / 2.0) * slot;
            shapes.push(Rectangle::new([(x - half, b.q1), (x + half, b.q3)], style).into_dyn());
            shapes.push(
                PathElement::new(
                    vec![(x - half, b.median), (x + half, b.median)],
                    color.stroke_width(3),
                )
                .into_dyn(),
            );
            for (from, to) in [(b.q3, b.high), (b.q1, b.low)] {
                shapes.push(PathElement::new(vec![(x, from), (x, to)], style).into_dyn());
                shapes.push(
                    PathElement::new(vec![(x - half / 2.0, to), (x + half / 2.0, to)], style)
                        .into_dyn(),
                );
            }
            for y in b.outliers {
                shapes.push(Circle::new((x, y), 2, color.stroke_width(1)).into_dyn());
            }
        }
        chart
            .draw_series(shapes)
            .map_err(|e| err(&e))?
            .label(label.clone())
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| err(&e))?;
    Ok(())
}

/// Figs 6-8: one varied count against the four metrics.
fn fig_metrics(ctx: &Context, fig: u32, axis: Axis, out: &Path) -> Result<()> {
    let xs = axis.values(&ctx.spec);
    let root = BitMapBackend::new(out, (1400, 900)).into_drawing_area();
    let (u, m, t) = ctx.base;
    let others = match axis {
        Axis::Targets => format!("{m} mines, {u} UAVs"),
        Axis::Mines => format!("{t} targets, {u} UAVs"),
        Axis::Uavs => format!("{t} targets, {m} mines"),
    };
    let body = canvas(
        &root,
        &format!("Fig {fig}. Increasing {} ({others})", axis.name()),
        &[&ctx.caption, BOXES],
    )?;
    let panels: [(&str, Pick); 4] = [
        ("(a) targets destroyed", |e| e.targets_destroyed.into()),
        ("(b) mines triggered (UAVs destroyed)", |e| {
            e.mines_triggered.into()
        }),
        ("(c) live UAVs", |e| e.live_uavs.into()),
        ("(d) task time (s)", |e| e.task_time_s.into()),
    ];
    for (area, (title, pick)) in body.split_evenly((2, 2)).iter().zip(panels) {
        let series: Vec<(String, RGBColor, Vec<Vec<f64>>)> = ctx
            .architectures
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                let values = xs
                    .iter()
                    .map(|&n| {
                        ctx.runs_at(a, axis.point(ctx.base, n))
                            .iter()
                            .flat_map(|d| d.episodes.iter().map(pick))
                            .collect()
                    })
                    .collect();
                (algorithm(a).to_string(), TAB10[i % TAB10.len()], values)
            })
            .collect();
        box_panel(area, title, axis.name(), xs, &series)?;
    }
    root.present().map_err(|e| err(&e))
}

/// Fig 9: mines discovered against each count, one panel per architecture.
fn fig9(ctx: &Context, out: &Path) -> Result<()> {
    let xs: Vec<usize> = {
        let mut v: Vec<usize> = Axis::ALL
            .iter()
            .flat_map(|a| a.values(&ctx.spec).to_vec())
            .collect();
        v.sort_unstable();
        v.dedup();
        if v.is_empty() {
            v.push(ctx.base.0);
        }
        v
    };
    let n = ctx.architectures.len();
    let root = BitMapBackend::new(out, (800 * n as u32, 520)).into_drawing_area();
    let body = canvas(
        &root,
        "Fig 9. Mines discovered with increasing targets, mines and UAVs (the others at the base's counts)",
        &[&ctx.caption, BOXES],
    )?;
    for (k, (area, &a)) in body
        .split_evenly((1, n))
        .iter()
        .zip(&ctx.architectures)
        .enumerate()
    {
        let series: Vec<(String, RGBColor, Vec<Vec<f64>>)> = Axis::ALL
            .iter()
            .enumerate()
            .filter(|(_, axis)| !axis.values(&ctx.spec).is_empty())
            .map(|(i, &axis)| {
                let values = xs
                    .iter()
                    .map(|&c| {
                        if !axis.values(&ctx.spec).contains(&c) {
                            return Vec::new();
                        }
                        ctx.runs_at(a, axis.point(ctx.base, c))
                            .iter()
                            .flat_map(|d| d.episodes.iter().map(|e| f64::from(e.mines_discovered)))
                            .collect()
                    })
                    .collect();
                (
                    format!("increasing {}", axis.name()),
                    TAB10[(i + 2) % TAB10.len()],
                    values,
                )
            })
            .collect();
        let letter = (b'a' + k as u8) as char;
        box_panel(
            area,
            &format!("({letter}) {}", algorithm(a)),
            "count",
            &xs,
            &series,
        )?;
    }
    root.present().map_err(|e| err(&e))
}

/// The evaluation of every finished run: mean ±half-width of the 95%
/// confidence interval, per metric.
fn summary_md(ctx: &Context) -> String {
    let mut s = format!(
        "# Sweep `{}`: evaluation per run\n\n{}. Each cell: mean ±half-width of its 95% confidence interval (for the success rate, the larger side of its Wilson interval).\n\n",
        ctx.spec.name, ctx.caption
    );
    s += "| run | algorithm | UAVs | mines | targets | success rate | targets destroyed | mines triggered | mines discovered | live UAVs | task time (s) | return |\n";
    s += "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for d in &ctx.done {
        let r = &d.report;
        let (u, m, t) = d.point;
        let cell = |e: &glide_learn::eval::Estimate, k: usize| {
            let half = (e.mean - e.ci95[0]).max(e.ci95[1] - e.mean);
            format!("{:.k$} ±{:.k$}", e.mean, half)
        };
        s += &format!(
            "| {} | {} | {u} | {m} | {t} | {} | {} | {} | {} | {} | {} | {} |\n",
            d.name,
            algorithm(d.architecture),
            cell(&r.success_rate, 2),
            cell(&r.targets_destroyed, 2),
            cell(&r.mines_triggered, 2),
            cell(&r.mines_discovered, 2),
            cell(&r.live_uavs, 2),
            cell(&r.task_time_s, 1),
            cell(&r.episode_return, 1),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_stats_are_tukeys() {
        // Quartiles by linear interpolation: 1..=9 gives 3, 5, 7.
        let b = BoxStats::of(&[9.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
        assert_eq!((b.q1, b.median, b.q3), (3.0, 5.0, 7.0));
        assert_eq!((b.low, b.high), (1.0, 9.0));
        assert!(b.outliers.is_empty());
        // 30 lies beyond q3 + 1.5 IQR = 7 + 6 (IQR 4): an outlier; the
        // whisker stops at the highest value inside, not at the fence.
        let b = BoxStats::of(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 30.0]);
        assert_eq!((b.high, b.outliers.clone()), (8.0, vec![30.0]));
        let b = BoxStats::of(&[2.0]);
        assert_eq!(
            (b.q1, b.median, b.q3, b.low, b.high),
            (2.0, 2.0, 2.0, 2.0, 2.0)
        );
    }

    #[test]
    fn counts_read_as_words() {
        assert_eq!(Axis::Targets.count(1), "1 target");
        assert_eq!(Axis::Uavs.count(1), "1 UAV");
        assert_eq!(Axis::Mines.count(6), "6 mines");
    }
}
