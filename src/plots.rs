//! Training plots as PNG and SVG: learning curve, entropy and temperature, losses, and the
//! action distribution early vs late in training.

use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::run_dir::{ACTIONS, ActionHistograms, EVALS, METRICS, read_csv};

/// Width and height of every plot, in pixels.
pub const PLOT_SIZE: (u32, u32) = (1200, 700);
/// The plot files, without extension.
pub const PLOTS: [&str; 4] = ["learning_curve", "entropy_alpha", "losses", "actions"];

static FONT: std::sync::Once = std::sync::Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
        // The embedded font is valid; if registration ever failed, text would be missing, not
        // the plot.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

type Series = (String, Vec<(f64, f64)>);

fn column(header: &[String], rows: &[Vec<Option<f64>>], x: &str, y: &str) -> Vec<(f64, f64)> {
    let (Some(xi), Some(yi)) = (
        header.iter().position(|h| h == x),
        header.iter().position(|h| h == y),
    ) else {
        return Vec::new();
    };
    rows.iter()
        .filter_map(|r| Some((r.get(xi).copied()??, r.get(yi).copied()??)))
        .collect()
}

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let pts = series.iter().flat_map(|s| s.1.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    if x1 - x0 < 1e-9 {
        x1 = x0 + 1.0;
    }
    let pad = ((y1 - y0) * 0.05).max(1e-6);
    ((x0, x1), (y0 - pad, y1 + pad))
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
];

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plot: {e:?}")
}

fn line_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let ((x0, x1), (y0, y1)) = bounds(series);
    // Enough decimals to tell the tick labels apart, no more.
    let decimals = (2.0 - (y1 - y0).log10().floor()).clamp(0.0, 4.0) as usize;
    let y_format = move |y: &f64| format!("{y:.decimals$}");
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 26))
        .margin(12)
        .margin_right(40)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_labels(6)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&y_format)
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(err)?;
    for (i, (name, pts)) in series.iter().enumerate() {
        if pts.is_empty() {
            continue;
        }
        let color = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(err)?
            .label(name.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
        if pts.len() < 60 {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(err)?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

fn histogram_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    h: &ActionHistograms,
    dim: usize,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (lo, hi) = (h.low[dim], h.high[dim]);
    let width = (hi - lo) / h.bins as f64;
    let density = |counts: &[u64]| -> Vec<f64> {
        let total: u64 = counts.iter().sum();
        counts
            .iter()
            .map(|&c| {
                if total == 0 {
                    0.0
                } else {
                    c as f64 / total as f64 / width
                }
            })
            .collect()
    };
    let early = density(&h.early[dim]);
    let late = density(&h.late[dim]);
    let ymax = early
        .iter()
        .chain(&late)
        .copied()
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.1;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .margin_right(40)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(lo..hi, 0.0..ymax)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("action value")
        .y_desc("density")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(err)?;
    let early_label = format!("early (steps < {})", h.early_until);
    let late_label = format!("late (steps >= {})", h.late_from);
    for (i, (label, d)) in [(early_label, &early), (late_label, &late)]
        .into_iter()
        .enumerate()
    {
        let color = COLORS[i];
        chart
            .draw_series(d.iter().enumerate().map(|(b, &y)| {
                let x = lo + b as f64 * width;
                Rectangle::new([(x, 0.0), (x + width, y)], color.mix(0.45).filled())
            }))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], color.mix(0.6).filled())
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperMiddle)
        .draw()
        .map_err(err)?;
    Ok(())
}

fn render<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, which: &str, run: &Path) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let (mh, mrows) = read_csv(&run.join(METRICS)).unwrap_or_default();
    match which {
        "learning_curve" => {
            let (eh, erows) = read_csv(&run.join(EVALS)).unwrap_or_default();
            let series = vec![
                (
                    "episode return (training)".to_string(),
                    column(&mh, &mrows, "step", "episode_return"),
                ),
                (
                    "eval return (deterministic)".to_string(),
                    column(&eh, &erows, "step", "mean_return"),
                ),
            ];
            line_chart(
                &root,
                "Learning curve",
                "environment steps",
                "episode return",
                &series,
            )?;
        }
        "entropy_alpha" => {
            let panels = root.split_evenly((1, 2));
            line_chart(
                &panels[0],
                "Policy entropy",
                "environment steps",
                "entropy estimate (nats)",
                &[("entropy".into(), column(&mh, &mrows, "step", "entropy"))],
            )?;
            line_chart(
                &panels[1],
                "Temperature",
                "environment steps",
                "alpha",
                &[("alpha".into(), column(&mh, &mrows, "step", "alpha"))],
            )?;
        }
        "losses" => {
            let panels = root.split_evenly((1, 3));
            let mut critic = vec![(
                "critic loss (Q1 + Q2)".to_string(),
                column(&mh, &mrows, "step", "critic_loss"),
            )];
            let value = column(&mh, &mrows, "step", "value_loss");
            if value.iter().any(|p| p.1 != 0.0) {
                critic.push(("value loss".into(), value));
            }
            line_chart(
                &panels[0],
                "Critic loss",
                "environment steps",
                "loss",
                &critic,
            )?;
            line_chart(
                &panels[1],
                "Actor loss",
                "environment steps",
                "loss",
                &[(
                    "actor loss".into(),
                    column(&mh, &mrows, "step", "actor_loss"),
                )],
            )?;
            line_chart(
                &panels[2],
                "Q values",
                "environment steps",
                "mean Q on minibatches",
                &[("Q mean".into(), column(&mh, &mrows, "step", "q_mean"))],
            )?;
        }
        "actions" => {
            let h = ActionHistograms::load(&run.join(ACTIONS))?
                .ok_or_else(|| anyhow!("plot: {} is missing", run.join(ACTIONS).display()))?;
            let dims = h.low.len();
            let panels = root.split_evenly((1, dims.max(1)));
            for (d, panel) in panels.iter().enumerate() {
                histogram_chart(panel, &format!("Action space usage, dimension {d}"), &h, d)?;
            }
        }
        _ => unreachable!("unknown plot {which}"),
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Writes every plot of a run as `plots/<name>.png` and `.svg`.
pub fn write_all(run: &Path) -> Result<()> {
    register_font();
    let dir = run.join("plots");
    std::fs::create_dir_all(&dir)?;
    for which in PLOTS {
        let png = dir.join(format!("{which}.png"));
        render(
            BitMapBackend::new(&png, PLOT_SIZE).into_drawing_area(),
            which,
            run,
        )?;
        let svg = dir.join(format!("{which}.svg"));
        render(
            SVGBackend::new(&svg, PLOT_SIZE).into_drawing_area(),
            which,
            run,
        )?;
    }
    Ok(())
}
