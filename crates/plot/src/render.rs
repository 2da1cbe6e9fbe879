//! Drawing [`Figure`]s with plotters, once for any backend: SVG text or an
//! RGB buffer encoded as PNG. Text in PNGs uses the embedded DejaVu Sans, so a
//! machine without fonts draws the same image.

use crate::error::PlotError;
use std::sync::OnceLock;

use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle, RGBColor};

use crate::figure::{BarPanel, Figure};
use crate::figure::{Body, FlowPlot, MapPlot, Panel, SankeyPlot, Series, Style};

const FONT: &str = "sans-serif";
/// The embedded font: plotters lays text out with it, resvg and svg2pdf draw it.
const FONT_DATA: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
const FONT_FAMILY: &str = "DejaVu Sans";
/// The layout's width without a page size, px (29 cm at 96 px per inch).
pub const DEFAULT_WIDTH_PX: u32 = 1100;
/// Largest number of points drawn per line: four per horizontal pixel of the
/// widest layout keeps every peak (see [`decimate`]) while bounding SVG size
/// on long runs.
const MAX_LINE_POINTS: usize = 4 * DEFAULT_WIDTH_PX as usize;
/// CSS pixels per inch: an SVG's px, as resvg and svg2pdf read them.
const PX_PER_INCH: f64 = 96.0;

/// How big a figure is drawn: the layout's width (its text keeps its size in
/// px, so a narrower layout has larger text relative to the figure), and the
/// raster's resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Page {
    /// The layout's width, px at 96 per inch.
    pub width_px: u32,
    /// PNG pixels per inch (96: one pixel per layout px).
    pub dpi: f64,
}

impl Default for Page {
    fn default() -> Self {
        Page::DEFAULT
    }
}

impl Page {
    /// 1100 px wide at 96 dpi: the figures as they always were.
    pub const DEFAULT: Page = Page {
        width_px: DEFAULT_WIDTH_PX,
        dpi: PX_PER_INCH,
    };

    /// A figure `width_cm` wide on paper (or as wide as today's without it)
    /// at `dpi`: checked, 4 to 100 cm and 50 to 1200 dpi, so that no raster
    /// is sized by an unchecked number.
    pub fn new(width_cm: Option<f64>, dpi: Option<f64>) -> Result<Page, PlotError> {
        let mut page = Page::default();
        if let Some(cm) = width_cm {
            if !(4.0..=100.0).contains(&cm) {
                return Err(PlotError::Request(format!(
                    "--width-cm {cm}: allowed 4 to 100 (the figure's width on paper, cm)"
                )));
            }
            page.width_px = (cm / 2.54 * PX_PER_INCH).round() as u32;
        }
        if let Some(d) = dpi {
            if !(50.0..=1200.0).contains(&d) {
                return Err(PlotError::Request(format!(
                    "--dpi {d}: allowed 50 to 1200 (PNG pixels per inch)"
                )));
            }
            page.dpi = d;
        }
        Ok(page)
    }

    /// PNG pixels per layout px.
    fn scale(&self) -> f64 {
        self.dpi / PX_PER_INCH
    }
}

/// Colours for series and bars in order (matplotlib's "tab10", colour-blind friendly enough).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Layout size of a figure `width` px wide, px: its height follows its panels.
pub fn size(fig: &Figure, width: u32) -> (u32, u32) {
    match &fig.body {
        Body::Panels { panels, .. } => (width, 70 + 210 * panels.len().max(1) as u32),
        Body::Map(_) => (width, (width * 720).div_ceil(DEFAULT_WIDTH_PX).max(480)),
        Body::Bars { panels, .. } => (width, 90 + 300 * panels.len().max(1) as u32),
        Body::Flow(f) => {
            let (chart, legend) = flow_heights(f);
            (width, 40 + chart + legend)
        }
        Body::Sankey(s) => (width, sankey_height(s)),
    }
}

/// The figure as an SVG document, laid out as wide as `page` says.
pub fn svg(fig: &Figure, page: &Page) -> Result<String, PlotError> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size(fig, page.width_px)).into_drawing_area();
        draw(fig, &root)
            .and_then(|()| root.present().map_err(err))
            .map_err(|m| drawing(fig, m))?;
    }
    Ok(text)
}

/// A figure's SVG read back for drawing (as PNG or PDF), with the
/// embedded font as its sans-serif.
pub struct Drawing<'a> {
    fig: &'a Figure,
    page: Page,
    tree: resvg::usvg::Tree,
}

