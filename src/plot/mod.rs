//! SVG figures of a plan, the paper's Figs. 4–11: end-point paths with the
//! arm and its six muscles (Figs. 4, 8), positions against time with the 5%
//! band (Figs. 5, 9), the tension command against its bounds (Figs. 6, 10,
//! Eq. 21) and the potential field of Eq. (14) with the paths over it
//! (Figs. 7, 11); and, beyond the paper, what each method's tension does on
//! random plants (the robustness study of docs/model.md §20).
//!
//! Every figure compares the shaped method (the paper's proposal) with the
//! conventional PTP baseline (Eq. 28) on the same request, as the paper's
//! figures do, and with the tracking method (a tension that varies along
//! the desired path, docs/model.md §22), whose command the tension figure
//! draws against time. The renderers are pure functions from a
//! [`Comparison`] (or, for the robustness figure, a study's report) to an
//! SVG document; [`render`] runs the planner for every method (or the
//! study) first, with the requests of `planned`, which also predicts what
//! that costs ([`cost`]).
//!
//! The SVG is drawn by plotters' SVG backend: text is emitted as
//! `<text font-family="sans-serif">` (no font files are needed on either
//! side), and nothing is rasterised — long traces are simplified to the
//! vertices that matter at a fraction of a pixel, and the potential field is
//! drawn as merged filled cells with contour lines.

mod contour;
mod key;
mod path;
mod planned;
mod potential;
mod robustness;
mod simplify;
mod tension;
mod ticks;
mod timeseries;

use std::fmt;
use std::str::FromStr;

use musculoplan_api::robustness::RobustnessSpec;
use musculoplan_api::{
    GridSpec, Method, PathShape, PlanRequest, PlanResponse, Terminal, TerminalMethod,
};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, ErrorCode};
use crate::planner::{self, Model};

use key::{Glyph, draw_key, draw_legend, key_height, swatch};
pub use path::path;
pub use planned::cost;
use planned::planned_request;
pub use potential::{BANDS, band_colour, potential};
pub use robustness::robustness;
pub use tension::{HOLD_FRACTION, tension};
use ticks::tick;
pub use timeseries::timeseries;

/// The figures the service draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlotKind {
    /// Desired and simulated end-point paths, the arm at start and goal with
    /// its six muscles (Figs. 4, 8).
    Path,
    /// `x(t)` and `y(t)` with the desired path and the 5% band (Figs. 5, 9).
    Timeseries,
    /// The six constant tensions of the shaped and conventional methods
    /// against `v_min`/`v_max` (Figs. 6, 10), and the tracking method's
    /// command `α(t)` per muscle.
    Tension,
    /// The potential `P` of Eq. (14) over the task space, paths overlaid
    /// (Figs. 7, 11).
    Potential,
    /// The Monte Carlo study of `POST /v1/robustness`: every random plant's
    /// end point around the goal with the linearised drift, and the
    /// distribution of the final error.
    Robustness,
}

impl PlotKind {
    /// Every kind, in the paper's figure order, then the study.
    pub const ALL: [PlotKind; 5] = [
        PlotKind::Path,
        PlotKind::Timeseries,
        PlotKind::Tension,
        PlotKind::Potential,
        PlotKind::Robustness,
    ];

    /// The kind's name on the wire and the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            PlotKind::Path => "path",
            PlotKind::Timeseries => "timeseries",
            PlotKind::Tension => "tension",
            PlotKind::Potential => "potential",
            PlotKind::Robustness => "robustness",
        }
    }
}

impl fmt::Display for PlotKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for PlotKind {
    type Err = PlotError;

    fn from_str(s: &str) -> Result<Self, PlotError> {
        PlotKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| PlotError::UnknownKind {
                name: s.to_string(),
            })
    }
}

/// Why a figure could not be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// Not one of [`PlotKind::ALL`].
    #[error(
        "unknown plot kind `{name}`; expected one of path, timeseries, tension, potential, robustness"
    )]
    UnknownKind {
        /// The name given.
        name: String,
    },
    /// The figure needs the simulated motion, and the response has none.
    #[error("the {method} response has no simulation (the request must not set `simulate: false`)")]
    MissingSimulation {
        /// `shaped`, `conventional` or `tracking`.
        method: &'static str,
    },
    /// The potential figure needs a grid, and the response has none.
    #[error("the {method} response has no potential grid")]
    MissingPotential {
        /// `shaped`, `conventional` or `tracking`.
        method: &'static str,
    },
    /// A series holds a non-finite number or is empty or ragged.
    #[error("the {method} response's {what} cannot be drawn: {reason}")]
    BadData {
        /// `shaped`, `conventional` or `tracking`.
        method: &'static str,
        /// Which series (`simulation.x`, `potential.values`, `command`, ...).
        what: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The robustness figure draws every plant, and the study's report
    /// holds no sample records.
    #[error("the study has no sample records to draw (run it with `include_samples`)")]
    MissingSamples,
    /// plotters refused to draw (a layout bug, never the data's fault).
    #[error("drawing failed: {message}")]
    Drawing {
        /// plotters' message.
        message: String,
    },
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError::Drawing {
            message: e.to_string(),
        }
    }
}

