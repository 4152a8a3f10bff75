//! Figures of the experiment (plotters), each written as PNG and SVG: the
//! velocity components over time and the x–y trajectory with the scene, as
//! the paper's Figs. 8–11, and the window-length trade-off curve.
//!
//! Text is drawn with plotters' `ab_glyph` renderer and the DejaVu Sans font
//! embedded by the `dejavu` crate (registered once as `sans-serif`), so no
//! system font is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use intent_core::Vec2;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::experiment::CurvePoint;
use crate::operator::{CLASS_NAMES, NUM_CLASSES};
use crate::scene::Scene;

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
#[error("figure {path}: {message}")]
pub struct PlotError {
    /// The file being written.
    pub path: String,
    /// What plotters reported.
    pub message: String,
}

/// Font family every figure uses.
const FONT: &str = "sans-serif";

static FONT_ONCE: Once = Once::new();

fn register_font() {
    FONT_ONCE.call_once(|| {
        // The embedded TTF is valid; a failure would show up as
        // FontUnavailable when drawing text, which is reported there.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Colour of each decision in every figure: following, aligning, avoiding,
/// stopping, then `unknown` (index [`NUM_CLASSES`]) in grey. Index it with
/// [`decision_color`], which also gives grey for anything beyond.
pub const DECISION_COLORS: [RGBColor; NUM_CLASSES + 1] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(170, 170, 170),
];

/// The colour of decision or label `class` ([`DECISION_COLORS`]; grey, the
/// `unknown` colour, for an index past the classes).
pub fn decision_color(class: usize) -> RGBColor {
    DECISION_COLORS[class.min(NUM_CLASSES)]
}

/// A figure that can be drawn on any plotters backend.
pub trait Figure {
    /// Pixel size (width, height).
    fn size(&self) -> (u32, u32);
    /// Draws the figure.
    ///
    /// # Errors
    /// The backend's message.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Writes `figure` as `<dir>/<stem>.png` and `<dir>/<stem>.svg`; returns
/// both paths.
///
/// # Errors
/// [`PlotError`] naming the file.
pub fn save<F: Figure>(figure: &F, dir: &Path, stem: &str) -> Result<[PathBuf; 2], PlotError> {
    register_font();
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    let err = |p: &Path| {
        let path = p.display().to_string();
        move |message: String| PlotError { path, message }
    };
    {
        let root = BitMapBackend::new(&png, figure.size()).into_drawing_area();
        figure.draw(&root).map_err(err(&png))?;
        root.present().map_err(|e| err(&png)(e.to_string()))?;
    }
    {
        let root = SVGBackend::new(&svg, figure.size()).into_drawing_area();
        figure.draw(&root).map_err(err(&svg))?;
        root.present().map_err(|e| err(&svg)(e.to_string()))?;
    }
    Ok([png, svg])
}

fn s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Velocity components over time (paper Figs. 8 and 10), with the
/// ground-truth label (and optionally the recogniser's decision) as colour
/// strips under the curves.
#[derive(Clone, Debug)]
pub struct VelocityFigure {
    /// Title.
    pub title: String,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// v_p per sample, m/s.
    pub parallel: Vec<f64>,
    /// v_o per sample, m/s.
    pub orthogonal: Vec<f64>,
    /// Ground-truth class per sample.
    pub labels: Vec<usize>,
    /// Recogniser decision per sample, if shown.
    pub decisions: Option<Vec<Option<usize>>>,
}

/// Adds the legend entry `name`, drawn as a swatch of `style`, with no data.
fn legend_swatch<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    name: &str,
    style: ShapeStyle,
) -> Result<(), String> {
    chart
        .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
        .map_err(s)?
        .label(name)
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], style));
    Ok(())
}

/// Contiguous runs of one class: (start time, end time, class).
fn runs(t: &[f64], classes: &[Option<usize>]) -> Vec<(f64, f64, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < classes.len().min(t.len()) {
        let c = classes[i];
        let mut j = i + 1;
        while j < classes.len().min(t.len()) && classes[j] == c {
            j += 1;
        }
        let end = t.get(j).copied().unwrap_or(t[j - 1]);
        if let Some(c) = c {
            out.push((t[i], end, c));
        }
        i = j;
    }
    out
}

