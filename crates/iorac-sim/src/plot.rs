//! docs/experiments.md#arm4d (figure panels): multi-panel line plots written as PNG or SVG with an
//! embedded font, so that a figure renders identically on every machine.
//!
//! A [`Figure`] is a grid of `rows × cols` [`Panel`]s filled row by row; each panel has a
//! title, axis labels, optional fixed x and y ranges and named line [`Series`] drawn in a
//! fixed palette ([`PALETTE`], the colour follows the series' position in its panel) with a
//! legend placed in the emptiest corner.
//!
//! * **Font**: DejaVu Sans (`assets/DejaVuSans.ttf`, license in `assets/LICENSE-DejaVu`)
//!   is compiled in and registered with plotters as `sans-serif`; no system font library
//!   is used.
//! * **Ranges**: a fixed range is used as given; otherwise the range covers the finite data
//!   (for y: the data inside the x range) plus 5 % on each side.
//! * **Clipping**: lines are clipped to the plotting box in data coordinates, so values
//!   outside a fixed range leave the box instead of being drawn along its border.
//! * **Decimation**: a series with more than [`MAX_POINTS_PER_SERIES`] points inside the
//!   x range is reduced, before drawing, to the minimum and the maximum of each of
//!   `MAX_POINTS_PER_SERIES / 2` equal index buckets (kept in index order, with the first
//!   and last points), so spikes and chattering envelopes stay visible.
//! * Non-finite points break a line.
//! * **Long series**: a series of more than [`MAX_STORED_POINTS`] points is reduced when it
//!   is created to the first and last points and, in each of [`STORED_BUCKETS`] equal index
//!   buckets, its minimum, its maximum and its first non-finite point (in index order): a
//!   figure of an hour-long run does not hold its samples, and the drawn envelope is the
//!   same unless the x range is narrower than a few buckets.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle, RGBColor};

use crate::error::{SimError, SimResult};

/// The embedded font (DejaVu Sans, Bitstream Vera license).
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Font family name under which the embedded font is registered.
const FONT_FAMILY: &str = "sans-serif";

/// Most points of one series drawn per panel (see the module doc).
pub const MAX_POINTS_PER_SERIES: usize = 4000;

/// Longest series stored as given (see the module doc).
pub const MAX_STORED_POINTS: usize = 1 << 19;

/// Buckets of a reduced long series (see the module doc).
pub const STORED_BUCKETS: usize = 1 << 15;

/// Indices kept of a long series (module doc), increasing.
fn stored_indices(y: &[f64]) -> Vec<usize> {
    let n = y.len();
    let mut keep = Vec::with_capacity(3 * STORED_BUCKETS + 2);
    keep.push(0);
    for b in 0..STORED_BUCKETS {
        let (lo, hi) = (b * n / STORED_BUCKETS, (b + 1) * n / STORED_BUCKETS);
        let (mut min_k, mut max_k, mut gap) = (None::<usize>, None::<usize>, None::<usize>);
        for (k, &v) in y.iter().enumerate().take(hi).skip(lo) {
            if !v.is_finite() {
                gap.get_or_insert(k);
            } else {
                if min_k.is_none_or(|m| v < y[m]) {
                    min_k = Some(k);
                }
                if max_k.is_none_or(|m| v > y[m]) {
                    max_k = Some(k);
                }
            }
        }
        let mut bucket: Vec<usize> = [min_k, max_k, gap].into_iter().flatten().collect();
        bucket.sort_unstable();
        keep.extend(bucket);
    }
    keep.push(n - 1);
    keep.dedup();
    keep
}

/// Largest accepted image side (pixels).
pub const MAX_IMAGE_SIDE: u32 = 20_000;

