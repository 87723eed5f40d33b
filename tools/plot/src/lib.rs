//! SVG plots of claploc data, drawn with `plotters`.
//!
//! Three kinds of picture, each returned as SVG text (write it with
//! [`write_svg`]):
//!
//! * [`field_plot`]: the field's lines and landmarks with any number of
//!   tracks (polylines) and dot sets in the field frame; the building block.
//! * [`trajectory_with_detections`]: a scenario's true trajectory with its
//!   detections mapped into the field frame with the true pose.
//! * [`estimate_vs_truth`]: estimated trajectories against the truth.
//! * [`line_chart`]: metric against a parameter (e.g. error against the
//!   outlier ratio), one line per method.
#![warn(missing_docs)]

use claploc_geometry::Pose;
use plotters::coord::Shift;
use plotters::prelude::*;
use rt_config::FieldDimensions;
use scenario::{Scenario, TimedPose};
use shared_types::Label;
use std::fmt;
use std::path::Path;

/// An RGB colour.
pub type Rgb = (u8, u8, u8);

/// A palette that stays readable on white and on the field's green.
pub const PALETTE: [Rgb; 6] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 44, 44),
    (255, 127, 14),
    (148, 103, 189),
    (23, 190, 207),
];

/// Why a plot could not be drawn or saved.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotError(pub String);

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "plot: {}", self.0)
    }
}

impl std::error::Error for PlotError {}

fn err<E: fmt::Display>(e: E) -> PlotError {
    PlotError(e.to_string())
}

/// A named polyline, field frame, m.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// The points, in order.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: Rgb,
}

/// A named set of dots, field frame, m.
#[derive(Debug, Clone, PartialEq)]
pub struct Dots {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: Rgb,
    /// Radius, px.
    pub radius: u32,
}

/// One line of a [`line_chart`].
#[derive(Debug, Clone, PartialEq)]
pub struct LineSeries {
    /// Legend text.
    pub label: String,
    /// (x, y) points, drawn in order with a marker at each.
    pub points: Vec<(f64, f64)>,
}