impl Figure for VelocityFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 520)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(s)?;
        let t_max = self.t.last().copied().unwrap_or(1.0).max(1e-3);
        let mm = |v: &[f64]| v.iter().map(|x| x * 1e3).collect::<Vec<f64>>();
        let (p, o) = (mm(&self.parallel), mm(&self.orthogonal));
        let lo = p.iter().chain(&o).copied().fold(0.0, f64::min);
        let hi = p.iter().chain(&o).copied().fold(0.0, f64::max);
        let pad = 0.05 * (hi - lo).max(1.0);
        let strips = if self.decisions.is_some() { 2.0 } else { 1.0 };
        let strip_h = 0.06 * (hi - lo + 2.0 * pad);
        let bottom = lo - pad - strips * strip_h * 1.2;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT, 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, bottom..hi + pad)
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("velocity (mm/s)")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(s)?;
        let strip = |row: f64| {
            let top = lo - pad - row * strip_h * 1.2;
            (top - strip_h, top)
        };
        let labels: Vec<Option<usize>> = self.labels.iter().map(|&l| Some(l)).collect();
        let mut rows = vec![("label", labels)];
        if let Some(d) = &self.decisions {
            rows.push(("decision", d.clone()));
        }
        for (row, (_, classes)) in rows.iter().enumerate() {
            let (y0, y1) = strip(row as f64);
            chart
                .draw_series(runs(&self.t, classes).into_iter().map(|(a, b, c)| {
                    Rectangle::new([(a, y0), (b, y1)], decision_color(c).filled())
                }))
                .map_err(s)?;
        }
        for (name, data, color) in [("v_p (along)", &p, BLUE), ("v_o (across)", &o, RED)] {
            chart
                .draw_series(LineSeries::new(
                    self.t.iter().copied().zip(data.iter().copied()),
                    color.stroke_width(1),
                ))
                .map_err(s)?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        let any_unknown = self
            .decisions
            .iter()
            .flatten()
            .any(|d| d.is_some_and(|c| c >= NUM_CLASSES));
        let legend = CLASS_NAMES
            .iter()
            .chain(any_unknown.then_some(&crate::unknown::UNKNOWN_NAME));
        for (c, name) in legend.enumerate() {
            legend_swatch(&mut chart, name, decision_color(c).filled())?;
        }
        series_legend(&mut chart, 14, SeriesLabelPosition::UpperRight)?;
        let note = if self.decisions.is_some() {
            "strips: ground-truth label (upper), recogniser decision (lower)"
        } else {
            "strip: ground-truth label"
        };
        root.draw(&Text::new(note, (80, 500), (FONT, 13).into_font()))
            .map_err(s)?;
        Ok(())
    }
}

/// The x–y trajectory with the scene (paper Figs. 9 and 11).
#[derive(Clone, Debug)]
pub struct TrajectoryFigure {
    /// Title.
    pub title: String,
    /// The scene.
    pub scene: Scene,
    /// End-effector positions, m.
    pub positions: Vec<Vec2>,
    /// Clearance beyond contact left out of the path error around each
    /// obstacle (drawn dashed; [`crate::trial::TrialConfig::exclusion_radius`]), m.
    pub path_error_margin: f64,
}

fn circle(c: Vec2, r: f64) -> Vec<(f64, f64)> {
    (0..=72)
        .map(|i| {
            let a = i as f64 / 72.0 * std::f64::consts::TAU;
            ((c.x + r * a.cos()) * 1e3, (c.y + r * a.sin()) * 1e3)
        })
        .collect()
}

impl Figure for TrajectoryFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(s)?;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT, 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-110.0..110.0, -25.0..85.0)
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("x (mm)")
            .y_desc("y (mm)")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(s)?;
        draw_nominal_path(&mut chart, &self.scene)?;
        draw_goals(&mut chart, &self.scene)?;
        draw_obstacles(&mut chart, &self.scene, self.path_error_margin)?;
        chart
            .draw_series(LineSeries::new(
                self.positions.iter().map(|p| (p.x * 1e3, p.y * 1e3)),
                BLUE.stroke_width(1),
            ))
            .map_err(s)?
            .label("end-effector")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        series_legend(&mut chart, 14, SeriesLabelPosition::LowerRight)?;
        Ok(())
    }
}