/// Line colours (RGB), used in order for the series of a panel (the ten-colour
/// "tab10" categorical palette).
pub const PALETTE: [(u8, u8, u8); 10] = [
    (0x1f, 0x77, 0xb4),
    (0xff, 0x7f, 0x0e),
    (0x2c, 0xa0, 0x2c),
    (0xd6, 0x27, 0x28),
    (0x94, 0x67, 0xbd),
    (0x8c, 0x56, 0x4b),
    (0xe3, 0x77, 0xc2),
    (0x7f, 0x7f, 0x7f),
    (0xbc, 0xbd, 0x22),
    (0x17, 0xbe, 0xcf),
];

/// Register the embedded font once per process.
fn ensure_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "the embedded font could not be parsed".to_string())
        })
        .clone()
}

/// How a series' line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineStyle {
    /// Continuous line.
    #[default]
    Solid,
    /// Dashed line (e.g. a reference drawn over the response).
    Dashed,
}

/// A named line: points `(x[k], y[k])` joined in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    name: String,
    x: Vec<f64>,
    y: Vec<f64>,
    style: LineStyle,
}

impl Series {
    /// Series from equally long `x` and `y`.
    ///
    /// Errors: `x` and `y` of different lengths.
    pub fn new(name: impl Into<String>, x: &[f64], y: &[f64], style: LineStyle) -> SimResult<Self> {
        if x.len() != y.len() {
            return Err(SimError::DimensionMismatch {
                context: "plot::Series::new",
                what: "y values (must match the x values)",
                expected: x.len(),
                actual: y.len(),
            });
        }
        let (x, y) = if x.len() > MAX_STORED_POINTS {
            let keep = stored_indices(y);
            (
                keep.iter().map(|&k| x[k]).collect(),
                keep.iter().map(|&k| y[k]).collect(),
            )
        } else {
            (x.to_vec(), y.to_vec())
        };
        Ok(Self {
            name: name.into(),
            x,
            y,
            style,
        })
    }

    /// Legend name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// x values.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// y values.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// Line style.
    pub fn style(&self) -> LineStyle {
        self.style
    }
}

/// One plot of a [`Figure`]: title, axis labels, optional fixed ranges and line series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    title: String,
    x_label: String,
    y_label: String,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    series: Vec<Series>,
}

impl Panel {
    /// Empty panel with a title.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            ..Self::default()
        }
    }

    /// Set the x-axis label.
    pub fn with_x_label(mut self, label: impl Into<String>) -> Self {
        self.x_label = label.into();
        self
    }

    /// Set the y-axis label.
    pub fn with_y_label(mut self, label: impl Into<String>) -> Self {
        self.y_label = label.into();
        self
    }

    /// Fix the x range to `[low, high]` (checked when the figure is drawn: finite,
    /// low < high).
    pub fn with_x_range(mut self, low: f64, high: f64) -> Self {
        self.x_range = Some((low, high));
        self
    }

    /// Fix the y range to `[low, high]` (checked when the figure is drawn: finite,
    /// low < high).
    pub fn with_y_range(mut self, low: f64, high: f64) -> Self {
        self.y_range = Some((low, high));
        self
    }

    /// Add a solid line (builder form). Errors: `x` and `y` of different lengths.
    pub fn with_line(mut self, name: impl Into<String>, x: &[f64], y: &[f64]) -> SimResult<Self> {
        self.add_series(Series::new(name, x, y, LineStyle::Solid)?);
        Ok(self)
    }

    /// Add a dashed line (builder form). Errors: `x` and `y` of different lengths.
    pub fn with_dashed_line(
        mut self,
        name: impl Into<String>,
        x: &[f64],
        y: &[f64],
    ) -> SimResult<Self> {
        self.add_series(Series::new(name, x, y, LineStyle::Dashed)?);
        Ok(self)
    }

    /// Add a solid line. Errors: `x` and `y` of different lengths.
    pub fn add_line(&mut self, name: impl Into<String>, x: &[f64], y: &[f64]) -> SimResult<()> {
        self.add_series(Series::new(name, x, y, LineStyle::Solid)?);
        Ok(())
    }

    /// Add a prepared series.
    pub fn add_series(&mut self, series: Series) {
        self.series.push(series);
    }

    /// Title.
    pub fn title(&self) -> &str {
        &self.title
    }

    /// The series in drawing (and colour) order.
    pub fn series(&self) -> &[Series] {
        &self.series
    }

    /// Fixed x range, if any.
    pub fn x_range(&self) -> Option<(f64, f64)> {
        self.x_range
    }

    /// Fixed y range, if any.
    pub fn y_range(&self) -> Option<(f64, f64)> {
        self.y_range
    }
}