impl<'a> Drawing<'a> {
    /// `svg`, the figure's own SVG on `page` ([`svg`]).
    pub fn of(fig: &'a Figure, svg: &str, page: &Page) -> Result<Self, PlotError> {
        // The font, loaded once for every figure a process draws.
        static FONTS: OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
        let fonts = FONTS.get_or_init(|| {
            let mut db = resvg::usvg::fontdb::Database::new();
            db.load_font_data(FONT_DATA.to_vec());
            db.set_sans_serif_family(FONT_FAMILY);
            std::sync::Arc::new(db)
        });
        let options = resvg::usvg::Options {
            fontdb: fonts.clone(),
            ..Default::default()
        };
        let tree = resvg::usvg::Tree::from_str(svg, &options).map_err(|e| drawing(fig, e))?;
        Ok(Drawing {
            fig,
            page: *page,
            tree,
        })
    }

    /// As a vector PDF, its page the layout's size at 96 px per inch.
    pub fn pdf(&self) -> Result<Vec<u8>, PlotError> {
        let (fig, tree) = (self.fig, &self.tree);
        svg2pdf::to_pdf(
            tree,
            svg2pdf::ConversionOptions::default(),
            svg2pdf::PageOptions {
                dpi: PX_PER_INCH as f32,
            },
        )
        .map_err(|e| drawing(fig, e))
    }
    /// As a PNG file's bytes, at the page's resolution.
    pub fn png(&self) -> Result<Vec<u8>, PlotError> {
        let (fig, page, tree) = (self.fig, &self.page, &self.tree);
        let (lw, lh) = size(fig, page.width_px);
        let scale = page.scale();
        let (w, h) = (
            (lw as f64 * scale).round() as u32,
            (lh as f64 * scale).round() as u32,
        );
        let mut pixmap =
            resvg::tiny_skia::Pixmap::new(w, h).ok_or_else(|| drawing(fig, "empty raster"))?;
        pixmap.fill(resvg::tiny_skia::Color::WHITE);
        resvg::render(
            tree,
            resvg::tiny_skia::Transform::from_scale(scale as f32, scale as f32),
            &mut pixmap.as_mut(),
        );
        // Opaque on white: the premultiplied RGBA is plain RGB.
        let rgb: Vec<u8> = pixmap
            .data()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, w, h);
        // 96 px per inch unless asked otherwise: a word processor places it at its size.
        let per_metre = (page.dpi / 0.0254).round() as u32;
        encoder.set_pixel_dims(Some(png::PixelDimensions {
            xppu: per_metre,
            yppu: per_metre,
            unit: png::Unit::Meter,
        }));
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        // Measured on the five run figures: Default and Best give the same size
        // (512 kB in all) but Best takes 2.3 times as long; Fast, 2.4 times the size.
        encoder.set_compression(png::Compression::Default);
        let mut writer = encoder.write_header().map_err(|e| drawing(fig, e))?;
        writer.write_image_data(&rgb).map_err(|e| drawing(fig, e))?;
        writer.finish().map_err(|e| drawing(fig, e))?;
        Ok(bytes)
    }
}

/// The figure as a vector PDF, its page the layout's size at 96 px per inch.
pub fn pdf(fig: &Figure, page: &Page) -> Result<Vec<u8>, PlotError> {
    Drawing::of(fig, &svg(fig, page)?, page)?.pdf()
}

/// A drawing or encoding failure of `fig`.
fn drawing(fig: &Figure, message: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        figure: fig.name.clone(),
        message: message.to_string(),
    }
}

/// The figure as a PNG file's bytes: its SVG drawn at `page`'s resolution.
pub fn png(fig: &Figure, page: &Page) -> Result<Vec<u8>, PlotError> {
    Drawing::of(fig, &svg(fig, page)?, page)?.png()
}

fn register_embedded_font() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // The bytes are a valid TrueType font checked in with the crate; a
        // failure here would show as missing text, which the tests would catch.
        let _ = register_font(FONT, FontStyle::Normal, FONT_DATA);
    });
}

type Area<'a, DB> = DrawingArea<DB, Shift>;

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn draw<DB: DrawingBackend>(fig: &Figure, root: &Area<DB>) -> Result<(), String> {
    // Both backends lay text out with the font's metrics.
    register_embedded_font();
    root.fill(&WHITE).map_err(err)?;
    let area = root
        .titled(&fig.title, (FONT, 22).into_font())
        .map_err(err)?;
    match &fig.body {
        Body::Panels { x_label, panels } => draw_panels(&area, x_label, panels),
        Body::Map(m) => draw_map(&area, m),
        Body::Bars { categories, panels } => draw_bars(&area, categories, panels),
        Body::Flow(f) => draw_flow(&area, f),
        Body::Sankey(s) => draw_sankey(&area, s),
    }
}

