//! The drawing engine shared by the figure families: a [`Plot`] is a stack of [`Panel`]s, each
//! a set of [`Layer`]s (lines, bands, bars, coloured cells), drawn the same way to PNG and SVG.

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::sync::Once;

/// The embedded font (DejaVu Sans, Bitstream Vera licence, `assets/fonts/`).
static FONT: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");

/// Font family name the plots use; registered to the embedded font.
const FAMILY: &str = "sans-serif";

/// Registers the embedded font once.
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and known to parse; a failure would show as missing text.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Line style of a [`Layer::Line`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dash {
    /// Continuous.
    Solid,
    /// Long dashes (constraints, `P_FC,max` at `|gamma| = 0`).
    Dashed,
    /// Short dashes (`P_FC,max` at `|gamma| = 20` deg; the paper's dash-dot).
    Dotted,
}

/// One drawn element of a panel.
#[derive(Debug, Clone)]
pub enum Layer {
    /// A polyline.
    Line {
        /// Legend text (empty: no legend entry).
        label: String,
        /// Points `(x, y)`.
        points: Vec<(f64, f64)>,
        /// Colour.
        color: RGBColor,
        /// Style.
        dash: Dash,
    },
    /// A filled band between two curves sampled at the same `x`.
    Band {
        /// Legend text.
        label: String,
        /// `(x, lower, upper)`.
        points: Vec<(f64, f64, f64)>,
        /// Colour (drawn translucent).
        color: RGBColor,
    },
    /// Histogram bars `(lo, hi, count)`.
    Bars {
        /// Legend text.
        label: String,
        /// Bins.
        bins: Vec<(f64, f64, f64)>,
        /// Colour.
        color: RGBColor,
    },
    /// Coloured rectangles `(x0, y0, x1, y1, class)`, with one legend entry per class.
    Cells {
        /// Rectangles.
        cells: Vec<(f64, f64, f64, f64, usize)>,
        /// Legend text and colour of each class.
        classes: Vec<(String, RGBColor)>,
    },
}

/// One chart of a figure.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Title above the chart (may be empty).
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Fixed x range; `None`: from the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None`: from the data, with a margin.
    pub y_range: Option<(f64, f64)>,
    /// Legend in the upper right (otherwise lower right).
    pub legend_upper: bool,
    /// What is drawn.
    pub layers: Vec<Layer>,
}

impl Panel {
    /// An empty panel with labels.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            log_y: false,
            x_range: None,
            y_range: None,
            legend_upper: true,
            layers: Vec::new(),
        }
    }

    /// Adds a line.
    pub fn line(
        mut self,
        label: &str,
        points: Vec<(f64, f64)>,
        color: RGBColor,
        dash: Dash,
    ) -> Self {
        self.layers.push(Layer::Line {
            label: label.to_string(),
            points,
            color,
            dash,
        });
        self
    }

    /// The data range of the layers: `(xmin, xmax, ymin, ymax)` over finite values (positive y
    /// only on a log axis).
    fn data_range(&self) -> (f64, f64, f64, f64) {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        let log = self.log_y;
        let mut add = |x: f64, y: f64| {
            if x.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
            }
            if y.is_finite() && (!log || y > 0.0) {
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        };
        for l in &self.layers {
            match l {
                Layer::Line { points, .. } => points.iter().for_each(|&(x, y)| add(x, y)),
                Layer::Band { points, .. } => points.iter().for_each(|&(x, a, b)| {
                    add(x, a);
                    add(x, b);
                }),
                Layer::Bars { bins, .. } => bins.iter().for_each(|&(a, b, c)| {
                    add(a, 0.0);
                    add(b, c);
                }),
                Layer::Cells { cells, .. } => cells.iter().for_each(|&(a, b, c, d, _)| {
                    add(a, b);
                    add(c, d);
                }),
            }
        }
        if x0.partial_cmp(&x1).is_none_or(|o| o.is_gt()) {
            (x0, x1) = (0.0, 1.0);
        }
        if y0.partial_cmp(&y1).is_none_or(|o| o.is_gt()) {
            (y0, y1) = if log { (1e-3, 1.0) } else { (0.0, 1.0) };
        }
        (x0, x1, y0, y1)
    }

    /// The ranges the axes use.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (dx0, dx1, dy0, dy1) = self.data_range();
        let (x0, x1) = self.x_range.unwrap_or((dx0, dx1));
        let (x0, x1) = if x1 > x0 {
            (x0, x1)
        } else {
            (x0 - 0.5, x0 + 0.5)
        };
        let (y0, y1) = match self.y_range {
            Some(r) => r,
            None if self.log_y => (dy0 / 2.0, dy1 * 2.0),
            None => {
                let span = if dy1 > dy0 {
                    dy1 - dy0
                } else {
                    dy0.abs().max(1.0)
                };
                (dy0 - 0.06 * span, dy1 + 0.06 * span)
            }
        };
        ((x0, x1), (y0, y1))
    }
}

/// A figure: a vertical stack of panels, its size in pixels, and the CSV of its data.
#[derive(Debug, Clone)]
pub struct Plot {
    /// File stem.
    pub name: String,
    /// Title over the figure (may be empty).
    pub title: String,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
    /// Width and height [px].
    pub size: (u32, u32),
    /// The data behind the figure.
    pub csv: Vec<u8>,
}

impl Plot {
    /// A plot with the default size for its number of panels (1200 px wide; 650 px per panel
    /// for one, 450 px per panel for more).
    pub fn new(name: &str, title: &str, panels: Vec<Panel>, csv: Vec<u8>) -> Self {
        let n = panels.len().max(1) as u32;
        let h = if n == 1 { 650 } else { 80 + 430 * n };
        Self {
            name: name.to_string(),
            title: title.to_string(),
            panels,
            size: (1200, h),
            csv,
        }
    }
}

/// The CSV of the line layers of a plot, in long form: `panel, series, x, y`.
pub fn lines_csv(panels: &[Panel]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["panel", "series", "x", "y"])?;
    for p in panels {
        let panel = format!("{} vs {}", p.y_label, p.x_label);
        for l in &p.layers {
            if let Layer::Line { label, points, .. } = l {
                for (x, y) in points {
                    w.write_record([
                        panel.as_str(),
                        label.as_str(),
                        &format!("{x}"),
                        &format!("{y}"),
                    ])?;
                }
            }
        }
    }
    w.into_inner()
        .map_err(|e| anyhow!("finishing the CSV: {e}"))
}

/// Draws the plot to a PNG file's bytes.
pub fn render_png(plot: &Plot) -> Result<Vec<u8>> {
    register_font();
    let (w, h) = plot.size;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw_plot(&root, plot)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut wr = enc.write_header()?;
        wr.write_image_data(&buf)?;
    }
    Ok(out)
}

/// Draws the plot to an SVG document.
pub fn render_svg(plot: &Plot) -> Result<String> {
    register_font();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, plot.size).into_drawing_area();
        draw_plot(&root, plot)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    Ok(s)
}

/// Font sizes [px].
const TITLE_PX: f64 = 30.0;
const PANEL_TITLE_PX: f64 = 26.0;
const LABEL_PX: f64 = 24.0;
const TICK_PX: f64 = 20.0;
const LEGEND_PX: f64 = 20.0;

fn draw_plot<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plot: &Plot) -> Result<()> {
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let area = if plot.title.is_empty() {
        root.clone()
    } else {
        root.titled(&plot.title, (FAMILY, TITLE_PX))
            .map_err(|e| anyhow!("{e}"))?
    };
    let parts = area.split_evenly((plot.panels.len().max(1), 1));
    for (p, a) in plot.panels.iter().zip(parts.iter()) {
        draw_panel(a, p)?;
    }
    Ok(())
}

/// A tick label: integers without decimals, small or large magnitudes in exponent form,
/// otherwise at most four decimals with trailing zeros dropped.
fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e6).contains(&a) {
        return format!("{v:.0e}");
    }
    if (v - v.round()).abs() < 1e-9 * a.max(1.0) {
        return format!("{}", v.round());
    }
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The legend of a [`Layer::Cells`] panel, drawn beside the chart (it would hide the map).
fn draw_class_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    classes: &[(String, RGBColor)],
) -> Result<()> {
    let font = (FAMILY, LEGEND_PX).into_font();
    let (_, h) = area.dim_in_pixel();
    let top = (h as i32 / 2) - 20 * classes.len() as i32;
    for (k, (label, c)) in classes.iter().enumerate() {
        let y = top + 40 * k as i32;
        area.draw(&Rectangle::new([(10, y), (40, y + 24)], c.filled()))
            .map_err(|e| anyhow!("{e}"))?;
        area.draw(&Rectangle::new(
            [(10, y), (40, y + 24)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| anyhow!("{e}"))?;
        area.draw(&Text::new(label.clone(), (48, y + 2), font.clone()))
            .map_err(|e| anyhow!("{e}"))?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()> {
    let classes = p.layers.iter().find_map(|l| match l {
        Layer::Cells { classes, .. } => Some(classes.clone()),
        _ => None,
    });
    let area = match &classes {
        Some(cl) => {
            let (w, _) = area.dim_in_pixel();
            let (left, right) = area.split_horizontally(w.saturating_sub(300));
            draw_class_legend(&right, cl)?;
            left
        }
        None => area.clone(),
    };
    let ((x0, x1), (y0, y1)) = p.ranges();
    let mut b = ChartBuilder::on(&area);
    b.margin(14)
        .margin_right(30)
        .x_label_area_size(62)
        .y_label_area_size(100);
    if !p.title.is_empty() {
        b.caption(&p.title, (FAMILY, PANEL_TITLE_PX));
    }
    if p.log_y {
        let mut chart = b
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(|e| anyhow!("{e}"))?;
        fill(&mut chart, p)
    } else {
        let mut chart = b
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| anyhow!("{e}"))?;
        fill(&mut chart, p)
    }
}

/// A chart of a panel: `f64` on x, `Y` (linear or logarithmic) on y.
type Chart<'a, DB, Y> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>;

/// Draws the mesh, every layer of `p` and, if any layer has a label, the legend.
fn fill<'a, DB, Y>(chart: &mut Chart<'a, DB, Y>, p: &Panel) -> Result<()>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .axis_desc_style((FAMILY, LABEL_PX))
        .label_style((FAMILY, TICK_PX))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    let mut any_label = false;
    for l in &p.layers {
        any_label |= match l {
            Layer::Line {
                label,
                points,
                color,
                dash,
            } => draw_line(chart, p.log_y, label, points, *color, *dash)?,
            Layer::Band {
                label,
                points,
                color,
            } => draw_band(chart, label, points, *color)?,
            Layer::Bars { label, bins, color } => draw_bars(chart, p, label, bins, *color)?,
            Layer::Cells { cells, classes } => {
                draw_cells(chart, cells, classes)?;
                false
            }
        };
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(if p.legend_upper {
                SeriesLabelPosition::UpperRight
            } else {
                SeriesLabelPosition::LowerRight
            })
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, LEGEND_PX))
            .margin(12)
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    Ok(())
}

/// A polyline (its finite points, and on a logarithmic axis its positive ones), with markers
/// when it has only a few points; returns whether it has a legend entry.
fn draw_line<'a, DB, Y>(
    chart: &mut Chart<'a, DB, Y>,
    log_y: bool,
    label: &str,
    points: &[(f64, f64)],
    color: RGBColor,
    dash: Dash,
) -> Result<bool>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|&(x, y)| x.is_finite() && y.is_finite() && (!log_y || y > 0.0))
        .collect();
    // plotters joins thick polylines with mitres, which spike at the sharp corners of a dense,
    // noisy series: such series are drawn one pixel wide.
    let style = color.stroke_width(if pts.len() > 400 { 1 } else { 3 });
    let few = (pts.len() < 20 && dash == Dash::Solid).then(|| pts.clone());
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    let anno = match dash {
        Dash::Solid => chart.draw_series(LineSeries::new(pts, style)).map_err(e)?,
        Dash::Dashed => chart
            .draw_series(DashedLineSeries::new(pts, 14, 8, style))
            .map_err(e)?,
        Dash::Dotted => chart
            .draw_series(DashedLineSeries::new(pts, 4, 6, style))
            .map_err(e)?,
    };
    if !label.is_empty() {
        anno.label(label).legend(move |(x, y)| {
            let (size, gap) = match dash {
                Dash::Solid => (28, 0),
                Dash::Dashed => (9, 5),
                Dash::Dotted => (3, 4),
            };
            DashedPathElement::new(vec![(x, y), (x + 28, y)], size, gap, color.stroke_width(3))
        });
    }
    // A series of a few points (a flight that ends at once) gets markers, so that even a
    // single sample is visible.
    if let Some(few) = few {
        chart
            .draw_series(few.into_iter().map(|q| Circle::new(q, 7, color.filled())))
            .map_err(e)?;
    }
    Ok(!label.is_empty())
}

/// A translucent band between two curves; returns whether it has a legend entry.
fn draw_band<'a, DB, Y>(
    chart: &mut Chart<'a, DB, Y>,
    label: &str,
    points: &[(f64, f64, f64)],
    color: RGBColor,
) -> Result<bool>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut poly: Vec<(f64, f64)> = points.iter().map(|&(x, a, _)| (x, a)).collect();
    poly.extend(points.iter().rev().map(|&(x, _, b)| (x, b)));
    let anno = chart
        .draw_series(std::iter::once(Polygon::new(poly, color.mix(0.3).filled())))
        .map_err(|e| anyhow!("{e}"))?;
    if !label.is_empty() {
        anno.label(label).legend(move |(x, y)| {
            Rectangle::new([(x, y - 7), (x + 28, y + 7)], color.mix(0.3).filled())
        });
    }
    Ok(!label.is_empty())
}

/// Histogram bars, filled and outlined (from the axis's lower end on a logarithmic axis);
/// returns whether they have a legend entry.
fn draw_bars<'a, DB, Y>(
    chart: &mut Chart<'a, DB, Y>,
    p: &Panel,
    label: &str,
    bins: &[(f64, f64, f64)],
    color: RGBColor,
) -> Result<bool>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    let (_, (ylo, _)) = p.ranges();
    let base = if p.log_y { ylo } else { 0.0 };
    let anno = chart
        .draw_series(
            bins.iter()
                .filter(|b| b.2 > 0.0)
                .map(|&(a, b, n)| Rectangle::new([(a, base), (b, n)], color.mix(0.75).filled())),
        )
        .map_err(e)?;
    if !label.is_empty() {
        anno.label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 7), (x + 28, y + 7)], color.filled()));
    }
    chart
        .draw_series(
            bins.iter()
                .filter(|b| b.2 > 0.0)
                .map(|&(a, b, n)| Rectangle::new([(a, base), (b, n)], BLACK.stroke_width(1))),
        )
        .map_err(e)?;
    Ok(!label.is_empty())
}

/// Coloured rectangles, one series per class (no legend entries).
fn draw_cells<'a, DB, Y>(
    chart: &mut Chart<'a, DB, Y>,
    cells: &[(f64, f64, f64, f64, usize)],
    classes: &[(String, RGBColor)],
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    for (k, (_, color)) in classes.iter().enumerate() {
        chart
            .draw_series(
                cells
                    .iter()
                    .filter(|r| r.4 == k)
                    .map(|&(a, b, cx, d, _)| Rectangle::new([(a, b), (cx, d)], color.filled())),
            )
            .map_err(|e| anyhow!("{e}"))?;
    }
    Ok(())
}

/// Colours of the figures (a colour-blind-safe set).
pub mod colors {
    use plotters::style::RGBColor;
    /// Blue.
    pub const BLUE: RGBColor = RGBColor(0, 114, 178);
    /// Orange.
    pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
    /// Green.
    pub const GREEN: RGBColor = RGBColor(0, 158, 115);
    /// Vermillion.
    pub const RED: RGBColor = RGBColor(213, 94, 0);
    /// Purple.
    pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
    /// Sky blue.
    pub const SKY: RGBColor = RGBColor(86, 180, 233);
    /// Dark grey (constraints).
    pub const GREY: RGBColor = RGBColor(90, 90, 90);
    /// Black.
    pub const BLACK: RGBColor = RGBColor(0, 0, 0);
    /// Brown.
    pub const BROWN: RGBColor = RGBColor(140, 80, 30);
    /// A cycle of series colours.
    pub const CYCLE: [RGBColor; 8] = [BLUE, RED, GREEN, ORANGE, PURPLE, SKY, BLACK, BROWN];
}