/// A grid of panels saved as one image.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    title: Option<String>,
    rows: usize,
    cols: usize,
    panels: Vec<Panel>,
}

/// Panel content prepared for drawing: ranges and clipped, decimated pieces.
struct PreparedPanel<'a> {
    panel: &'a Panel,
    x_range: (f64, f64),
    y_range: (f64, f64),
    /// Per series: polylines inside the box.
    pieces: Vec<Vec<Vec<(f64, f64)>>>,
    legend_position: SeriesLabelPosition,
}

impl Figure {
    /// Empty figure with a `rows × cols` grid. Errors: a zero dimension.
    pub fn new(rows: usize, cols: usize) -> SimResult<Self> {
        if rows == 0 || cols == 0 {
            return Err(SimError::FigureLayout {
                problem: format!("grid {rows} x {cols}: rows and columns must be at least 1"),
            });
        }
        Ok(Self {
            title: None,
            rows,
            cols,
            panels: Vec::new(),
        })
    }

    /// Set a title drawn above the grid.
    pub fn with_title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }

    /// Add the next panel (row by row). Errors: the grid is full.
    pub fn add_panel(&mut self, panel: Panel) -> SimResult<()> {
        if self.panels.len() >= self.rows * self.cols {
            return Err(SimError::FigureLayout {
                problem: format!(
                    "panel `{}` does not fit: the {} x {} grid already holds {} panels",
                    panel.title,
                    self.rows,
                    self.cols,
                    self.panels.len()
                ),
            });
        }
        self.panels.push(panel);
        Ok(())
    }

    /// The panels in grid order.
    pub fn panels(&self) -> &[Panel] {
        &self.panels
    }

    /// Grid size `(rows, cols)`.
    pub fn grid(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    fn check_size(width: u32, height: u32) -> SimResult<()> {
        if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
            return Err(SimError::FigureLayout {
                problem: format!(
                    "image size {width} x {height} px: each side must be in 1..={MAX_IMAGE_SIDE}"
                ),
            });
        }
        Ok(())
    }

    fn prepare(&self) -> SimResult<Vec<PreparedPanel<'_>>> {
        self.panels.iter().map(prepare_panel).collect()
    }

    /// Save as PNG at `path` (`width × height` pixels). The path must end in `.png`.
    ///
    /// Errors: bad size or range ([`SimError::FigureLayout`]), the file cannot be created
    /// ([`SimError::Io`]), or drawing/encoding fails ([`SimError::Plot`]).
    pub fn save_png(&self, path: impl AsRef<Path>, width: u32, height: u32) -> SimResult<()> {
        let path = path.as_ref();
        Self::check_size(width, height)?;
        let is_png = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if !is_png {
            return Err(SimError::FigureLayout {
                problem: format!("PNG output path `{}` must end in .png", path.display()),
            });
        }
        let prepared = self.prepare()?;
        let plot_error = |message: String| SimError::Plot {
            path: path.to_path_buf(),
            message,
        };
        ensure_font().map_err(plot_error)?;
        // Create the file first so that I/O problems are reported as typed I/O errors.
        std::fs::File::create(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
        self.draw(&root, &prepared, width, height, true)
            .map_err(plot_error)?;
        root.present().map_err(|e| plot_error(e.to_string()))
    }

    /// The figure as SVG text (`width × height` user units).
    ///
    /// Errors: bad size or range, or a drawing failure.
    pub fn render_svg(&self, width: u32, height: u32) -> SimResult<String> {
        Self::check_size(width, height)?;
        let prepared = self.prepare()?;
        let plot_error = |message: String| SimError::Plot {
            path: "<svg>".into(),
            message,
        };
        ensure_font().map_err(plot_error)?;
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, (width, height)).into_drawing_area();
            self.draw(&root, &prepared, width, height, false)
                .map_err(plot_error)?;
            root.present().map_err(|e| plot_error(e.to_string()))?;
        }
        Ok(text)
    }

    /// Save as SVG at `path` (`width × height` user units).
    ///
    /// Errors: as [`render_svg`](Self::render_svg), plus [`SimError::Io`] when the file
    /// cannot be written.
    pub fn save_svg(&self, path: impl AsRef<Path>, width: u32, height: u32) -> SimResult<()> {
        let path = path.as_ref();
        let text = self.render_svg(width, height).map_err(|e| match e {
            SimError::Plot { message, .. } => SimError::Plot {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        })?;
        std::fs::write(path, text).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        prepared: &[PreparedPanel<'_>],
        width: u32,
        height: u32,
        segmented: bool,
    ) -> Result<(), String> {
        let text = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(text)?;
        let panel_w = f64::from(width) / self.cols as f64;
        let panel_h = f64::from(height) / self.rows as f64;
        let scale = (panel_w / 520.0).min(panel_h / 380.0).clamp(0.7, 1.6);
        let px = |size: f64| (size * scale).round().max(1.0);
        let grid_area = match &self.title {
            Some(title) => {
                let title_height = (px(22.0) * 2.0) as u32;
                let (top, rest) = root.split_vertically(title_height);
                let style = TextStyle::from((FONT_FAMILY, px(22.0)).into_font())
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Center, VPos::Center));
                top.draw_text(
                    title,
                    &style,
                    ((width / 2) as i32, (title_height / 2) as i32),
                )
                .map_err(text)?;
                rest
            }
            None => root.clone(),
        };
        let areas = grid_area.split_evenly((self.rows, self.cols));
        for (area, panel) in areas.iter().zip(prepared) {
            draw_panel(area, panel, &px, segmented).map_err(text)?;
        }
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    prepared: &PreparedPanel<'_>,
    px: &dyn Fn(f64) -> f64,
    segmented: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let panel = prepared.panel;
    let (x0, x1) = prepared.x_range;
    let (y0, y1) = prepared.y_range;
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT_FAMILY, px(17.0)))
        .margin(px(10.0) as i32)
        .x_label_area_size(px(if panel.x_label.is_empty() { 26.0 } else { 44.0 }) as i32)
        .y_label_area_size(px(if panel.y_label.is_empty() { 52.0 } else { 70.0 }) as i32)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_labels(7)
        .y_labels(7)
        .x_label_formatter(&|v| format_tick(*v, x1 - x0))
        .y_label_formatter(&|v| format_tick(*v, y1 - y0))
        .label_style((FONT_FAMILY, px(13.0)))
        .axis_desc_style((FONT_FAMILY, px(15.0)))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(246, 246, 246))
        .axis_style(RGBColor(60, 60, 60))
        .draw()?;

    let stroke = px(1.6) as u32;
    for (index, (series, pieces)) in panel.series.iter().zip(&prepared.pieces).enumerate() {
        let (r, g, b) = PALETTE[index % PALETTE.len()];
        let color = RGBColor(r, g, b);
        let style = color.stroke_width(stroke);
        let dash = px(7.0) as u32;
        // An empty series carries the legend entry, so that a series with no visible
        // piece still appears in the legend.
        let legend_style = series.style;
        chart
            .draw_series(LineSeries::new(std::iter::empty::<(f64, f64)>(), style))?
            .label(series.name.as_str())
            .legend(move |(x, y)| {
                let points = vec![(x, y), (x + 22, y)];
                match legend_style {
                    LineStyle::Solid => PathElement::new(points, style).into_dyn(),
                    LineStyle::Dashed => DashedPathElement::new(points, 5, 3, style).into_dyn(),
                }
            });
        for piece in pieces {
            match series.style {
                LineStyle::Solid if segmented => {
                    // Bitmap: thick polylines are filled as one polygon, which breaks on
                    // dense zig-zags; draw each segment (between distinct pixels) alone.
                    let mut segments = Vec::with_capacity(piece.len());
                    let mut anchor = piece[0];
                    let mut anchor_pixel = chart.backend_coord(&anchor);
                    for &point in &piece[1..] {
                        let pixel = chart.backend_coord(&point);
                        if pixel != anchor_pixel {
                            segments.push(PathElement::new(vec![anchor, point], style));
                            anchor = point;
                            anchor_pixel = pixel;
                        }
                    }
                    chart.draw_series(segments)?;
                }
                LineStyle::Solid => {
                    chart.draw_series(LineSeries::new(piece.iter().copied(), style))?;
                }
                LineStyle::Dashed => {
                    chart.draw_series(DashedLineSeries::new(
                        piece.iter().copied(),
                        dash,
                        dash * 2 / 3,
                        style,
                    ))?;
                }
            }
        }
    }
    if !panel.series.is_empty() {
        chart
            .configure_series_labels()
            .position(prepared.legend_position.clone())
            .margin(px(8.0) as i32)
            .label_font((FONT_FAMILY, px(13.0)))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()?;
    }
    Ok(())
}

