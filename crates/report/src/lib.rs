//! Self-contained HTML reports: tables and inline SVG plots, no scripts, no external assets.
//!
//! The crate knows nothing of models or filters: callers hand it numbers in display units
//! (angles in degrees) with the axis labels that carry the units. Every plot is a
//! `<figure class="plot" data-series="a|b|...">` around one `<svg>`, so that a browser test
//! can check that each plot rendered with the series it should have. Plots are drawn with
//! plotters' SVG backend, whose text is SVG `<text>` rendered by the browser: no font files
//! are needed at build or run time.
//!
//! ```
//! use aerofit_report::{Report, Series};
//! let mut r = Report::new("Example");
//! r.heading("Time history");
//! let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.1).collect();
//! let y: Vec<f64> = t.iter().map(|t| t.sin()).collect();
//! r.time_series("u", "time [s]", "u [m/s]", &t, &[Series::line("measured", &y)]);
//! let html = r.finish();
//! assert!(html.contains("data-series=\"measured\"") && html.contains("<svg"));
//! ```
#![deny(missing_docs)]

use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;

/// Colours of successive series (Okabe-Ito, readable by colour-blind readers).
const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// Most points a line keeps; longer series are reduced to the minimum and maximum of each
/// bucket, so peaks survive.
const MAX_POINTS: usize = 1500;

const WIDTH: u32 = 900;
const HEIGHT: u32 = 280;

/// Stretches of the x axis filled behind a plot's lines, one legend entry for them all.
#[derive(Clone, Copy, Debug)]
pub struct Shade<'a> {
    /// The stretches, (start, end).
    pub spans: &'a [(f64, f64)],
    /// The legend's name.
    pub name: &'a str,
}

/// The shades' colours, in the order the shades are given: red, amber, then blue.
const SHADE_COLOURS: [RGBColor; 3] = [
    RGBColor(230, 80, 80),
    RGBColor(230, 160, 40),
    RGBColor(80, 120, 220),
];

/// One line of a plot.
#[derive(Clone, Debug)]
pub struct Series<'a> {
    name: String,
    y: &'a [f64],
    dashed: bool,
}

impl<'a> Series<'a> {
    /// A solid line.
    pub fn line(name: &str, y: &'a [f64]) -> Self {
        Self {
            name: name.to_owned(),
            y,
            dashed: false,
        }
    }

    /// A thin, translucent line (bounds, references).
    pub fn dashed(name: &str, y: &'a [f64]) -> Self {
        Self {
            name: name.to_owned(),
            y,
            dashed: true,
        }
    }
}

/// An HTML report being built.
#[derive(Clone, Debug)]
pub struct Report {
    title: String,
    body: String,
    plots: usize,
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Indices to keep of a series of `n` points: all of them, or the first, last, the gaps,
/// and the minimum and maximum of each of `MAX_POINTS / 2` buckets.
fn decimate(x: &[f64], ys: &[&[f64]]) -> Vec<usize> {
    let n = x.len();
    if n <= MAX_POINTS {
        return (0..n).collect();
    }
    let buckets = MAX_POINTS / 2;
    let mut keep = vec![0, n - 1];
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, ((b + 1) * n / buckets).min(n));
        for y in ys {
            let slice = &y[lo..hi];
            let arg = |better: fn(f64, f64) -> bool| {
                slice
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .fold(None, |best: Option<(usize, f64)>, (i, &v)| match best {
                        Some((_, bv)) if !better(v, bv) => best,
                        _ => Some((i, v)),
                    })
                    .map(|(i, _)| lo + i)
            };
            keep.extend(arg(|a, b| a < b));
            keep.extend(arg(|a, b| a > b));
        }
    }
    // Gaps (a NaN in any series) stay, so that lines still break there.
    keep.extend((0..n).filter(|&i| ys.iter().any(|y| y[i].is_nan())));
    keep.sort_unstable();
    keep.dedup();
    keep
}

/// The y range of a plot: from the 0.5th to the 99.5th percentile of the finite values,
/// widened by a tenth, so that a start-up transient (a filter's initial sigma) does not
/// flatten the rest of the flight.
fn robust_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (-1.0, 1.0);
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    let (lo, hi) = (at(0.005), at(0.995));
    let pad = ((hi - lo) * 0.1).max(1e-9);
    if hi - lo < 1e-12 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo - pad, hi + pad)
    }
}

/// The range of the finite values, widened a little (and to a unit span if flat).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    if hi - lo < 1e-12 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo - pad, hi + pad)
    }
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