impl PlotError {
    /// The client-facing error (wire code and request field). An inherent
    /// method rather than `From`: a second `From<_> for Error` would make
    /// every `?` on an inferred error type elsewhere ambiguous.
    pub fn into_error(self) -> Error {
        let e = self;
        let (code, field) = match &e {
            PlotError::UnknownKind { .. } => (ErrorCode::OutOfRange, Some("kind")),
            PlotError::MissingSimulation { .. } => (ErrorCode::OutOfRange, Some("simulate")),
            PlotError::MissingPotential { .. } => (ErrorCode::OutOfRange, Some("potential")),
            PlotError::MissingSamples => {
                (ErrorCode::OutOfRange, Some("robustness.include_samples"))
            }
            PlotError::BadData { .. } => (ErrorCode::SimulationFailed, None),
            // A drawing failure is a defect of this build, not of the request.
            PlotError::Drawing { .. } => (ErrorCode::Internal, None),
        };
        Error {
            code,
            field: field.map(str::to_string),
            message: e.to_string(),
        }
    }
}

/// Colours of the figures, as `(r, g, b)`; the SVG spells them `#RRGGBB`
/// ([`palette::hex`]), which is how a reader (or a test) tells series apart.
pub mod palette {
    /// The shaped method (the paper's proposal).
    pub const SHAPED: (u8, u8, u8) = (0x1F, 0x77, 0xB4);
    /// The conventional method (PTP, Eq. 28).
    pub const CONVENTIONAL: (u8, u8, u8) = (0xD6, 0x27, 0x28);
    /// The tracking method (time-varying tension).
    pub const TRACKING: (u8, u8, u8) = (0xFF, 0x7F, 0x0E);
    /// The desired path `x_d(t)` (Eq. 22) and its samples (Eq. 23).
    pub const DESIRED: (u8, u8, u8) = (0x2C, 0xA0, 0x2C);
    /// Arm links.
    pub const LINK: (u8, u8, u8) = (0x44, 0x44, 0x44);
    /// Muscles (wires) between their attachment points.
    pub const MUSCLE: (u8, u8, u8) = (0xB8, 0x6E, 0x1A);
    /// Start and goal markers.
    pub const MARKER: (u8, u8, u8) = (0x11, 0x11, 0x11);
    /// The 5% settling band and the upper tension limit `v_max`.
    pub const LIMIT: (u8, u8, u8) = (0x75, 0x50, 0x9E);
    /// The lower tension limit `v_min`.
    pub const LIMIT_LOW: (u8, u8, u8) = (0xB0, 0x9A, 0xCC);
    /// Contour lines of the potential.
    pub const CONTOUR: (u8, u8, u8) = (0x20, 0x20, 0x20);
    /// The tracking command's terminal hold (`t ≥ T`), shaded.
    pub const HOLD: (u8, u8, u8) = (0xEC, 0xEC, 0xEC);
    /// The six muscles m1..m6 in the tracking command's panel: the
    /// Okabe–Ito colours (told apart by most colour-blind readers), none of
    /// them a method's or a limit's.
    pub const MUSCLES: [(u8, u8, u8); 6] = [
        (0xE6, 0x9F, 0x00),
        (0x56, 0xB4, 0xE9),
        (0x00, 0x9E, 0x73),
        (0x00, 0x72, 0xB2),
        (0xD5, 0x5E, 0x00),
        (0xCC, 0x79, 0xA7),
    ];