fn color(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Writes SVG text to a file.
pub fn write_svg(path: &Path, svg: &str) -> Result<(), PlotError> {
    std::fs::write(path, svg)
        .map_err(|e| PlotError(format!("cannot write {}: {e}", path.display())))
}

const PX_PER_M: f64 = 55.0;

/// The field with its lines, landmarks, `tracks` and `dots`.
pub fn field_plot(
    field: &FieldDimensions,
    title: &str,
    tracks: &[Track],
    dots: &[Dots],
) -> Result<String, PlotError> {
    let (hx, hy) = (
        field.length / 2.0 + field.border,
        field.width / 2.0 + field.border,
    );
    let w = (2.0 * hx * PX_PER_M) as u32 + 60;
    let h = (2.0 * hy * PX_PER_M) as u32 + 90;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw_field_chart(&root, field, title, hx, hy, tracks, dots)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

fn draw_field_chart(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    field: &FieldDimensions,
    title: &str,
    hx: f64,
    hy: f64,
    tracks: &[Track],
    dots: &[Dots],
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(25)
        .y_label_area_size(40)
        .build_cartesian_2d(-hx..hx, -hy..hy)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(-hx, -hy), (hx, hy)],
            RGBColor(200, 230, 200).filled(),
        )))
        .map_err(err)?;
    let line = WHITE.stroke_width(2);
    for seg in field.line_paths() {
        chart
            .draw_series(std::iter::once(PathElement::new(seg, line)))
            .map_err(err)?;
    }
    let map = field.landmark_map();
    chart
        .draw_series(
            map.landmarks
                .iter()
                .map(|l| Cross::new((l.x, l.y), 4, RGBColor(90, 90, 90).stroke_width(1))),
        )
        .map_err(err)?;
    for d in dots {
        let c = color(d.color);
        let r = d.radius;
        let s = chart
            .draw_series(
                d.points
                    .iter()
                    // points off the chart are dropped (the SVG backend does not clip)
                    .filter(|p| p.0.abs() <= hx && p.1.abs() <= hy)
                    .map(move |p| Circle::new(*p, r, c.mix(0.6).filled())),
            )
            .map_err(err)?;
        if !d.label.is_empty() {
            s.label(d.label.clone())
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
        }
    }
    for t in tracks {
        let c = color(t.color);
        let mut pieces = split_at_jumps(&t.points).into_iter();
        let first = pieces.next().unwrap_or_default();
        for piece in pieces {
            chart
                .draw_series(std::iter::once(PathElement::new(piece, c.stroke_width(2))))
                .map_err(err)?;
        }
        let s = chart
            .draw_series(plotters::series::LineSeries::new(first, c.stroke_width(2)))
            .map_err(err)?;
        if !t.label.is_empty() {
            s.label(t.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
            });
        }
    }
    if tracks.iter().any(|t| !t.label.is_empty()) || dots.iter().any(|d| !d.label.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Consecutive track points farther apart than this are not joined (a
/// kidnap, a localizer's jump), m.
pub const TRACK_BREAK: f64 = 0.5;

/// A track cut into pieces wherever consecutive points are more than [`TRACK_BREAK`] apart.
fn split_at_jumps(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for &p in points {
        match prev {
            Some(q) if (p.0 - q.0).hypot(p.1 - q.1) <= TRACK_BREAK => {
                if let Some(last) = out.last_mut() {
                    last.push(p);
                }
            }
            _ => out.push(vec![p]),
        }
        prev = Some(p);
    }
    out
}

/// The truth pose at `t`, linearly interpolated (heading along the shorter arc).
fn truth_at(truth: &[TimedPose], t: f64) -> Option<Pose> {
    let i = truth.partition_point(|p| p.t <= t);
    match (i.checked_sub(1).map(|j| &truth[j]), truth.get(i)) {
        (Some(a), Some(b)) if b.t > a.t => {
            let u = (t - a.t) / (b.t - a.t);
            Some(Pose::new(
                a.pose.x + u * (b.pose.x - a.pose.x),
                a.pose.y + u * (b.pose.y - a.pose.y),
                a.pose.theta + u * claploc_geometry::angle_diff(b.pose.theta, a.pose.theta),
            ))
        }
        (Some(a), _) => Some(a.pose),
        (None, Some(b)) => Some(b.pose),
        (None, None) => None,
    }
}

fn label_color(l: Label) -> Rgb {
    match l {
        Label::L => (31, 119, 180),
        Label::T => (214, 39, 40),
        Label::X => (255, 127, 14),
        Label::G => (148, 103, 189),
    }
}

/// A scenario's true trajectory and the detections of every
/// `frame_every`-th camera frame, mapped into the field frame with the true
/// pose (coloured by label). Needs truth records.
pub fn trajectory_with_detections(
    scenario: &Scenario,
    title: &str,
    frame_every: usize,
) -> Result<String, PlotError> {
    if scenario.truth.is_empty() {
        return Err(PlotError("the scenario has no truth records".into()));
    }
    let mut by_label: Vec<Dots> = Label::ALL
        .iter()
        .map(|l| Dots {
            label: format!("detections {}", l.name()),
            points: Vec::new(),
            color: label_color(*l),
            radius: 2,
        })
        .collect();
    for frame in scenario.landmarks.iter().step_by(frame_every.max(1)) {
        let Some(pose) = truth_at(&scenario.truth, frame.t) else {
            continue;
        };
        for o in &frame.observations {
            let p = pose.transform_point([o.x, o.y]);
            by_label[o.label as usize].points.push((p[0], p[1]));
        }
    }
    by_label.retain(|d| !d.points.is_empty());
    let track = Track {
        label: "truth".into(),
        points: scenario
            .truth
            .iter()
            .map(|p| (p.pose.x, p.pose.y))
            .collect(),
        color: (20, 20, 20),
    };
    field_plot(&scenario.header.field, title, &[track], &by_label)
}

/// Estimated trajectories against the truth, on the field.
pub fn estimate_vs_truth(
    field: &FieldDimensions,
    title: &str,
    truth: &[TimedPose],
    estimates: &[(&str, &[TimedPose])],
) -> Result<String, PlotError> {
    let mut tracks = vec![Track {
        label: "truth".into(),
        points: truth.iter().map(|p| (p.pose.x, p.pose.y)).collect(),
        color: PALETTE[1],
    }];
    for (i, (name, poses)) in estimates.iter().enumerate() {
        let c = [PALETTE[0], PALETTE[2], PALETTE[3], PALETTE[4], PALETTE[5]][i % 5];
        tracks.push(Track {
            label: (*name).to_string(),
            points: poses.iter().map(|p| (p.pose.x, p.pose.y)).collect(),
            color: c,
        });
    }
    field_plot(field, title, &tracks, &[])
}

/// A line chart: one line with markers per series, axes fitted to the data.
pub fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[LineSeries],
) -> Result<String, PlotError> {
    let all = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, f64::NEG_INFINITY);
    for &(x, y) in all {
        if !(x.is_finite() && y.is_finite()) {
            return Err(PlotError(format!("non-finite point ({x}, {y})")));
        }
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return Err(PlotError("no points to plot".into()));
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(x0..x1, (y0 - pad).min(0.0)..y1 + pad)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()
            .map_err(err)?;
        for (i, s) in series.iter().enumerate() {
            let c = color(PALETTE[i % PALETTE.len()]);
            chart
                .draw_series(plotters::series::LineSeries::new(
                    s.points.iter().copied(),
                    c.stroke_width(2),
                ))
                .map_err(err)?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart
                .draw_series(s.points.iter().map(|p| Circle::new(*p, 3, c.filled())))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::{Header, LandmarkRecord, Observation};

    fn scenario() -> Scenario {
        let mut s = Scenario::new(Header::for_preset("adult-size", None, "").unwrap());
        for i in 0..=10 {
            let t = f64::from(i) * 0.1;
            s.truth.push(TimedPose {
                t,
                pose: Pose::new(4.0 + t, -3.0, 0.0),
            });
        }
        s.landmarks.push(LandmarkRecord {
            t: 0.55,
            observations: vec![Observation {
                label: Label::L,
                x: 2.0,
                y: 0.0,
                confidence: None,
            }],
        });
        s
    }

    #[test]
    fn detections_are_placed_with_the_interpolated_truth() {
        let s = scenario();
        let p = truth_at(&s.truth, 0.55).unwrap();
        assert!((p.x - 4.55).abs() < 1e-12 && (p.y + 3.0).abs() < 1e-12);
        let svg = trajectory_with_detections(&s, "box", 1).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("detections L"),
            "{}",
            &svg[..200]
        );
        assert!(svg.contains("truth"));
    }

    #[test]
    fn tracks_break_at_jumps() {
        let pieces = split_at_jumps(&[(0.0, 0.0), (0.1, 0.0), (3.0, 0.0), (3.1, 0.0)]);
        assert_eq!(
            pieces,
            vec![vec![(0.0, 0.0), (0.1, 0.0)], vec![(3.0, 0.0), (3.1, 0.0)]]
        );
        assert!(split_at_jumps(&[]).is_empty());
    }

    #[test]
    fn no_truth_is_an_error() {
        let mut s = scenario();
        s.truth.clear();
        assert!(trajectory_with_detections(&s, "t", 1).is_err());
    }

    #[test]
    fn line_chart_lists_every_series_and_rejects_bad_points() {
        let series = vec![
            LineSeries {
                label: "clap".into(),
                points: vec![(0.2, 0.1), (0.6, 0.12), (1.2, 0.15)],
            },
            LineSeries {
                label: "amcl".into(),
                points: vec![(0.2, 0.2), (0.6, 0.5), (1.2, 0.9)],
            },
        ];
        let svg = line_chart("error vs outliers", "outlier ratio", "MAE (m)", &series).unwrap();
        assert!(svg.contains("clap") && svg.contains("amcl") && svg.contains("outlier ratio"));
        let bad = vec![LineSeries {
            label: "x".into(),
            points: vec![(0.0, f64::NAN)],
        }];
        assert!(line_chart("t", "x", "y", &bad).is_err());
        assert!(line_chart("t", "x", "y", &[]).is_err());
    }

    #[test]
    fn estimate_vs_truth_draws_each_estimate() {
        let s = scenario();
        let est: Vec<TimedPose> = s
            .truth
            .iter()
            .map(|p| TimedPose {
                t: p.t,
                pose: Pose::new(p.pose.x, p.pose.y + 0.1, 0.0),
            })
            .collect();
        let svg = estimate_vs_truth(&s.header.field, "t", &s.truth, &[("clap", &est)]).unwrap();
        assert!(svg.contains("clap") && svg.contains("truth"));
    }
}