/// The Sankey's layout, px: the title, the stages' names, the widest band,
/// the losses' columns and their labels (three rows), the note.
const SANKEY_TOP: i32 = 70;
const SANKEY_BAND: f64 = 220.0;
const SANKEY_DROP: i32 = 90;
const SANKEY_LABEL_ROWS: i32 = 3;

fn sankey_height(s: &SankeyPlot) -> u32 {
    // The sinks' labels may run below the band when many are thin.
    let sink_rows = s.sinks.len() as i32 * 18;
    let below_band = SANKEY_DROP + 18 * SANKEY_LABEL_ROWS + 40;
    (40 + SANKEY_TOP + (SANKEY_BAND as i32 + below_band).max(sink_rows + 40)) as u32
}

fn draw_sankey<DB: DrawingBackend>(area: &Area<DB>, s: &SankeyPlot) -> Result<(), String> {
    let (w, _) = area.dim_in_pixel();
    let Some(first) = s.stages.first() else {
        return Ok(());
    };
    let total = first.value.max(1e-12);
    let thick = |v: f64| (v / total * SANKEY_BAND).max(0.0);
    let font = |size: u32| (FONT, size).into_font().color(&BLACK);
    let share = |v: f64| format!("{v:.3} {} ({:.1} %)", s.unit, 100.0 * v / total);
    // The stages along x, the sinks' labels in the last 300 px.
    let (left, right) = (30.0, w as f64 - 330.0);
    let n = s.stages.len();
    let x_of = |k: usize| left + (right - left) * k as f64 / (n.max(2) - 1) as f64;
    let top = SANKEY_TOP as f64;
    let band = RGBColor(120, 144, 176);
    let drop_end = top + SANKEY_BAND + SANKEY_DROP as f64;
    let mut loss_index = 0;
    for (k, stage) in s.stages.iter().enumerate() {
        let x = x_of(k);
        area.draw(&Text::new(
            stage.name.clone(),
            (x as i32, SANKEY_TOP - 38),
            font(14),
        ))
        .map_err(err)?;
        area.draw(&Text::new(
            format!("{:.3} {}", stage.value, s.unit),
            (x as i32, SANKEY_TOP - 20),
            font(12),
        ))
        .map_err(err)?;
        // The band to the next stage carries what this one passes on.
        let passed = stage.value - stage.losses.iter().map(|l| l.1).sum::<f64>();
        let to = if k + 1 < n { x_of(k + 1) } else { right + 8.0 };
        area.draw(&Rectangle::new(
            [
                (x as i32, SANKEY_TOP),
                (to as i32, (top + thick(passed)) as i32),
            ],
            band.filled(),
        ))
        .map_err(err)?;
        // Each loss turns down out of the band's lower edge, side by side.
        let mut from_x = x;
        let mut edge = top + thick(passed);
        for (name, v) in &stage.losses {
            let t = thick(*v).max(1.0);
            let c = colour(loss_index);
            area.draw(&Rectangle::new(
                [
                    (from_x as i32, edge as i32),
                    ((from_x + t) as i32, drop_end as i32),
                ],
                c.filled(),
            ))
            .map_err(err)?;
            let row = loss_index as i32 % SANKEY_LABEL_ROWS;
            area.draw(&Text::new(
                format!("{name}: {}", share(*v)),
                (from_x as i32, drop_end as i32 + 6 + 18 * row),
                font(12),
            ))
            .map_err(err)?;
            edge += thick(*v);
            from_x += t + 2.0;
            loss_index += 1;
        }
    }
    // The wheels' energy split at the end, each sink labelled beside it (labels
    // kept 16 px apart when the sinks are thin).
    let mut y = top;
    let mut label_y = top;
    for (i, (name, v)) in s.sinks.iter().enumerate() {
        let t = thick(*v);
        let c = colour(loss_index + i);
        area.draw(&Rectangle::new(
            [
                ((right + 8.0) as i32, y as i32),
                ((right + 30.0) as i32, (y + t).max(y + 1.0) as i32),
            ],
            c.filled(),
        ))
        .map_err(err)?;
        label_y = label_y.max(y + 0.5 * t - 7.0);
        area.draw(&Text::new(
            format!("{name}: {}", share(*v)),
            ((right + 38.0) as i32, label_y as i32),
            font(12),
        ))
        .map_err(err)?;
        label_y += 16.0;
        y += t;
    }
    let (_, h) = area.dim_in_pixel();
    area.draw(&Text::new(s.note.clone(), (30, h as i32 - 24), font(12)))
        .map_err(err)?;
    Ok(())
}