/// The scene's nominal path, in grey, with its legend entry.
fn draw_nominal_path<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    scene: &Scene,
) -> Result<(), String> {
    let path: Vec<(f64, f64)> = scene
        .nominal_path()
        .iter()
        .map(|p| (p.x * 1e3, p.y * 1e3))
        .collect();
    chart
        .draw_series(std::iter::once(PathElement::new(
            path,
            RGBColor(150, 150, 150).stroke_width(2),
        )))
        .map_err(s)?
        .label("nominal path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(150, 150, 150)));
    Ok(())
}

/// The scene's targets (green, with their legend entry) and home zone.
fn draw_goals<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    scene: &Scene,
) -> Result<(), String> {
    let green = RGBColor(44, 160, 44);
    chart
        .draw_series(
            scene
                .targets
                .iter()
                .map(|t| Polygon::new(circle(t.center, t.radius), green.mix(0.35).filled())),
        )
        .map_err(s)?
        .label("object / destination")
        .legend(move |(x, y)| {
            Rectangle::new([(x, y - 5), (x + 20, y + 5)], green.mix(0.35).filled())
        });
    chart
        .draw_series(std::iter::once(Polygon::new(
            circle(scene.origin, scene.home_radius),
            BLACK.mix(0.12).filled(),
        )))
        .map_err(s)?;
    Ok(())
}

/// The scene's obstacles (red) and, dashed, the clearance `margin` (m)
/// beyond contact that the path error leaves out, with their legend entry.
fn draw_obstacles<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    scene: &Scene,
    margin: f64,
) -> Result<(), String> {
    for o in &scene.obstacles {
        chart
            .draw_series(std::iter::once(Polygon::new(
                circle(o.center, o.radius),
                RED.mix(0.35).filled(),
            )))
            .map_err(s)?;
        chart
            .draw_series(DashedLineSeries::new(
                circle(o.center, o.radius + scene.end_effector_radius + margin),
                4,
                4,
                RED.mix(0.6).stroke_width(1),
            ))
            .map_err(s)?;
    }
    legend_swatch(
        chart,
        "obstacle (dashed: field radius)",
        RED.mix(0.35).filled(),
    )
}

/// Recognition accuracy and decision latency over the window length W.
#[derive(Clone, Debug)]
pub struct CurveFigure {
    /// Title.
    pub title: String,
    /// The curve's points, in W order.
    pub points: Vec<CurvePoint>,
}

impl Figure for CurveFigure {
    fn size(&self) -> (u32, u32) {
        (1100, 480)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(s)?;
        let root = root.titled(&self.title, (FONT, 22)).map_err(s)?;
        let (left, right) = root.split_horizontally(550);
        let w_max = self
            .points
            .iter()
            .map(|p| p.frames as f64)
            .fold(1.0, f64::max)
            + 1.0;
        let mut acc = ChartBuilder::on(&left)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..w_max, 0.0..100.0)
            .map_err(s)?;
        acc.configure_mesh()
            .x_desc("window W (frames of 80 ms hop)")
            .y_desc("accuracy (%)")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(s)?;
        let acc_series: [(&str, CurveValue, RGBColor); 2] = [
            ("held-out windows", |p| 100.0 * p.window_accuracy, BLUE),
            ("online, whole trials", |p| 100.0 * p.online_accuracy, RED),
        ];
        draw_curve_series(
            &mut acc,
            &self.points,
            acc_series,
            SeriesLabelPosition::LowerRight,
        )?;
        let l_max = self
            .points
            .iter()
            .map(|p| p.latency_ms.p90)
            .fold(100.0, f64::max)
            * 1.1;
        let mut lat = ChartBuilder::on(&right)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..w_max, 0.0..l_max)
            .map_err(s)?;
        lat.configure_mesh()
            .x_desc("window W (frames)")
            .y_desc("decision latency (ms)")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(s)?;
        let lat_series: [(&str, CurveValue, RGBColor); 2] = [
            ("median", |p| p.latency_ms.median, BLUE),
            ("90th percentile", |p| p.latency_ms.p90, RED),
        ];
        draw_curve_series(
            &mut lat,
            &self.points,
            lat_series,
            SeriesLabelPosition::UpperLeft,
        )
    }
}

