//! Learning curves from `metrics.csv` files, drawn to PNG with plotters.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::FontStyle;

/// One run's curves: (env steps, value) per metric, where episodes ended.
pub struct Curves {
    /// Legend label.
    pub label: String,
    /// (env steps, mean return).
    pub ret: Vec<(f64, f64)>,
    /// (env steps, targets destroyed).
    pub targets: Vec<(f64, f64)>,
    /// (env steps, mines triggered).
    pub mines: Vec<(f64, f64)>,
    /// (env steps, live UAVs).
    pub live: Vec<(f64, f64)>,
}

/// Reads a run's `metrics.csv`.
pub fn read(metrics: &Path, label: &str) -> Result<Curves, String> {
    let text =
        std::fs::read_to_string(metrics).map_err(|e| format!("{}: {e}", metrics.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or("empty metrics file")?
        .split(',')
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column {name}", metrics.display()))
    };
    let (steps, ret, tg, mi, lv) = (
        col("env_steps")?,
        col("mean_return")?,
        col("targets_destroyed")?,
        col("mines_destroyed")?,
        col("live_uavs")?,
    );
    let mut c = Curves {
        label: label.into(),
        ret: Vec::new(),
        targets: Vec::new(),
        mines: Vec::new(),
        live: Vec::new(),
    };
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let get = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok());
        let (Some(x), Some(r)) = (get(steps), get(ret)) else {
            continue;
        };
        c.ret.push((x, r));
        c.targets.push((x, get(tg).unwrap_or(f64::NAN)));
        c.mines.push((x, get(mi).unwrap_or(f64::NAN)));
        c.live.push((x, get(lv).unwrap_or(f64::NAN)));
    }
    Ok(c)
}

/// Picks one metric's points out of a run's curves.
type Metric = fn(&Curves) -> &Vec<(f64, f64)>;

/// A centred moving average over `w` points.
fn smooth(v: &[(f64, f64)], w: usize) -> Vec<(f64, f64)> {
    (0..v.len())
        .map(|i| {
            let lo = i.saturating_sub(w / 2);
            let hi = (i + w / 2 + 1).min(v.len());
            let ys: Vec<f64> = v[lo..hi]
                .iter()
                .map(|p| p.1)
                .filter(|y| y.is_finite())
                .collect();
            (v[i].0, ys.iter().sum::<f64>() / ys.len().max(1) as f64)
        })
        .collect()
}

/// Draws four panels (return, targets destroyed, mines triggered, live UAVs) for every run.
pub fn draw(runs: &[Curves], out: &Path) -> Result<(), String> {
    let _ =
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    let err = |e: &dyn std::fmt::Display| format!("plot: {e}");
    let root = BitMapBackend::new(out, (1400, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let panels = root.split_evenly((2, 2));
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
    ];
    let metrics: [(&str, Metric); 4] = [
        ("mean episode return", |c| &c.ret),
        ("targets destroyed per episode", |c| &c.targets),
        ("mines triggered per episode", |c| &c.mines),
        ("live UAVs at episode end", |c| &c.live),
    ];
    let x_max = runs
        .iter()
        .flat_map(|c| c.ret.iter().map(|p| p.0))
        .fold(1.0f64, f64::max);
    for (panel, (title, pick)) in panels.iter().zip(metrics) {
        let ys: Vec<f64> = runs
            .iter()
            .flat_map(|c| pick(c).iter().map(|p| p.1))
            .filter(|y| y.is_finite())
            .collect();
        let (lo, hi) = ys
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
                (a.min(y), b.max(y))
            });
        let (lo, hi) = if lo.is_finite() {
            (lo, hi.max(lo + 1e-9))
        } else {
            (0.0, 1.0)
        };
        let pad = 0.05 * (hi - lo);
        let mut chart = ChartBuilder::on(panel)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max, (lo - pad)..(hi + pad))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("environment steps")
            .label_style(("sans-serif", 14))
            .x_label_formatter(&|x| format!("{:.1}M", x / 1e6))
            .draw()
            .map_err(|e| err(&e))?;
        for (i, c) in runs.iter().enumerate() {
            let color = colors[i % colors.len()];
            let raw = pick(c);
            chart
                .draw_series(LineSeries::new(raw.iter().copied(), color.mix(0.25)))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(LineSeries::new(smooth(raw, 25), color.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(c.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