/// Range of finite values with a margin, never empty.
fn padded_range(values: impl Iterator<Item = f64>, margin: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * hi.abs().max(1.0) {
        let pad = if hi == 0.0 { 1.0 } else { 0.05 * hi.abs() };
        return (lo - pad, hi + pad);
    }
    (lo - margin * span, hi + margin * span)
}

fn draw_panels<DB: DrawingBackend>(
    area: &Area<DB>,
    x_label: &str,
    panels: &[Panel],
) -> Result<(), String> {
    let x_range = padded_range(
        panels
            .iter()
            .flat_map(|p| p.series.iter().flat_map(|s| s.x.iter().copied())),
        0.0,
    );
    let cells = area.split_evenly((panels.len().max(1), 1));
    for (k, (panel, cell)) in panels.iter().zip(&cells).enumerate() {
        let bottom = k + 1 == panels.len();
        let y_range = padded_range(panel.series.iter().flat_map(|s| s.y.iter().copied()), 0.05);
        let mut chart = ChartBuilder::on(cell)
            .margin_left(10)
            .margin_right(20)
            .margin_top(8)
            .x_label_area_size(if bottom { 45 } else { 22 })
            .y_label_area_size(80)
            .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
            .map_err(err)?;
        let mut mesh = mesh(&mut chart);
        mesh.y_desc(panel.y_label.as_str())
            .x_label_formatter(&tick)
            .y_label_formatter(&tick);
        if bottom {
            mesh.x_desc(x_label);
        }
        mesh.draw().map_err(err)?;
        for (i, s) in panel.series.iter().enumerate() {
            draw_series(&mut chart, s, colour(i))?;
        }
        // A legend where a panel's series are named, once for a run of
        // panels with the same names (a sweep's groups).
        let names = |p: &Panel| p.series.iter().map(|s| s.label.clone()).collect::<Vec<_>>();
        let same_as_above = k > 0 && names(&panels[k - 1]) == names(panel);
        if !same_as_above && panel.series.iter().any(|s| !s.label.is_empty()) {
            legend(&mut chart)?;
        }
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The axes every chart shares: fonts, no minor grid, a faint major grid.
fn mesh<'a, 'b, DB: DrawingBackend>(
    chart: &'b mut Chart<'a, DB>,
) -> plotters::chart::MeshStyle<
    'a,
    'b,
    plotters::coord::types::RangedCoordf64,
    plotters::coord::types::RangedCoordf64,
    DB,
> {
    let mut mesh = chart.configure_mesh();
    mesh.label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.12));
    mesh
}

/// The legend every chart shares, at the upper right.
fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(err)
}

fn draw_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    s: &Series,
    c: RGBColor,
) -> Result<(), String> {
    let c = if s.style == Style::Dashed { BLACK } else { c };
    // The legend's swatch drawn as the series is: a dashed series gets two
    // dashes (6 px, a 4 px gap, as its line), not a solid stroke.
    fn legend<'a, DB: DrawingBackend + 'a>(
        drawn: &mut SeriesAnno<'a, DB>,
        label: &str,
        c: RGBColor,
        dashed: bool,
    ) {
        if label.is_empty() {
            return;
        }
        let anno = drawn.label(label);
        if dashed {
            anno.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (6, 0)], c.stroke_width(2))
                    + PathElement::new(vec![(10, 0), (16, 0)], c.stroke_width(2))
            });
        } else {
            anno.legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            });
        }
    }
    match s.style {
        Style::Line | Style::Dashed => {
            let points = decimate(&s.x, &s.y, MAX_LINE_POINTS);
            // Runs of finite points, so a NaN breaks the line instead of ending it.
            let mut first = true;
            for run in points.split(|p| !(p.0.is_finite() && p.1.is_finite())) {
                if run.is_empty() {
                    continue;
                }
                // One pixel wide: plotters' bitmap backend leaves gaps in wider lines.
                let style = if s.style == Style::Dashed {
                    BLACK.stroke_width(1)
                } else {
                    c.stroke_width(1)
                };
                let drawn = if s.style == Style::Dashed {
                    chart
                        .draw_series(DashedLineSeries::new(run.iter().copied(), 6, 4, style))
                        .map_err(err)?
                } else {
                    chart
                        .draw_series(LineSeries::new(run.iter().copied(), style))
                        .map_err(err)?
                };
                if first {
                    legend(drawn, &s.label, c, s.style == Style::Dashed);
                    first = false;
                }
            }
        }
        Style::Points => {
            let drawn = chart
                .draw_series(
                    s.x.iter()
                        .zip(&s.y)
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .map(|(&x, &y)| Circle::new((x, y), 3, c.mix(0.8).filled())),
                )
                .map_err(err)?;
            legend(drawn, &s.label, c, false);
        }
    }
    Ok(())
}