/// The legend of a chart's labelled series at `position`, in a font of
/// `size` px on a light box.
fn series_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    size: u32,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .label_font((FONT, size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(s)
}

/// A value of a curve point, for one series of the window-length curve.
type CurveValue = fn(&CurvePoint) -> f64;

/// Series of the window-length curve (name, value, colour) as lines with
/// markers over W, with their legend at `legend`.
fn draw_curve_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &[CurvePoint],
    series: [(&str, CurveValue, RGBColor); 2],
    legend: SeriesLabelPosition,
) -> Result<(), String> {
    for (name, get, color) in series {
        let pts: Vec<(f64, f64)> = points.iter().map(|p| (p.frames as f64, get(p))).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(s)?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        chart
            .draw_series(pts.into_iter().map(|q| Circle::new(q, 4, color.filled())))
            .map_err(s)?;
    }
    series_legend(chart, 14, legend)
}

/// Writes the figures of an experiment into `dir`: `fig8_velocity_unassisted`,
/// `fig9_trajectory_unassisted`, `fig10_velocity_assisted`,
/// `fig11_trajectory_assisted` and `latency_accuracy`, each `.png` and
/// `.svg`. Returns the paths written.
///
/// # Errors
/// [`PlotError`] for the first figure that fails.
pub fn write_experiment_figures(
    output: &crate::experiment::ExperimentOutput,
    scene: &Scene,
    trial_config: &crate::trial::TrialConfig,
    dir: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    let ex = &output.examples;
    let subject = ex.subject + 1;
    let mut written = Vec::new();
    for (trial, log, assisted) in [
        (&ex.unassisted, &ex.unassisted_log, false),
        (&ex.assisted, &ex.assisted_log, true),
    ] {
        let (parallel, orthogonal) = trial.trace.velocity_components();
        let (which, fig_v, fig_t) = if assisted {
            (
                "with assistance",
                "fig10_velocity_assisted",
                "fig11_trajectory_assisted",
            )
        } else {
            (
                "without assistance",
                "fig8_velocity_unassisted",
                "fig9_trajectory_unassisted",
            )
        };
        let velocity = VelocityFigure {
            title: format!("Velocity components {which} (synthetic subject {subject})"),
            t: trial.trace.samples.iter().map(|s| s.t).collect(),
            parallel,
            orthogonal,
            labels: trial.trace.sample_labels(),
            decisions: Some(log.iter().map(|r| r.decision).collect()),
        };
        written.extend(save(&velocity, dir, fig_v)?);
        let positions = if trial.trace.steps.is_empty() {
            trial.trace.samples.iter().map(|s| s.position).collect()
        } else {
            trial.trace.steps.iter().map(|s| s.position).collect()
        };
        let trajectory = TrajectoryFigure {
            title: format!("Trajectory {which} (synthetic subject {subject})"),
            scene: scene.clone(),
            positions,
            path_error_margin: trial_config.path_error_margin,
        };
        written.extend(save(&trajectory, dir, fig_t)?);
    }
    let curve = CurveFigure {
        title: "Window length W: recognition accuracy vs decision latency".into(),
        points: output.summary.window_curve.clone(),
    };
    written.extend(save(&curve, dir, "latency_accuracy")?);
    Ok(written)
}

/// Height of a [`TimelineFigure`]'s upper panel (posteriors and strips), px.
const UPPER_PANEL_PX: u32 = 500;

/// Most points a [`TimelineFigure`] series is drawn with; longer series
/// are thinned to every k-th sample so that an hour-long replay still
/// gives a file a browser opens.
pub const TIMELINE_MAX_POINTS: usize = 4000;

/// One replayed trial's confidence over time: the posterior per class as
/// stacked bands, the decision (and the label, if known) as colour strips
/// with `unknown` in grey, and, for a model with an unknown rule, the
/// rule's statistic against its threshold in a lower panel.
#[derive(Clone, Debug)]
pub struct TimelineFigure {
    /// Title.
    pub title: String,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Posterior per class per sample (all zero before the first scoring).
    pub posteriors: Vec<[f64; NUM_CLASSES]>,
    /// Decision per sample: a class, [`NUM_CLASSES`] for `unknown`, or none.
    pub decisions: Vec<Option<usize>>,
    /// Ground-truth label per sample (a class or none), if known.
    pub labels: Option<Vec<Option<usize>>>,
    /// The unknown rule's statistic per sample (NaN before the first
    /// scoring), its name and its threshold, for a model with a rule.
    pub unknown: Option<UnknownTrace>,
}