/// Tick label with as many decimals as the axis span needs (no float noise such as
/// `0.30000000000000004`).
fn format_tick(value: f64, span: f64) -> String {
    if !value.is_finite() {
        return value.to_string();
    }
    let magnitude = value.abs().max(span.abs());
    if magnitude != 0.0 && !(1e-3..1e5).contains(&magnitude) {
        return format!("{value:.1e}");
    }
    let step = span.abs() / 7.0;
    let decimals = if step > 0.0 {
        (-step.log10().floor()).clamp(0.0, 8.0) as usize + 1
    } else {
        2
    };
    let text = format!("{value:.decimals$}");
    // Trim trailing zeros of the fraction (keep at least the integer part).
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    };
    if text == "-0" {
        "0".to_string()
    } else {
        text
    }
}

fn check_range(panel: &Panel, axis: &str, range: (f64, f64)) -> SimResult<()> {
    let (low, high) = range;
    if low.is_finite() && high.is_finite() && low < high {
        Ok(())
    } else {
        Err(SimError::FigureLayout {
            problem: format!(
                "panel `{}`: {axis} range [{low}, {high}] must be finite with low < high",
                panel.title
            ),
        })
    }
}

/// Pad an automatic data range by 5 % (or to a unit-size range when degenerate).
fn padded(low: f64, high: f64) -> (f64, f64) {
    if !(low.is_finite() && high.is_finite()) {
        return (0.0, 1.0);
    }
    if high > low {
        let pad = 0.05 * (high - low);
        (low - pad, high + pad)
    } else {
        let pad = if low == 0.0 { 1.0 } else { 0.1 * low.abs() };
        (low - pad, high + pad)
    }
}