    /// `#RRGGBB`, as plotters writes colours into the SVG.
    pub fn hex(c: (u8, u8, u8)) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }
}

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Every method planned on one request: what every figure compares.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The request; its `method` must plan, the others are drawn when they
    /// can.
    pub request: PlanRequest,
    /// The arm and muscles it describes (for drawing the arm).
    pub model: Model,
    /// The request planned with `method: shaped`, if that succeeded.
    pub shaped: Option<PlanResponse>,
    /// The same request with `method: conventional` (`k_e` as given, default
    /// `50·1`, Eq. 28), if that succeeded.
    pub conventional: Option<PlanResponse>,
    /// The same request with `method: tracking`, if that succeeded.
    pub tracking: Option<PlanResponse>,
    /// The methods the request did not ask for and that could not be
    /// planned, with the reasons (shown on the figure, not an error).
    pub omitted: Vec<(Method, Error)>,
}

/// Every method, in the order the figures draw them.
const METHODS: [Method; 3] = [Method::Shaped, Method::Conventional, Method::Tracking];

/// Longest side of the potential grid a figure evaluates when the request
/// gives none \[cells\]; also the cap per axis on a grid it does give, so a
/// figure stays a few hundred kilobytes at most.
pub const MAX_PLOT_GRID: u32 = 120;

/// Grid points along the longer side of the default potential grid.
const DEFAULT_GRID_POINTS: u32 = 80;

impl Comparison {
    /// Plans `req` with every method, with what figure `kind` needs: a
    /// simulation for the paths and time series (even if the request turned
    /// it off), none for the tensions, and a potential grid (the request's,
    /// capped at [`MAX_PLOT_GRID`] points per axis, or [`default_grid`]) for
    /// the potential. The robustness figure draws a study, not a
    /// comparison ([`render`]); for it this plans as for the paths.
    pub fn plan(kind: PlotKind, req: &PlanRequest) -> Result<Self, Error> {
        let base = planned_request(kind, req);
        let model = Model::from_spec(req.arm.as_ref())?;
        let run = |method: Method| planner::plan(&planner::for_method(&base, method));
        // The requested method must plan; the others are only comparisons,
        // so their failures are shown on the figure instead of failing it
        // (each under its method's name, so the context is only the asked
        // method's).
        let asked = run(req.method)
            .map_err(|e| e.with_context(&format!("{} method", method_name(req.method))))?;
        let mut planned = [None, None, None];
        let mut omitted = Vec::new();
        for (slot, method) in planned.iter_mut().zip(METHODS) {
            if method == req.method {
                *slot = Some(asked.clone());
                continue;
            }
            match run(method) {
                Ok(r) => *slot = Some(r),
                Err(e) => omitted.push((method, e)),
            }
        }
        // A comparison cancelled midway reads as omitted methods: the
        // figure is void.
        crate::cancel::checkpoint().map_err(Error::cancelled)?;
        let [shaped, conventional, tracking] = planned;
        Ok(Comparison {
            request: req.clone(),
            model,
            shaped,
            conventional,
            tracking,
            omitted,
        })
    }

    /// The response of `method`, if it was planned.
    fn response(&self, method: Method) -> Option<&PlanResponse> {
        match method {
            Method::Shaped => self.shaped.as_ref(),
            Method::Conventional => self.conventional.as_ref(),
            Method::Tracking => self.tracking.as_ref(),
        }
    }

    /// The planned responses with their names and colours, shaped first.
    fn methods(&self) -> Vec<(&'static str, &PlanResponse, (u8, u8, u8))> {
        METHODS
            .iter()
            .filter_map(|&m| self.response(m).map(|r| (method_name(m), r, colour(m))))
            .collect()
    }

    /// The response of the method the request asked for ([`Comparison::plan`]
    /// always holds it), or else the first other one planned; an error for
    /// a comparison built by hand with none.
    fn requested(&self) -> Result<&PlanResponse, PlotError> {
        self.response(self.request.method)
            .or_else(|| METHODS.iter().find_map(|&m| self.response(m)))
            .ok_or_else(|| PlotError::BadData {
                method: method_name(self.request.method),
                what: "response",
                reason: "no method was planned".to_string(),
            })
    }

    /// Why methods are missing from the figure: one note per method.
    pub fn omissions(&self) -> Vec<String> {
        self.omitted
            .iter()
            .map(|(m, e)| format!("{} method not shown: {}", method_name(*m), e.message))
            .collect()
    }
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Shaped => "shaped",
        Method::Conventional => "conventional",
        Method::Tracking => "tracking",
    }
}