/// The lower panel of a [`TimelineFigure`].
#[derive(Clone, Debug)]
pub struct UnknownTrace {
    /// Name of the statistic, for the legend (e.g. "posterior margin").
    pub statistic_name: String,
    /// Its unit, for the axis ("nats per frame", or "share").
    pub unit: String,
    /// Value per sample (NaN: not yet scored).
    pub values: Vec<f64>,
    /// Windows below it are `unknown` (the statistic's unit).
    pub threshold: f64,
}

/// Every k-th index so that at most [`TIMELINE_MAX_POINTS`] remain, the
/// last sample kept.
fn thinned(n: usize) -> Vec<usize> {
    let step = n.div_ceil(TIMELINE_MAX_POINTS).max(1);
    let mut idx: Vec<usize> = (0..n).step_by(step).collect();
    if n > 0 && idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

impl TimelineFigure {
    /// The upper panel: the posteriors as stacked bands, the decision (and
    /// label) strips, the legend and the note, over the samples `idx` of
    /// times `t` (s) up to `t_max`.
    fn draw_upper<DB: DrawingBackend>(
        &self,
        upper: &DrawingArea<DB, Shift>,
        (t, idx): (&[f64], &[usize]),
        t_max: f64,
    ) -> Result<(), String> {
        let n = t.len();
        let strip_h = 0.1;
        let rows: Vec<(&str, &[Option<usize>])> =
            std::iter::once(("decision", &self.decisions[..n]))
                .chain(
                    self.labels
                        .as_deref()
                        .map(|l| ("label", &l[..l.len().min(n)])),
                )
                .collect();
        let bottom = -(rows.len() as f64) * strip_h * 1.3 - 0.02;
        let mut chart = ChartBuilder::on(upper)
            .caption(&self.title, (FONT, 22))
            .margin(12)
            .margin_bottom(30)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, bottom..1.0)
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("posterior")
            .y_label_formatter(&|v| {
                if *v < -1e-9 {
                    String::new()
                } else {
                    format!("{v:.1}")
                }
            })
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(s)?;
        self.draw_bands(&mut chart, t, idx)?;
        for (row, (_, classes)) in rows.iter().enumerate() {
            let top = -0.02 - row as f64 * strip_h * 1.3;
            chart
                .draw_series(runs(t, classes).into_iter().map(|(a, b, c)| {
                    let color = decision_color(c);
                    Rectangle::new([(a, top - strip_h), (b, top)], color.filled())
                }))
                .map_err(s)?;
        }
        legend_swatch(
            &mut chart,
            "decision unknown",
            DECISION_COLORS[NUM_CLASSES].filled(),
        )?;
        series_legend(&mut chart, 13, SeriesLabelPosition::UpperRight)?;
        self.draw_note(upper)
    }

    /// The note under the upper panel: what the strips show.
    fn draw_note<DB: DrawingBackend>(&self, upper: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let strips = if self.labels.is_some() {
            "strips: recogniser decision (upper), ground-truth label (lower); grey: unknown"
        } else {
            "strip: recogniser decision; grey: unknown"
        };
        let note = match self.unknown {
            Some(_) => strips.to_string(),
            None => format!("{strips} (the model has no unknown rule)"),
        };
        upper
            .draw(&Text::new(
                note.as_str(),
                (80, UPPER_PANEL_PX as i32 - 20),
                (FONT, 13).into_font(),
            ))
            .map_err(s)?;
        Ok(())
    }

    /// The posteriors as stacked bands: class c fills between the sum of
    /// the classes before it and that sum plus its own posterior.
    fn draw_bands<DB: DrawingBackend>(
        &self,
        chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
        t: &[f64],
        idx: &[usize],
    ) -> Result<(), String> {
        let cumulative = |i: usize, upto: usize| -> f64 { self.posteriors[i][..upto].iter().sum() };
        for (c, name) in CLASS_NAMES.iter().enumerate() {
            let color = DECISION_COLORS[c];
            let mut outline: Vec<(f64, f64)> =
                idx.iter().map(|&i| (t[i], cumulative(i, c + 1))).collect();
            outline.extend(idx.iter().rev().map(|&i| (t[i], cumulative(i, c))));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline,
                    color.mix(0.55).filled(),
                )))
                .map_err(s)?
                .label(format!("posterior {name}"))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], color.mix(0.55).filled())
                });
        }
        Ok(())
    }
}