fn prepare_panel(panel: &Panel) -> SimResult<PreparedPanel<'_>> {
    if let Some(range) = panel.x_range {
        check_range(panel, "x", range)?;
    }
    if let Some(range) = panel.y_range {
        check_range(panel, "y", range)?;
    }
    let x_range = match panel.x_range {
        Some(range) => range,
        None => {
            let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
            for series in &panel.series {
                for (&x, &y) in series.x.iter().zip(&series.y) {
                    if x.is_finite() && y.is_finite() {
                        low = low.min(x);
                        high = high.max(x);
                    }
                }
            }
            padded(low, high)
        }
    };
    // Visible, decimated runs per series (in x range, finite).
    let runs: Vec<Vec<Vec<(f64, f64)>>> = panel
        .series
        .iter()
        .map(|s| visible_runs(s, x_range))
        .collect();
    let y_range = match panel.y_range {
        Some(range) => range,
        None => {
            let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
            for &(x, y) in runs.iter().flatten().flatten() {
                if x >= x_range.0 && x <= x_range.1 {
                    low = low.min(y);
                    high = high.max(y);
                }
            }
            padded(low, high)
        }
    };
    let pieces: Vec<Vec<Vec<(f64, f64)>>> = runs
        .iter()
        .map(|series_runs| {
            series_runs
                .iter()
                .flat_map(|run| clip_polyline(run, x_range, y_range))
                .collect()
        })
        .collect();
    let legend_position = emptiest_corner(&pieces, x_range, y_range, panel.series.len());
    Ok(PreparedPanel {
        panel,
        x_range,
        y_range,
        pieces,
        legend_position,
    })
}