/// Tick text: at most six decimals, trailing zeros dropped (`200`, `0.25`,
/// `-1.5`), exponent form for tiny or huge values. Below 1e-12 a tick is zero
/// missed by rounding (plotters puts one at -1.1e-16 on some axes).
pub fn tick(v: &f64) -> String {
    let v = *v;
    if v.abs() < 1e-12 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-4..1e7).contains(&a) {
        return format!("{v:.2e}");
    }
    let text = format!("{v:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.to_string()
    }
}

/// At most about `max` points that draw the same line: when there are more,
/// each of `max / 4` buckets keeps its first, lowest, highest and last point,
/// in order, so peaks and steps survive.
pub fn decimate(x: &[f64], y: &[f64], max: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= max || max < 4 {
        return x.iter().copied().zip(y.iter().copied()).take(n).collect();
    }
    let buckets = max / 4;
    let mut out = Vec::with_capacity(buckets * 4);
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, (b + 1) * n / buckets);
        if lo >= hi {
            continue;
        }
        let (mut imin, mut imax) = (lo, lo);
        for i in lo..hi {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let mut keep = [lo, imin, imax, hi - 1];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for i in keep {
            if i != last {
                out.push((x[i], y[i]));
                last = i;
            }
        }
    }
    out
}

/// Colour for a value in [0, 1]: a blue-green-yellow ramp (viridis' end points and middle).
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Cell edges around ascending centres.
fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    let mut e = Vec::with_capacity(n + 1);
    if n == 1 {
        return vec![c[0] - 0.5, c[0] + 0.5];
    }
    e.push(c[0] - 0.5 * (c[1] - c[0]));
    for i in 1..n {
        e.push(0.5 * (c[i - 1] + c[i]));
    }
    e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    e
}

/// A backend pixel position relative to `area`, for drawing text there.
fn within<DB: DrawingBackend>(area: &Area<DB>, (x, y): (i32, i32)) -> (i32, i32) {
    let (x0, y0) = area.get_base_pixel();
    (x - x0, y - y0)
}

