//! PNG pictures: reward and occupancy heatmaps (learned beside true), learning curves.
//!
//! Drawn with plotters' bitmap backend and a font compiled into the binary (DejaVu Sans), so
//! plotting needs no system library. Each picture is drawn to a temporary file beside the
//! target and renamed, like every other output.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{Context, Result};
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in; failing to parse it would be a build defect.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One heatmap panel: `values` laid out row-major on a grid `width` cells wide.
pub struct Heatmap<'a> {
    /// Caption above the panel.
    pub title: String,
    /// Cell values, row-major.
    pub values: &'a [f64],
    /// Cells per row.
    pub width: usize,
}

/// One line of a learning curve.
pub struct Series {
    /// Legend label (no legend when the only series has an empty name).
    pub name: String,
    /// `(x, y)` points in order; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
}

/// Draw into a temporary `.png` beside `out`, then rename it onto `out`.
fn draw_atomically(
    out: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    register_font();
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = out
        .file_name()
        .with_context(|| format!("{}: not a file path", out.display()))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}.png",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        {
            let root = BitMapBackend::new(&tmp, size).into_drawing_area();
            root.fill(&WHITE)?;
            draw(&root)?;
            root.present()
                .with_context(|| format!("writing {}", out.display()))?;
        }
        std::fs::rename(&tmp, out).with_context(|| format!("writing {}", out.display()))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Heatmaps side by side, each with its own colour scale (viridis) and a colour bar.
pub fn heatmaps(panels: &[Heatmap<'_>], out: &Path) -> Result<()> {
    anyhow::ensure!(!panels.is_empty(), "nothing to plot");
    let cell = 420u32;
    let size = (cell * panels.len() as u32, cell - 30);
    draw_atomically(out, size, |root| {
        let areas = root.split_evenly((1, panels.len()));
        for (area, panel) in areas.iter().zip(panels) {
            draw_heatmap(area, panel)?;
        }
        Ok(())
    })
}

/// A tick label: whole numbers without a decimal point ("200000", not "200000.0"); others in
/// the shortest form that tells neighbouring ticks apart.
fn tick(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else if v.abs() < 1e-2 || v.abs() >= 1e15 {
        format!("{v:.1e}")
    } else {
        format!("{v:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

fn draw_heatmap(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &Heatmap<'_>,
) -> Result<()> {
    let w = panel.width.max(1);
    let h = panel.values.len().div_ceil(w);
    let (lo, hi) = finite_range(panel.values);
    let (main, bar) = area.split_horizontally(area.dim_in_pixel().0 - 70);
    let mut chart = ChartBuilder::on(&main)
        .caption(&panel.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(20)
        .y_label_area_size(30)
        // Cell k is centred on k, so the axes' ticks fall on cells and read 0-based on both.
        .build_cartesian_2d(-0.5..w as f64 - 0.5, -0.5..h as f64 - 0.5)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&|x| format!("{}", x.round() as i64))
        .y_label_formatter(&|y| format!("{}", (h as f64 - 1.0 - y).round() as i64))
        .label_style(("sans-serif", 12))
        .draw()?;
    chart.draw_series(panel.values.iter().enumerate().map(|(i, &v)| {
        // Row 0 at the top, as the grid is printed.
        let (x, y) = ((i % w) as f64, (h - 1 - i / w) as f64);
        let c = ViridisRGB.get_color_normalized(v as f32, lo as f32, hi as f32);
        Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], c.filled())
    }))?;
    // Colour bar with its range.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(34)
        .margin_bottom(28)
        .margin_right(40)
        .y_label_area_size(0)
        .build_cartesian_2d(0..1, lo..hi.max(lo + f64::EPSILON))?;
    let steps = 64;
    cb.draw_series((0..steps).map(|k| {
        let a = lo + (hi - lo) * k as f64 / steps as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
        let c = ViridisRGB.get_color_normalized(a as f32, lo as f32, hi as f32);
        Rectangle::new([(0, a), (1, b)], c.filled())
    }))?;
    let font = ("sans-serif", 12).into_font();
    for (v, y) in [(hi, 34), (lo, bar.dim_in_pixel().1 as i32 - 40)] {
        bar.draw(&Text::new(
            format!("{v:.3}"),
            (bar.dim_in_pixel().0 as i32 - 40, y),
            font.clone(),
        ))?;
    }
    Ok(())
}

/// Learning curves on shared axes.
pub fn curves(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    out: &Path,
) -> Result<()> {
    let pts = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    anyhow::ensure!(x0.is_finite(), "nothing finite to plot");
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    draw_atomically(out, (800, 500), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
        chart
            .configure_mesh()
            .x_desc(xlabel)
            .y_desc(ylabel)
            .x_label_formatter(&|x| tick(*x))
            .y_label_formatter(&|y| tick(*y))
            .label_style(("sans-serif", 13))
            .draw()?;
        for (k, s) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    s.points
                        .iter()
                        .copied()
                        .filter(|(x, y)| x.is_finite() && y.is_finite()),
                    color.stroke_width(2),
                ))?
                .label(s.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        if series.len() > 1 || series.iter().any(|s| !s.name.is_empty()) {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()?;
        }
        Ok(())
    })
}

fn finite_range(v: &[f64]) -> (f64, f64) {
    let (lo, hi) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        (0.0, 1.0)
    } else if hi - lo < 1e-12 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn ticks_read_as_numbers() {
        assert_eq!(super::tick(200000.0), "200000");
        assert_eq!(super::tick(-3.0), "-3");
        assert_eq!(super::tick(0.5), "0.5");
        assert_eq!(super::tick(0.25), "0.25");
        assert_eq!(super::tick(1.125), "1.125");
        assert_eq!(super::tick(0.0001), "1.0e-4");
    }

    use super::*;

    #[test]
    fn heatmap_and_curve_write_pngs() {
        let dir = tempfile::tempdir().unwrap();
        let v: Vec<f64> = (0..64).map(|i| (i as f64).sin()).collect();
        let p = dir.path().join("h.png");
        heatmaps(
            &[
                Heatmap {
                    title: "learned".into(),
                    values: &v,
                    width: 8,
                },
                Heatmap {
                    title: "true".into(),
                    values: &v,
                    width: 8,
                },
            ],
            &p,
        )
        .unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let c = dir.path().join("c.png");
        let s = Series {
            name: "loss".into(),
            points: (0..50)
                .map(|i| (i as f64, 1.0 / (1.0 + i as f64)))
                .collect(),
        };
        curves("curve", "iteration", "loss", &[s], &c).unwrap();
        assert_eq!(&std::fs::read(&c).unwrap()[1..4], b"PNG");
        // only the two pictures, no temporary files
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }
}