fn plot_error(e: impl std::fmt::Display) -> String {
    format!(
        "<p class=\"error\">plot failed: {}</p>",
        escape(&e.to_string())
    )
}

impl Report {
    /// An empty report titled `title`.
    pub fn new(title: &str) -> Self {
        Self {
            title: title.to_owned(),
            body: String::new(),
            plots: 0,
        }
    }

    /// Number of plots so far.
    pub fn plot_count(&self) -> usize {
        self.plots
    }

    /// A section heading.
    pub fn heading(&mut self, text: &str) {
        let _ = writeln!(self.body, "<h2>{}</h2>", escape(text));
    }

    /// A sub-heading.
    pub fn subheading(&mut self, text: &str) {
        let _ = writeln!(self.body, "<h3>{}</h3>", escape(text));
    }

    /// A paragraph of plain text.
    pub fn paragraph(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p>{}</p>", escape(text));
    }

    /// A table with a header row; cells are plain text.
    pub fn table(&mut self, header: &[&str], rows: &[Vec<String>]) {
        self.body.push_str("<table>\n<tr>");
        for h in header {
            let _ = write!(self.body, "<th>{}</th>", escape(h));
        }
        self.body.push_str("</tr>\n");
        for row in rows {
            self.body.push_str("<tr>");
            for cell in row {
                let _ = write!(self.body, "<td>{}</td>", escape(cell));
            }
            self.body.push_str("</tr>\n");
        }
        self.body.push_str("</table>\n");
    }

    fn figure(&mut self, title: &str, series: &[&str], svg: Result<String, String>) {
        self.plots += 1;
        let names = series
            .iter()
            .map(|s| escape(s))
            .collect::<Vec<_>>()
            .join("|");
        let _ = writeln!(
            self.body,
            "<figure class=\"plot\" id=\"plot-{}\" data-series=\"{}\">",
            self.plots, names
        );
        match svg {
            Ok(svg) => self.body.push_str(&svg),
            Err(e) => self.body.push_str(&e),
        }
        let _ = writeln!(
            self.body,
            "<figcaption>{}</figcaption>\n</figure>",
            escape(title)
        );
    }