/// Split a series at non-finite points, restrict to the x range when x is sorted, and
/// decimate each run with a share of [`MAX_POINTS_PER_SERIES`] proportional to its length.
fn visible_runs(series: &Series, x_range: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let n = series.x.len();
    let sorted = series.x.windows(2).all(|w| w[0] <= w[1]);
    let (first, stop) = if sorted && n > 0 {
        // One neighbour outside on each side, so lines reach the box edges.
        let first = series
            .x
            .partition_point(|&x| x < x_range.0)
            .saturating_sub(1);
        let stop = (series.x.partition_point(|&x| x <= x_range.1) + 1).min(n);
        (first, stop.max(first))
    } else {
        (0, n)
    };
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    for k in first..stop {
        let (x, y) = (series.x[k], series.y[k]);
        if x.is_finite() && y.is_finite() {
            current.push((x, y));
        } else if !current.is_empty() {
            runs.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    let total: usize = runs.iter().map(Vec::len).sum();
    runs.into_iter()
        .map(|run| {
            let budget = (MAX_POINTS_PER_SERIES * run.len())
                .div_ceil(total.max(1))
                .max(4);
            decimate_min_max(&run, budget)
        })
        .collect()
}

/// Keep the minimum and maximum (by y) of each of `max_points / 2` equal index buckets,
/// in index order, plus the first and last points.
fn decimate_min_max(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    let n = points.len();
    if n <= max_points {
        return points.to_vec();
    }
    let buckets = (max_points / 2).max(1);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    out.push(points[0]);
    let mut last_index = 0;
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, (b + 1) * n / buckets);
        if lo >= hi {
            continue;
        }
        let mut min_k = lo;
        let mut max_k = lo;
        for k in lo..hi {
            if points[k].1 < points[min_k].1 {
                min_k = k;
            }
            if points[k].1 > points[max_k].1 {
                max_k = k;
            }
        }
        let (a, b) = (min_k.min(max_k), min_k.max(max_k));
        for k in [a, b] {
            if k > last_index {
                out.push(points[k]);
                last_index = k;
            }
        }
    }
    if last_index != n - 1 {
        out.push(points[n - 1]);
    }
    out
}

/// Clip segment `p → q` to the box (Liang-Barsky); `None` if it misses the box.
fn clip_segment(
    p: (f64, f64),
    q: (f64, f64),
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let mut t_enter: f64 = 0.0;
    let mut t_exit: f64 = 1.0;
    let checks = [
        (-dx, p.0 - x_range.0),
        (dx, x_range.1 - p.0),
        (-dy, p.1 - y_range.0),
        (dy, y_range.1 - p.1),
    ];
    for (denominator, distance) in checks {
        if denominator == 0.0 {
            if distance < 0.0 {
                return None;
            }
        } else {
            let t = distance / denominator;
            if denominator < 0.0 {
                t_enter = t_enter.max(t);
            } else {
                t_exit = t_exit.min(t);
            }
        }
    }
    if t_enter > t_exit {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            p
        } else if t == 1.0 {
            q
        } else {
            (p.0 + t * dx, p.1 + t * dy)
        }
    };
    Some((at(t_enter), at(t_exit)))
}