impl Figure for TimelineFigure {
    fn size(&self) -> (u32, u32) {
        (1000, if self.unknown.is_some() { 750 } else { 500 })
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(s)?;
        let n = self
            .t
            .len()
            .min(self.posteriors.len())
            .min(self.decisions.len());
        let t = &self.t[..n];
        let t_max = t.last().copied().unwrap_or(1.0).max(1e-3);
        let idx = thinned(n);
        let (upper, lower) = match &self.unknown {
            Some(_) => {
                let (a, b) = root.split_vertically(UPPER_PANEL_PX);
                (a, Some(b))
            }
            None => (root.clone(), None),
        };
        self.draw_upper(&upper, (t, &idx), t_max)?;
        let (Some(trace), Some(lower)) = (&self.unknown, lower) else {
            return Ok(());
        };
        draw_unknown_panel(&lower, trace, (&t[..n], &idx), t_max)
    }
}

/// The lower panel of the timeline: the unknown rule's statistic against
/// its threshold, over the samples `idx` of times `t` (s) up to `t_max`.
fn draw_unknown_panel<DB: DrawingBackend>(
    lower: &DrawingArea<DB, Shift>,
    trace: &UnknownTrace,
    (t, idx): (&[f64], &[usize]),
    t_max: f64,
) -> Result<(), String> {
    let n = t.len();
    let values = &trace.values[..trace.values.len().min(n)];
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let lo = finite.clone().fold(trace.threshold, f64::min);
    let hi = finite.fold(trace.threshold, f64::max);
    let pad = 0.05 * (hi - lo).max(1e-3);
    let mut stat = ChartBuilder::on(lower)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_max, lo - pad..hi + pad)
        .map_err(s)?;
    stat.configure_mesh()
        .x_desc("time (s)")
        .y_desc(trace.unit.as_str())
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(s)?;
    // A NaN (no scoring yet, or a reset at a gap) breaks the line.
    let mut pieces: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &i in idx.iter().filter(|&&i| i < values.len()) {
        let open = pieces.last().is_some_and(|p| !p.is_empty());
        if values[i].is_finite() {
            if let Some(p) = pieces.last_mut() {
                p.push((t[i], values[i]));
            }
        } else if open {
            pieces.push(Vec::new());
        }
    }
    let line = RGBColor(31, 119, 180);
    for (k, piece) in pieces.into_iter().enumerate() {
        let series = stat
            .draw_series(LineSeries::new(piece, line.stroke_width(1)))
            .map_err(s)?;
        if k == 0 {
            series
                .label(format!("unknown statistic: {}", trace.statistic_name))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], line));
        }
    }
    stat.draw_series(DashedLineSeries::new(
        [(0.0, trace.threshold), (t_max, trace.threshold)],
        6,
        4,
        BLACK.stroke_width(1),
    ))
    .map_err(s)?
    .label(format!("threshold {:.4} (below: unknown)", trace.threshold))
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    series_legend(&mut stat, 13, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// Writes `figure` to `path`, as SVG or PNG by the extension (`.svg`,
/// `.png`; case-insensitive).
///
/// # Errors
/// [`PlotError`] naming the file, also for another extension.
pub fn save_to<F: Figure>(figure: &F, path: &Path) -> Result<(), PlotError> {
    register_font();
    let err = |message: String| PlotError {
        path: path.display().to_string(),
        message,
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, figure.size()).into_drawing_area();
            figure.draw(&root).map_err(err)?;
            root.present().map_err(|e| err(e.to_string()))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, figure.size()).into_drawing_area();
            figure.draw(&root).map_err(err)?;
            root.present().map_err(|e| err(e.to_string()))
        }
        _ => Err(err("the file name must end in .svg or .png".into())),
    }
}