    /// Lines over a common x axis (`x` and every series the same length).
    pub fn time_series(
        &mut self,
        title: &str,
        x_label: &str,
        y_label: &str,
        x: &[f64],
        series: &[Series<'_>],
    ) {
        self.time_series_shaded(title, x_label, y_label, x, series, &[]);
    }

    /// [`Report::time_series`] with each shade's x spans filled in a light colour behind the
    /// lines (red for the first, amber for the second, blue for the third), named in the
    /// legend (stretches
    /// where an estimate should not be trusted, or where it stands on an extrapolation).
    pub fn time_series_shaded(
        &mut self,
        title: &str,
        x_label: &str,
        y_label: &str,
        x: &[f64],
        series: &[Series<'_>],
        shades: &[Shade<'_>],
    ) {
        let svg = draw(|area| {
            let ys: Vec<&[f64]> = series.iter().map(|s| s.y).collect();
            let keep = decimate(x, &ys);
            let (x0, x1) = range(x.iter().copied());
            let (y0, y1) = robust_range(ys.iter().flat_map(|y| y.iter().copied()));
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(plot_error)?;
            for (shade, colour) in shades.iter().zip(SHADE_COLOURS) {
                let fill = colour.mix(0.18);
                for (k, &(a, b)) in shade.spans.iter().enumerate() {
                    let drawn = chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(a.max(x0), y0), (b.min(x1), y1)],
                            fill.filled(),
                        )))
                        .map_err(plot_error)?;
                    if k == 0 {
                        drawn.label(shade.name.to_owned()).legend(move |(x, y)| {
                            Rectangle::new([(x, y - 5), (x + 18, y + 5)], fill.filled())
                        });
                    }
                }
            }
            for (k, s) in series.iter().enumerate() {
                let colour = PALETTE[k % PALETTE.len()];
                // Runs of finite samples: a NaN breaks the line (gaps between maneuvers).
                let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                for &i in &keep {
                    if s.y[i].is_finite() && x[i].is_finite() {
                        runs.last_mut()
                            .expect("invariant: runs is never empty")
                            .push((x[i], s.y[i].clamp(y0, y1)));
                    } else if !runs.last().is_some_and(Vec::is_empty) {
                        runs.push(Vec::new());
                    }
                }
                runs.retain(|r| !r.is_empty());
                // Bounds and references: thin and translucent, under the solid lines' weight.
                let style = if s.dashed {
                    ShapeStyle::from(&colour.mix(0.6)).stroke_width(1)
                } else {
                    ShapeStyle::from(&colour).stroke_width(2)
                };
                for (r, points) in runs.into_iter().enumerate() {
                    let drawn = chart
                        .draw_series(LineSeries::new(points, style))
                        .map_err(plot_error)?;
                    if r == 0 {
                        drawn.label(s.name.clone()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], colour)
                        });
                    }
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(plot_error)?;
            Ok(())
        });
        let mut names: Vec<&str> = series.iter().map(|s| s.name.as_str()).collect();
        names.extend(
            shades
                .iter()
                .zip(SHADE_COLOURS)
                .filter(|(shade, _)| !shade.spans.is_empty())
                .map(|(shade, _)| shade.name),
        );
        self.figure(title, &names, svg);
    }

    /// A value with its +-`bound` band around zero (e.g. an estimate error and the
    /// filter's 3 sigma), with the shades as in [`Report::time_series_shaded`].
    /// `labels` are the x and y axis labels.
    #[allow(clippy::too_many_arguments)]
    pub fn band(
        &mut self,
        title: &str,
        (x_label, y_label): (&str, &str),
        x: &[f64],
        value: &Series<'_>,
        bound: &[f64],
        bound_name: &str,
        shades: &[Shade<'_>],
    ) {
        let upper: Vec<f64> = bound.to_vec();
        let lower: Vec<f64> = bound.iter().map(|b| -*b).collect();
        self.time_series_shaded(
            title,
            x_label,
            y_label,
            x,
            &[
                value.clone(),
                Series::dashed(&format!("+{bound_name}"), &upper),
                Series::dashed(&format!("-{bound_name}"), &lower),
            ],
            shades,
        );
    }

    /// A histogram of `values` with the Gaussian density of standard deviation `sigma` (and
    /// zero mean) over it, both as densities.
    pub fn histogram(&mut self, title: &str, x_label: &str, values: &[f64], sigma: f64) {
        let svg = draw(|area| {
            let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
            let reach = (4.0 * sigma).max(
                finite
                    .iter()
                    .fold(0.0f64, |m, v| m.max(v.abs()))
                    .min(8.0 * sigma.max(1e-12)),
            );
            let (x0, x1) = (-reach.max(1e-9), reach.max(1e-9));
            let bins = 40usize;
            let width = (x1 - x0) / bins as f64;
            let mut counts = vec![0usize; bins];
            for v in &finite {
                let b = ((v - x0) / width).floor();
                if b >= 0.0 && (b as usize) < bins {
                    counts[b as usize] += 1;
                }
            }
            let n = finite.len().max(1) as f64;
            let density: Vec<f64> = counts.iter().map(|c| *c as f64 / (n * width)).collect();
            let gauss = |x: f64| {
                (-(x * x) / (2.0 * sigma * sigma)).exp()
                    / (sigma * (2.0 * std::f64::consts::PI).sqrt())
            };
            let peak = density
                .iter()
                .copied()
                .fold(gauss(0.0), f64::max)
                .max(1e-12);
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, 0.0..peak * 1.1)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc("probability density")
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(plot_error)?;
            chart
                .draw_series(density.iter().enumerate().map(|(k, d)| {
                    let left = x0 + k as f64 * width;
                    Rectangle::new(
                        [(left, 0.0), (left + width, *d)],
                        PALETTE[0].mix(0.5).filled(),
                    )
                }))
                .map_err(plot_error)?
                .label("errors")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 18, y + 5)], PALETTE[0].mix(0.5).filled())
                });
            let curve: Vec<(f64, f64)> = (0..=200)
                .map(|k| {
                    let x = x0 + (x1 - x0) * k as f64 / 200.0;
                    (x, gauss(x))
                })
                .collect();
            chart
                .draw_series(LineSeries::new(
                    curve,
                    ShapeStyle::from(&PALETTE[1]).stroke_width(2),
                ))
                .map_err(plot_error)?
                .label("Gaussian of the filter's sigma")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], PALETTE[1]));
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .draw()
                .map_err(plot_error)?;
            Ok(())
        });
        self.figure(title, &["errors", "Gaussian of the filter's sigma"], svg);
    }

    /// A heat map of a square matrix in [-1, 1] (a correlation matrix) with row labels.
    pub fn heatmap(&mut self, title: &str, labels: &[String], matrix: &[Vec<f64>]) {
        let n = labels.len();
        let svg = draw(|area| {
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(20)
                .y_label_area_size(170)
                .build_cartesian_2d(0..n as i32, 0..n as i32)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(n.min(40))
                .y_labels(n.min(40))
                .y_label_formatter(&|k| {
                    labels
                        .get(n.saturating_sub(1 + *k as usize))
                        .cloned()
                        .unwrap_or_default()
                })
                .x_label_formatter(&|k| format!("{}", k + 1))
                .draw()
                .map_err(plot_error)?;
            let colour = |v: f64| {
                let v = v.clamp(-1.0, 1.0);
                let (r, g, b) = if v >= 0.0 {
                    (255.0, 255.0 * (1.0 - v), 255.0 * (1.0 - v))
                } else {
                    (255.0 * (1.0 + v), 255.0 * (1.0 + v), 255.0)
                };
                RGBColor(r as u8, g as u8, b as u8)
            };
            chart
                .draw_series((0..n).flat_map(|i| {
                    (0..n).map(move |j| {
                        let v = matrix.get(i).and_then(|r| r.get(j)).copied().unwrap_or(0.0);
                        let row = (n - 1 - i) as i32;
                        Rectangle::new(
                            [(j as i32, row), (j as i32 + 1, row + 1)],
                            colour(v).filled(),
                        )
                    })
                }))
                .map_err(plot_error)?;
            Ok(())
        });
        self.figure(title, &["correlation"], svg);
    }

    /// The finished page.
    pub fn finish(self) -> String {
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{title}</h1>\n{body}</body>\n</html>\n",
            title = escape(&self.title),
            body = self.body
        )
    }
}