/// Pieces of a polyline inside the box.
fn clip_polyline(
    points: &[(f64, f64)],
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: (f64, f64)| {
        p.0 >= x_range.0 && p.0 <= x_range.1 && p.1 >= y_range.0 && p.1 <= y_range.1
    };
    if points.len() == 1 {
        return if inside(points[0]) {
            vec![points.to_vec()]
        } else {
            Vec::new()
        };
    }
    let mut pieces = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    for pair in points.windows(2) {
        match clip_segment(pair[0], pair[1], x_range, y_range) {
            Some((a, b)) => {
                if current.last() != Some(&a) {
                    if !current.is_empty() {
                        pieces.push(std::mem::take(&mut current));
                    }
                    current.push(a);
                }
                current.push(b);
            }
            None => {
                if !current.is_empty() {
                    pieces.push(std::mem::take(&mut current));
                }
            }
        }
    }
    if !current.is_empty() {
        pieces.push(current);
    }
    pieces
}

/// The corner whose legend-sized box holds the fewest drawn points.
fn emptiest_corner(
    pieces: &[Vec<Vec<(f64, f64)>>],
    x_range: (f64, f64),
    y_range: (f64, f64),
    entries: usize,
) -> SeriesLabelPosition {
    let width = 0.4 * (x_range.1 - x_range.0);
    let height = ((0.09 * entries as f64) + 0.04).min(0.6) * (y_range.1 - y_range.0);
    let corners = [
        (
            SeriesLabelPosition::UpperRight,
            x_range.1 - width,
            y_range.1 - height,
        ),
        (
            SeriesLabelPosition::UpperLeft,
            x_range.0,
            y_range.1 - height,
        ),
        (
            SeriesLabelPosition::LowerRight,
            x_range.1 - width,
            y_range.0,
        ),
        (SeriesLabelPosition::LowerLeft, x_range.0, y_range.0),
    ];
    let mut best = (SeriesLabelPosition::UpperRight, usize::MAX);
    for (position, left, bottom) in corners {
        let count = pieces
            .iter()
            .flatten()
            .flatten()
            .filter(|(x, y)| {
                *x >= left && *x <= left + width && *y >= bottom && *y <= bottom + height
            })
            .count();
        if count < best.1 {
            best = (position, count);
        }
    }
    best.0
}

/// A figure to save as `<stem>.png` and `<stem>.svg`.
#[derive(Clone, Debug)]
pub struct FigureOut {
    /// File stem.
    pub stem: String,
    /// The figure.
    pub figure: Figure,
    /// Size (px).
    pub size: (u32, u32),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_series_keep_extremes_and_gaps_in_order() {
        let n = 3 * MAX_STORED_POINTS;
        let x: Vec<f64> = (0..n).map(|k| k as f64 * 0.002).collect();
        let mut y: Vec<f64> = (0..n).map(|k| (k as f64 * 1e-3).sin()).collect();
        y[1_000_001] = 40.0;
        y[777_777] = f64::NAN;
        let s = Series::new("long", &x, &y, LineStyle::Solid).expect("series");
        assert!(s.x().len() <= 3 * STORED_BUCKETS + 2, "{}", s.x().len());
        assert!(s.y().contains(&40.0));
        assert!(s.y().iter().any(|v| v.is_nan()));
        assert_eq!((s.x()[0], *s.x().last().expect("last")), (x[0], x[n - 1]));
        assert!(s.x().windows(2).all(|w| w[0] < w[1]));
        let short = Series::new("short", &x[..10], &y[..10], LineStyle::Solid).expect("series");
        assert_eq!(short.y(), &y[..10]);
    }

    #[test]
    fn decimation_keeps_spikes_and_bounds_the_count() {
        let n = 100_000;
        let mut points: Vec<(f64, f64)> = (0..n)
            .map(|k| (k as f64, (k as f64 * 0.01).sin()))
            .collect();
        points[54_321].1 = 25.0;
        points[77_777].1 = -30.0;
        let reduced = decimate_min_max(&points, MAX_POINTS_PER_SERIES);
        assert!(reduced.len() <= MAX_POINTS_PER_SERIES + 2);
        assert!(reduced.contains(&points[54_321]));
        assert!(reduced.contains(&points[77_777]));
        assert_eq!(reduced[0], points[0]);
        assert_eq!(*reduced.last().expect("last"), points[n - 1]);
        assert!(reduced.windows(2).all(|w| w[0].0 < w[1].0));
        let short = decimate_min_max(&points[..10], MAX_POINTS_PER_SERIES);
        assert_eq!(short, points[..10].to_vec());
    }