/// A step for `count` or so ticks over `span`: 1, 2 or 5 times a power of ten.
fn nice_step(span: f64, count: usize) -> f64 {
    let raw = span / count.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

/// The map's values with each empty cell just outside the envelope given its
/// inner neighbour's value, so that once the envelope masks the outside the
/// colours reach its edge instead of stopping at a staircase of cell centres.
fn filled_to_edge(z: &[Vec<f64>], y: &[f64]) -> Vec<Vec<f64>> {
    let mut out = z.to_vec();
    for j in 0..z.len() {
        for i in 0..z[j].len() {
            if z[j][i].is_finite() {
                continue;
            }
            // Towards zero torque: down the rows above zero, up the rows below.
            let inner = if y[j] > 0.0 {
                j.checked_sub(1)
            } else {
                Some(j + 1)
            };
            if let Some(v) = inner.and_then(|k| z.get(k)).map(|row| row[i]) {
                out[j][i] = v;
            }
        }
    }
    out
}

fn draw_map<DB: DrawingBackend>(area: &Area<DB>, m: &MapPlot) -> Result<(), String> {
    let (main, bar) = area.split_horizontally(area.dim_in_pixel().0 as i32 - 120);
    // The colour scale spans the upper nine tenths of the cells: the few cells
    // at a crawl or near zero torque, far below the rest, would otherwise
    // squeeze the region users read into one colour. Lower cells get the
    // darkest colour, and the bar's lowest tick says so.
    let mut finite: Vec<f64> =
        m.z.iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
    finite.sort_by(f64::total_cmp);
    let tenth = finite.get(finite.len() / 10).copied();
    let (_, z_max) = padded_range(finite.iter().copied(), 0.0);
    let z_min = tenth.unwrap_or(0.0).min(z_max);
    let z_step = nice_step(z_max - z_min, 6);
    let z_lo = (z_min / z_step).floor() * z_step;
    let z_hi = ((z_max / z_step).ceil() * z_step).max(z_lo + z_step);
    let xe = edges(&m.x);
    let ye = edges(&m.y);
    let x_range = (xe[0].max(0.0), xe[xe.len() - 1]);
    let y_range = (ye[0], ye[ye.len() - 1]);
    let mut chart = ChartBuilder::on(&main)
        .margin_left(10)
        .margin_right(10)
        .margin_top(8)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(err)?;
    mesh(&mut chart)
        .x_desc(m.x_label.as_str())
        .y_desc(m.y_label.as_str())
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .disable_mesh()
        .draw()
        .map_err(err)?;
    let z = filled_to_edge(&m.z, &m.y);
    let mut cells = Vec::new();
    for (j, row) in z.iter().enumerate() {
        for (i, &v) in row.iter().enumerate() {
            if v.is_finite() {
                let c = ramp((v - z_lo) / (z_hi - z_lo));
                cells.push(Rectangle::new(
                    [(xe[i].max(0.0), ye[j]), (xe[i + 1], ye[j + 1])],
                    c.filled(),
                ));
            }
        }
    }
    chart.draw_series(cells).map_err(err)?;
    // Iso-efficiency lines at the usual levels, each labelled at its point
    // nearest 60 % of the top torque, where the lines of a motor map stand
    // apart (lines and labels outside the envelope are masked below).
    let finite_max = finite.last().copied().unwrap_or(z_max);
    // Labels' pixel positions: a label that would overlap another is left out.
    let mut placed: Vec<(i32, i32)> = Vec::new();
    for level in crate::figure::iso_levels(z_min, finite_max) {
        let segments = crate::figure::iso_segments(&m.x, &m.y, &m.z, level);
        let ink = BLACK.mix(0.55);
        chart
            .draw_series(
                segments
                    .iter()
                    .map(|s| PathElement::new(s.to_vec(), ink.stroke_width(1))),
            )
            .map_err(err)?;
        let label_torque = 0.6 * y_range.1;
        let anchor = segments
            .iter()
            .flatten()
            .filter(|p| p.1 > 0.0)
            .min_by(|a, b| {
                (a.1 - label_torque)
                    .abs()
                    .total_cmp(&(b.1 - label_torque).abs())
            });
        let clear = |at: (i32, i32)| {
            placed
                .iter()
                .all(|p| (p.0 - at.0).abs() > 26 || (p.1 - at.1).abs() > 14)
        };
        if let Some(&(px, py)) = anchor.filter(|p| clear(chart.backend_coord(p))) {
            placed.push(chart.backend_coord(&(px, py)));
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{level}"),
                    (px, py),
                    (FONT, 12).into_font().color(&BLACK),
                )))
                .map_err(err)?;
        }
    }
    // White outside the envelope, then the envelope itself.
    for (edge, limit) in [(&m.upper, y_range.1), (&m.lower, y_range.0)] {
        if edge.is_empty() {
            continue;
        }
        let mut outside = edge.clone();
        let last_x = edge[edge.len() - 1].0;
        outside.push((last_x, limit));
        outside.push((edge[0].0, limit));
        chart
            .draw_series(std::iter::once(Polygon::new(outside, WHITE.filled())))
            .map_err(err)?;
        // Beyond the top speed there is no torque at all.
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(last_x, y_range.0), (x_range.1, y_range.1)],
                WHITE.filled(),
            )))
            .map_err(err)?;
    }
    chart
        .draw_series(LineSeries::new(
            [(x_range.0, 0.0), (x_range.1, 0.0)],
            BLACK.mix(0.4),
        ))
        .map_err(err)?;
    let mut first = true;
    for edge in [&m.upper, &m.lower] {
        let drawn = chart
            .draw_series(LineSeries::new(edge.iter().copied(), BLACK.stroke_width(1)))
            .map_err(err)?;
        if first {
            drawn
                .label("torque envelope")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
            first = false;
        }
    }
    let points = chart
        .draw_series(
            m.points
                .x
                .iter()
                .zip(&m.points.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(&x, &y)| Circle::new((x, y), 2, RGBColor(214, 39, 40).filled())),
        )
        .map_err(err)?;
    if !m.points.label.is_empty() {
        points
            .label(m.points.label.as_str())
            .legend(|(x, y)| Circle::new((x + 9, y), 3, RGBColor(214, 39, 40).filled()));
    }
    legend(&mut chart)?;

    // Colour bar, its name above it and ticks at round values.
    let (bar_title, bar) = bar.split_vertically(30);
    bar_title
        .draw(&Text::new(
            m.z_label.clone(),
            (0, 12),
            (FONT, 14).into_font(),
        ))
        .map_err(err)?;
    let mut scale = ChartBuilder::on(&bar)
        .margin_top(0)
        .margin_right(60)
        .x_label_area_size(45)
        .build_cartesian_2d(0.0..1.0, z_lo..z_hi)
        .map_err(err)?;
    let steps = 200;
    scale
        .draw_series((0..steps).map(|k| {
            let at = |k: usize| z_lo + (z_hi - z_lo) * k as f64 / steps as f64;
            Rectangle::new(
                [(0.0, at(k)), (1.0, at(k + 1))],
                ramp((k as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(err)?;
    let ticks = ((z_hi - z_lo) / z_step).round() as usize;
    for k in 0..=ticks {
        let v = z_lo + z_step * k as f64;
        let (px, py) = within(&bar, scale.backend_coord(&(1.0, v)));
        let clipped = k == 0 && finite.first().is_some_and(|lowest| *lowest < z_lo);
        bar.draw(&Text::new(
            if clipped {
                format!("≤ {}", tick(&v))
            } else {
                tick(&v)
            },
            (px + 6, py),
            (FONT, 13).into_font().into_text_style(&bar).pos(
                plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Left,
                    plotters::style::text_anchor::VPos::Center,
                ),
            ),
        ))
        .map_err(err)?;
    }
    Ok(())
}

fn draw_bars<DB: DrawingBackend>(
    area: &Area<DB>,
    categories: &[String],
    panels: &[BarPanel],
) -> Result<(), String> {
    let cells = area.split_evenly((panels.len().max(1), 1));
    let n = categories.len().max(1);
    for (k, (panel, cell)) in panels.iter().zip(&cells).enumerate() {
        let bottom = k + 1 == panels.len();
        let groups = panel.bars.len().max(1);
        let values = panel.bars.iter().flat_map(|(_, v)| v.iter().copied());
        let (lo, hi) = padded_range(values.chain([0.0]), 0.08);
        let mut chart = ChartBuilder::on(cell)
            .margin_left(10)
            .margin_right(20)
            .margin_top(8)
            .x_label_area_size(if bottom { 40 } else { 25 })
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..n as f64, lo..hi)
            .map_err(err)?;
        mesh(&mut chart)
            .y_desc(panel.y_label.as_str())
            .y_label_formatter(&tick)
            .disable_x_mesh()
            .x_labels(0)
            .draw()
            .map_err(err)?;
        let width = 0.8 / groups as f64;
        for (g, (name, values)) in panel.bars.iter().enumerate() {
            let c = colour(g);
            let drawn = chart
                .draw_series(values.iter().enumerate().map(|(i, &v)| {
                    let x0 = i as f64 + 0.1 + g as f64 * width;
                    Rectangle::new([(x0, 0.0), (x0 + width * 0.92, v)], c.filled())
                }))
                .map_err(err)?;
            drawn
                .label(name.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
        }
        // Category names under each group (in every panel: they differ in meaning per panel).
        for (i, name) in categories.iter().enumerate() {
            let (px, py) = within(cell, chart.backend_coord(&(i as f64 + 0.5, lo)));
            cell.draw(&Text::new(
                name.clone(),
                (px, py + 6),
                (FONT, 13).into_font().into_text_style(cell).pos(
                    plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Top,
                    ),
                ),
            ))
            .map_err(err)?;
        }
        legend(&mut chart)?;
    }
    Ok(())
}

const FLOW_LEGEND_COLUMNS: usize = 3;

/// Heights of a flow figure's bars and of its legend, px.
fn flow_heights(f: &FlowPlot) -> (u32, u32) {
    let mut names: Vec<&str> = f
        .rows
        .iter()
        .flat_map(|(_, segs)| segs.iter().map(|s| s.0.as_str()))
        .collect();
    names.sort_unstable();
    names.dedup();
    let lines = names.len().div_ceil(FLOW_LEGEND_COLUMNS) as u32;
    (70 + 90 * f.rows.len().max(1) as u32, 20 + 22 * lines)
}

fn draw_flow<DB: DrawingBackend>(area: &Area<DB>, f: &FlowPlot) -> Result<(), String> {
    let rows = f.rows.len().max(1);
    let (neg, pos) = f.rows.iter().fold((0.0f64, 0.0f64), |(n, p), (_, segs)| {
        let sn: f64 = segs.iter().map(|s| s.1.min(0.0)).sum();
        let sp: f64 = segs.iter().map(|s| s.1.max(0.0)).sum();
        (n.min(sn), p.max(sp))
    });
    let span = (pos - neg).max(1e-12);
    let (chart_height, _) = flow_heights(f);
    let (chart_area, legend_area) = area.split_vertically(chart_height);
    let mut chart = ChartBuilder::on(&chart_area)
        .margin_left(10)
        .margin_right(30)
        .margin_top(10)
        .x_label_area_size(45)
        .y_label_area_size(220)
        .build_cartesian_2d(neg - 0.02 * span..pos + 0.02 * span, 0.0..rows as f64)
        .map_err(err)?;
    let names: Vec<String> = f.rows.iter().map(|r| r.0.clone()).collect();
    mesh(&mut chart)
        .x_desc(f.value_label.as_str())
        .x_label_formatter(&tick)
        .disable_y_mesh()
        .y_labels(rows * 2 + 1)
        .y_label_formatter(&|y| {
            // Row names at the bar centres (k + 0.5, counted from the top).
            let k = y - y.floor();
            if (k - 0.5).abs() < 1e-6 {
                let i = rows - 1 - y.floor() as usize;
                names.get(i).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .draw()
        .map_err(err)?;
    // One colour per segment name, the same in every row.
    let mut seg_names: Vec<&str> = Vec::new();
    for (_, segs) in &f.rows {
        for (name, _) in segs {
            if !seg_names.contains(&name.as_str()) {
                seg_names.push(name);
            }
        }
    }
    let colour_of = |name: &str| colour(seg_names.iter().position(|n| *n == name).unwrap_or(0));
    let mut legend_items: Vec<(String, RGBColor)> = Vec::new();
    for (r, (_, segs)) in f.rows.iter().enumerate() {
        let y0 = (rows - 1 - r) as f64 + 0.2;
        let y1 = y0 + 0.6;
        let (mut right, mut left) = (0.0, 0.0);
        for (name, v) in segs {
            let (a, b) = if *v >= 0.0 {
                right += v;
                (right - v, right)
            } else {
                left += v;
                (left, left - v)
            };
            let c = colour_of(name);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y0), (b, y1)],
                    c.filled(),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y0), (b, y1)],
                    WHITE.stroke_width(1),
                )))
                .map_err(err)?;
            if !legend_items.iter().any(|(n, _)| n == name) {
                legend_items.push((name.clone(), c));
            }
        }
    }
    // Legend below the chart in columns: many segments would crowd the plot.
    let (lw, _) = legend_area.dim_in_pixel();
    let columns = FLOW_LEGEND_COLUMNS as i32;
    let col_w = (lw as i32 - 40) / columns;
    for (k, (name, c)) in legend_items.iter().enumerate() {
        let x = 30 + (k as i32 % columns) * col_w;
        let y = 10 + (k as i32 / columns) * 22;
        legend_area
            .draw(&Rectangle::new([(x, y), (x + 14, y + 14)], c.filled()))
            .map_err(err)?;
        legend_area
            .draw(&Text::new(
                name.clone(),
                (x + 20, y),
                (FONT, 14).into_font(),
            ))
            .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_extremes_in_order() {
        let x: Vec<f64> = (0..10_000).map(f64::from).collect();
        let mut y = vec![0.0; 10_000];
        y[1234] = 5.0;
        y[8765] = -3.0;
        let d = decimate(&x, &y, 400);
        assert!(d.len() <= 400);
        assert!(d.contains(&(1234.0, 5.0)) && d.contains(&(8765.0, -3.0)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        assert_eq!(d.first(), Some(&(0.0, 0.0)));
        assert_eq!(d.last(), Some(&(9999.0, 0.0)));
        // Short inputs pass through.
        assert_eq!(decimate(&x[..3], &y[..3], 400).len(), 3);
    }

    #[test]
    fn ramp_runs_from_dark_to_bright() {
        let lum = |c: RGBColor| 0.3 * c.0 as f64 + 0.59 * c.1 as f64 + 0.11 * c.2 as f64;
        let l: Vec<f64> = (0..=10).map(|k| lum(ramp(k as f64 / 10.0))).collect();
        assert!(l.windows(2).all(|w| w[1] > w[0]), "{l:?}");
    }

    #[test]
    fn ticks_are_short() {
        let t = |v: f64| tick(&v);
        assert_eq!(
            [t(200.0), t(0.25), t(-1.5), t(-1.11e-16), t(1e-5), t(2.5e7)],
            ["200", "0.25", "-1.5", "0", "1.00e-5", "2.50e7"]
        );
    }

    #[test]
    fn padded_range_is_never_empty() {
        assert_eq!(padded_range([].into_iter(), 0.1), (0.0, 1.0));
        let (lo, hi) = padded_range([2.0, 2.0].into_iter(), 0.1);
        assert!(lo < 2.0 && hi > 2.0);
        assert_eq!(padded_range([0.0, 10.0].into_iter(), 0.1), (-1.0, 11.0));
    }
}