/// What `m` feeds the arm, in a few words (legends and panel titles).
fn input_label(m: Method, req: &PlanRequest) -> String {
    match m {
        Method::Shaped => "optimised k_e (Eq. 17)".to_string(),
        Method::Conventional if req.k_e.is_some() => "given k_e (Eq. 28)".to_string(),
        Method::Conventional => "k_e = 50·1 (Eq. 28)".to_string(),
        Method::Tracking => format!("α(t) along the path, then {}", terminal_label(req)),
    }
}

/// The constant tension a tracking plan holds from `T` on (`shaped` when
/// the request names none, as the planner defaults).
fn terminal_label(req: &PlanRequest) -> &'static str {
    match req.terminal {
        None | Some(Terminal::Method(TerminalMethod::Shaped)) => "the shaped tension",
        Some(Terminal::Method(TerminalMethod::Conventional)) => "the conventional tension",
        Some(Terminal::KE(_)) => "N(θd)·terminal",
    }
}

/// The desired path's time profile, as legends name it.
fn shape_label(shape: PathShape) -> &'static str {
    match shape {
        PathShape::Cubic => "cubic, Eq. 22",
        PathShape::Quintic => "quintic, min. jerk",
    }
}

/// The colour of a method in every figure.
fn colour(m: Method) -> (u8, u8, u8) {
    match m {
        Method::Shaped => palette::SHAPED,
        Method::Conventional => palette::CONVENTIONAL,
        Method::Tracking => palette::TRACKING,
    }
}

/// The potential grid of a figure whose request gives none: the box around
/// start and goal, padded by 40% of their distance (at least 8 cm) so a
/// bulging path stays inside, at `DEFAULT_GRID_POINTS` (80) points along its
/// longer side.
pub fn default_grid(start: [f64; 2], goal: [f64; 2]) -> GridSpec {
    let dist = ((goal[0] - start[0]).powi(2) + (goal[1] - start[1]).powi(2)).sqrt();
    let pad = (0.4 * dist).max(0.08);
    let x = [start[0].min(goal[0]) - pad, start[0].max(goal[0]) + pad];
    let y = [start[1].min(goal[1]) - pad, start[1].max(goal[1]) + pad];
    let (wx, wy) = (x[1] - x[0], y[1] - y[0]);
    let n = DEFAULT_GRID_POINTS as f64;
    let resolution = if wx >= wy {
        [DEFAULT_GRID_POINTS, ((n * wy / wx).round() as u32).max(10)]
    } else {
        [((n * wx / wy).round() as u32).max(10), DEFAULT_GRID_POINTS]
    };
    GridSpec { x, y, resolution }
}

/// A drawn figure, and why a method is missing from it (if one is).
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// SVG text.
    pub svg: String,
    /// The methods the request did not ask for that could not be planned:
    /// name and error code, comma-separated (`conventional: infeasible`).
    pub omitted: Option<String>,
}

/// Plans `req` with every method and draws figure `kind`: every method
/// that plans, the requested one at least (saying on the figure why others
/// are missing).
/// The robustness figure runs the study `req.robustness` describes instead.
pub fn render(kind: PlotKind, req: &PlanRequest) -> Result<Figure, Error> {
    let draw: fn(&Comparison) -> Result<String, PlotError> = match kind {
        PlotKind::Path => path,
        PlotKind::Timeseries => timeseries,
        PlotKind::Tension => tension,
        PlotKind::Potential => potential,
        PlotKind::Robustness => return render_study(req),
    };
    let c = Comparison::plan(kind, req)?;
    let svg = draw(&c).map_err(PlotError::into_error)?;
    let omitted: Vec<String> = c
        .omitted
        .iter()
        .map(|(m, e)| format!("{}: {}", method_name(*m), e.code))
        .collect();
    let omitted = (!omitted.is_empty()).then(|| omitted.join(", "));
    Ok(Figure { svg, omitted })
}

/// Runs the study of `req` (with the same validation and bounds as
/// `POST /v1/robustness`) and draws it. The figure needs every plant's end
/// point, so the study keeps its sample records whatever
/// `include_samples` says. The study runs the methods it is asked for, so
/// none is ever omitted.
fn render_study(req: &PlanRequest) -> Result<Figure, Error> {
    let mut req = req.clone();
    req.robustness
        .get_or_insert_with(RobustnessSpec::default)
        .include_samples = true;
    let report = crate::robustness::study(&req)?;
    let svg = robustness(&req, &report).map_err(PlotError::into_error)?;
    Ok(Figure { svg, omitted: None })
}

// ---------------------------------------------------------------------------
// Shared drawing machinery.

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

const FONT: &str = "sans-serif";

fn title_style() -> TextStyle<'static> {
    (FONT, 22).into_font().style(FontStyle::Bold).into()
}