    #[test]
    fn clipping_cuts_segments_at_the_box() {
        let x_range = (0.0, 10.0);
        let y_range = (-1.0, 1.0);
        // Up from inside through the top, back in, then wholly outside.
        let line = [
            (0.0, 0.0),
            (2.0, 2.0),
            (4.0, 0.0),
            (5.0, 0.0),
            (6.0, 5.0),
            (7.0, 6.0),
        ];
        let pieces = clip_polyline(&line, x_range, y_range);
        assert_eq!(pieces.len(), 2);
        assert_eq!(pieces[0], vec![(0.0, 0.0), (1.0, 1.0)]);
        assert_eq!(pieces[1][0], (3.0, 1.0));
        assert_eq!(pieces[1][1], (4.0, 0.0));
        assert_eq!(pieces[1][2], (5.0, 0.0));
        assert!((pieces[1][3].0 - 5.2).abs() < 1e-12 && pieces[1][3].1 == 1.0);
        assert!(clip_segment((11.0, 0.0), (12.0, 0.0), x_range, y_range).is_none());
    }

    #[test]
    fn non_finite_points_break_lines_and_x_range_restricts() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let mut y = vec![0.0; 10];
        y[4] = f64::NAN;
        let series = Series::new("s", &x, &y, LineStyle::Solid).expect("series");
        let runs = visible_runs(&series, (0.0, 9.0));
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[0].len(), 4);
        assert_eq!(runs[1].len(), 5);
        let restricted = visible_runs(&series, (6.0, 7.0));
        // Samples 6 and 7 plus one neighbour each side.
        assert_eq!(
            restricted,
            vec![vec![(5.0, 0.0), (6.0, 0.0), (7.0, 0.0), (8.0, 0.0)]]
        );
    }

    #[test]
    fn tick_labels_have_no_float_noise() {
        assert_eq!(format_tick(0.30000000000000004, 1.0), "0.3");
        assert_eq!(format_tick(-0.125, 0.25), "-0.125");
        assert_eq!(format_tick(60.0, 60.0), "60");
        assert_eq!(format_tick(-0.0, 1.0), "0");
        assert_eq!(format_tick(2.5e-5, 1e-4), "2.5e-5");
    }

    #[test]
    fn automatic_ranges_pad_the_data() {
        let mut panel = Panel::new("p");
        panel
            .add_line("a", &[0.0, 10.0], &[-1.0, 3.0])
            .expect("line");
        let prepared = prepare_panel(&panel).expect("prepare");
        assert_eq!(prepared.x_range, (-0.5, 10.5));
        assert_eq!(prepared.y_range, (-1.2, 3.2));
        let flat = Panel::new("flat")
            .with_line("c", &[0.0, 1.0], &[2.0, 2.0])
            .expect("line");
        let prepared = prepare_panel(&flat).expect("prepare");
        assert!((prepared.y_range.0 - 1.8).abs() < 1e-12);
        let empty = Panel::new("empty");
        assert_eq!(prepare_panel(&empty).expect("prepare").y_range, (0.0, 1.0));
        let bad = Panel::new("bad").with_y_range(1.0, 1.0);
        assert!(matches!(
            prepare_panel(&bad),
            Err(SimError::FigureLayout { .. })
        ));
    }

    #[test]
    fn layout_errors() {
        assert!(Figure::new(0, 2).is_err());
        let mut figure = Figure::new(1, 1).expect("figure");
        figure.add_panel(Panel::new("a")).expect("first");
        assert!(figure.add_panel(Panel::new("b")).is_err());
        assert!(Series::new("s", &[1.0], &[1.0, 2.0], LineStyle::Solid).is_err());
        assert!(figure.render_svg(0, 100).is_err());
    }
}