const STYLE: &str = "body{font-family:sans-serif;max-width:960px;margin:1em auto;color:#222}\
table{border-collapse:collapse;margin:0.5em 0;font-size:0.9em}\
td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}th{background:#f2f2f2}\
figure{margin:0.5em 0}figcaption{font-size:0.9em;color:#555}.error{color:#b00}";

/// Draws into a fresh SVG of the standard size.
fn draw(body: impl FnOnce(&Area<'_>) -> Result<(), String>) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        body(&root)?;
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_of_plot_renders_its_series_into_the_page() {
        let mut r = Report::new("t <&> t");
        let x: Vec<f64> = (0..5000).map(|k| k as f64 * 0.02).collect();
        let y: Vec<f64> = x.iter().map(|t| t.sin()).collect();
        let b: Vec<f64> = x.iter().map(|_| 1.5).collect();
        r.time_series(
            "ts",
            "time [s]",
            "u [m/s]",
            &x,
            &[Series::line("a", &y), Series::dashed("b", &y)],
        );
        r.band(
            "band",
            ("time [s]", "error [deg]"),
            &x,
            &Series::line("error", &y),
            &b,
            "3 sigma",
            &[
                Shade {
                    spans: &[(10.0, 20.0), (60.0, 61.0)],
                    name: "inconsistent",
                },
                Shade {
                    spans: &[(30.0, 35.0)],
                    name: "beyond the envelope",
                },
            ],
        );
        r.histogram("hist", "error [deg]", &y, 0.7);
        r.heatmap(
            "heat",
            &["p1".into(), "p2".into()],
            &[vec![1.0, -0.5], vec![-0.5, 1.0]],
        );
        r.table(&["a", "b"], &[vec!["1".into(), "<2>".into()]]);
        assert_eq!(r.plot_count(), 4);
        let html = r.finish();
        assert_eq!(html.matches("<svg").count(), 4);
        assert!(html.contains("t &lt;&amp;&gt; t") && html.contains("&lt;2&gt;"));
        assert!(
            html.contains(
                "data-series=\"error|+3 sigma|-3 sigma|inconsistent|beyond the envelope\""
            )
        );
        // The shaded spans are drawn, each shade in its colour: two spans and the legend,
        // one span and the legend.
        assert_eq!(html.matches("fill=\"#E65050\"").count(), 3);
        assert_eq!(html.matches("fill=\"#E6A028\"").count(), 2);
        assert!(!html.contains("plot failed"));
        // Long series are reduced but keep their extremes.
        let keep = decimate(&x, &[&y]);
        assert!(keep.len() <= 2 * MAX_POINTS + 2 && keep.len() > MAX_POINTS / 2);
        let kept_max = keep.iter().map(|&i| y[i]).fold(f64::MIN, f64::max);
        assert!((kept_max - y.iter().copied().fold(f64::MIN, f64::max)).abs() < 1e-12);
    }
}