fn label_style() -> TextStyle<'static> {
    (FONT, 15).into_font().into()
}

fn desc_style() -> TextStyle<'static> {
    (FONT, 17).into_font().into()
}

/// The title of one panel of a figure with several.
fn subtitle_style() -> TextStyle<'static> {
    (FONT, 18).into_font().into()
}

/// The figure's heading: `title`, and under it the request's parameters,
/// so a saved figure says what it shows.
fn heading<'a>(root: &Area<'a>, title: &str, c: &Comparison) -> Result<Area<'a>, PlotError> {
    let solver = c
        .shaped
        .as_ref()
        .map_or("(not planned)", |s| s.optimizer.solver.as_str());
    titled(
        root,
        title,
        &request_line(&c.request, solver),
        &c.omissions(),
    )
}

/// A generous advance of one 15 px sans-serif character [px], so that a
/// note wrapped to the figure's width fits in any common sans-serif font.
const NOTE_CHAR_PX: u32 = 7;

/// A title, a grey line under it, and red notes under that (what is
/// missing from the figure, and why), each wrapped to the figure's width:
/// SVG text does not wrap, and a planner's reason can run to a few hundred
/// characters.
fn titled<'a>(
    root: &Area<'a>,
    title: &str,
    line: &str,
    notes: &[String],
) -> Result<Area<'a>, PlotError> {
    let area = root.titled(title, title_style())?;
    let mut area = area.titled(line, (FONT, 15).into_font().color(&BLACK.mix(0.7)))?;
    let width = (root.dim_in_pixel().0 / NOTE_CHAR_PX).max(20) as usize;
    for note in notes {
        for part in wrap(note, width) {
            area = area.titled(&part, (FONT, 15).into_font().color(&RED))?;
        }
    }
    Ok(area)
}

/// `text` broken at spaces into lines of at most `width` characters (a
/// longer word keeps a line of its own).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// The request's parameters in one line: start, goal, `T`, `n`, the
/// tension bounds and the shaped method's solver.
fn request_line(r: &PlanRequest, solver: &str) -> String {
    let bound = |b: &musculoplan_api::Bound| match b {
        musculoplan_api::Bound::Scalar(v) => format!("{v} N"),
        musculoplan_api::Bound::PerMuscle(v) => {
            let each: Vec<String> = v.iter().map(|x| x.to_string()).collect();
            format!("({}) N for m1..m6", each.join(", "))
        }
    };
    format!(
        "x0 = [{}, {}] m → xf = [{}, {}] m · T = {} s · n = {} · v_min = {} · v_max = {} · shaped solver: {solver}",
        r.start[0],
        r.start[1],
        r.goal[0],
        r.goal[1],
        r.arrival_time,
        r.samples,
        bound(&r.v_min),
        bound(&r.v_max),
    )
}

/// Draws a whole document of `size` pixels with `body` and returns it.
fn document(
    size: (u32, u32),
    body: impl FnOnce(&Area<'_>) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE)?;
        body(&root)?;
        root.present()?;
    }
    Ok(buf)
}

/// Margin and label-area sizes of one chart [px].
#[derive(Debug, Clone, Copy)]
struct Frame {
    margin: u32,
    /// Height of the x-label area (below the plot).
    x_labels: u32,
    /// Width of the y-label area (left of the plot).
    y_labels: u32,
    /// Extra room right of the plot (for a legend outside it).
    right: u32,
}

impl Frame {
    const STANDARD: Frame = Frame {
        margin: 12,
        x_labels: 48,
        y_labels: 70,
        right: 0,
    };

    /// The pixel span of the plotting area inside `dims` — plotters'
    /// ChartBuilder arithmetic: margins, then label areas, and a pixel range
    /// one short of the area at each end.
    fn plot_span(&self, dims: (u32, u32)) -> (f64, f64) {
        let w = dims
            .0
            .saturating_sub(2 * self.margin + self.right + self.y_labels + 1)
            .max(1);
        let h = dims
            .1
            .saturating_sub(2 * self.margin + self.x_labels + 1)
            .max(1);
        (w as f64, h as f64)
    }

    fn builder<'a, 'b>(&self, area: &'a Area<'b>) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
        let mut b = ChartBuilder::on(area);
        b.margin(self.margin)
            .margin_right(self.margin + self.right)
            .x_label_area_size(self.x_labels)
            .y_label_area_size(self.y_labels);
        b
    }
}

/// A chart whose two axes are numbers, as every figure here draws them.
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The axes of `chart` with their descriptions (units in brackets) and a
/// faint grid at the labelled ticks only.
fn draw_grid(chart: &mut Chart<'_, '_>, x_desc: &str, y_desc: &str) -> Result<(), PlotError> {
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(label_style())
        .axis_desc_style(desc_style())
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(TRANSPARENT)
        .draw()?;
    Ok(())
}

/// The x and y spans of `seed` and `rest`.
fn bounds(seed: (f64, f64), rest: impl IntoIterator<Item = (f64, f64)>) -> (Span, Span) {
    let one = |v: f64| Span { lo: v, hi: v };
    rest.into_iter()
        .fold((one(seed.0), one(seed.1)), |(x, y), p| {
            (x.union(one(p.0)), y.union(one(p.1)))
        })
}

/// A closed interval of data values.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Span {
    lo: f64,
    hi: f64,
}

impl Span {
    fn of(values: impl IntoIterator<Item = f64>) -> Option<Span> {
        values.into_iter().fold(None, |acc, v| match acc {
            None => Some(Span { lo: v, hi: v }),
            Some(s) => Some(Span {
                lo: s.lo.min(v),
                hi: s.hi.max(v),
            }),
        })
    }

    fn union(self, o: Span) -> Span {
        Span {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    fn width(self) -> f64 {
        self.hi - self.lo
    }

    /// Widened by `frac` of its width on each side, and to at least
    /// `min_width` (a flat series still gets an axis).
    fn padded(self, frac: f64, min_width: f64) -> Span {
        let w = self.width().max(min_width);
        let mid = 0.5 * (self.lo + self.hi);
        let half = 0.5 * w * (1.0 + 2.0 * frac);
        Span {
            lo: mid - half,
            hi: mid + half,
        }
    }

    fn range(self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// Widens the narrower of `x` and `y` (about its centre) so one metre is the
/// same number of pixels along both axes of a plotting area of `span` pixels.
fn equal_aspect(x: Span, y: Span, span: (f64, f64)) -> (Span, Span) {
    let per_px = (x.width() / span.0).max(y.width() / span.1);
    let grow = |s: Span, px: f64| {
        let mid = 0.5 * (s.lo + s.hi);
        Span {
            lo: mid - 0.5 * per_px * px,
            hi: mid + 0.5 * per_px * px,
        }
    };
    (grow(x, span.0), grow(y, span.1))
}

/// Checks that a series is non-empty and finite.
fn check_finite(
    method: &'static str,
    what: &'static str,
    points: &[[f64; 2]],
) -> Result<(), PlotError> {
    if points.is_empty() {
        return Err(PlotError::BadData {
            method,
            what,
            reason: "it is empty".to_string(),
        });
    }
    match points
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        Some(i) => Err(PlotError::BadData {
            method,
            what,
            reason: format!("sample {i} is not finite"),
        }),
        None => Ok(()),
    }
}

/// The simulated end-point trace of one response, checked.
fn simulation<'r>(
    method: &'static str,
    r: &'r PlanResponse,
) -> Result<&'r musculoplan_api::SimulationReport, PlotError> {
    let sim = r
        .simulation
        .as_ref()
        .ok_or(PlotError::MissingSimulation { method })?;
    check_finite(method, "simulation.x", &sim.x)?;
    if sim.t.len() != sim.x.len() || sim.t.iter().any(|t| !t.is_finite()) {
        return Err(PlotError::BadData {
            method,
            what: "simulation.t",
            reason: format!(
                "{} times for {} positions, or a non-finite time",
                sim.t.len(),
                sim.x.len()
            ),
        });
    }
    Ok(sim)
}

/// Formats a length in millimetres for legends.
fn mm(metres: f64) -> String {
    format!("{:.0} mm", metres * 1e3)
}

#[cfg(test)]
mod tests {
    use super::wrap;

    #[test]
    fn notes_wrap_at_spaces_and_keep_long_words_whole() {
        assert_eq!(
            wrap("tracking method not shown: the default step", 18),
            ["tracking method", "not shown: the", "default step"]
        );
        assert_eq!(
            wrap("a arrival_time_is_long b", 5),
            ["a", "arrival_time_is_long", "b"]
        );
        assert_eq!(wrap("  ", 10), Vec::<String>::new());
        // Counted in characters, not bytes.
        assert_eq!(wrap("θ2 > 0 ok", 6), ["θ2 > 0", "ok"]);
    }
}
