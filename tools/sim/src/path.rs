//! Planar paths of straight lines and circular arcs, by arc length.

use claploc_geometry::wrap_angle;

/// One piece of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Segment {
    Line {
        start: [f64; 2],
        heading: f64,
        length: f64,
    },
    Arc {
        centre: [f64; 2],
        radius: f64,
        /// Angle of the start point seen from the centre, rad.
        start_angle: f64,
        /// Signed turning angle (positive: left), rad.
        sweep: f64,
    },
}

impl Segment {
    fn length(&self) -> f64 {
        match *self {
            Segment::Line { length, .. } => length,
            Segment::Arc { radius, sweep, .. } => radius * sweep.abs(),
        }
    }

    /// Position, tangent heading and signed curvature at arc length `u` into the segment.
    fn eval(&self, u: f64) -> PathPoint {
        match *self {
            Segment::Line { start, heading, .. } => PathPoint {
                pos: [start[0] + u * heading.cos(), start[1] + u * heading.sin()],
                heading,
                curvature: 0.0,
            },
            Segment::Arc {
                centre,
                radius,
                start_angle,
                sweep,
            } => {
                let sign = sweep.signum();
                let a = start_angle + sign * u / radius;
                PathPoint {
                    pos: [centre[0] + radius * a.cos(), centre[1] + radius * a.sin()],
                    heading: a + sign * std::f64::consts::FRAC_PI_2,
                    curvature: sign / radius,
                }
            }
        }
    }
}

/// A point of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PathPoint {
    /// Position, m, field frame.
    pub pos: [f64; 2],
    /// Tangent heading, rad (not wrapped: continuous along the path).
    pub heading: f64,
    /// Signed curvature, 1/m (positive: turning left).
    pub curvature: f64,
}

/// A smooth planar path: a polyline whose corners are replaced by tangent arcs.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Path {
    segments: Vec<Segment>,
    /// Arc length at the start of each segment.
    starts: Vec<f64>,
    length: f64,
}

impl Path {
    /// The polyline through `points` with every interior corner rounded by an
    /// arc of `radius` (smaller where a leg is too short: the cut-back never
    /// exceeds half of either adjacent leg). Repeated points are dropped.
    /// Headings are made continuous (no 2 pi jumps along the path).
    pub fn rounded(points: &[[f64; 2]], radius: f64) -> Path {
        let mut pts: Vec<[f64; 2]> = Vec::with_capacity(points.len());
        for p in points {
            if pts
                .last()
                .is_none_or(|q: &[f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) > 1e-9)
            {
                pts.push(*p);
            }
        }
        let mut segments = Vec::new();
        if pts.len() < 2 {
            return Self::from_segments(segments);
        }
        let legs: Vec<(f64, f64)> = pts
            .windows(2)
            .map(|w| {
                let dx = w[1][0] - w[0][0];
                let dy = w[1][1] - w[0][1];
                (dy.atan2(dx), dx.hypot(dy))
            })
            .collect();
        // continuous headings
        let mut headings = Vec::with_capacity(legs.len());
        let mut h = legs[0].0;
        headings.push(h);
        for leg in &legs[1..] {
            h += wrap_angle(leg.0 - h);
            headings.push(h);
        }
        // cut-back at each interior corner
        let mut cut = vec![0.0; pts.len()];
        let mut radii = vec![0.0; pts.len()];
        for i in 1..pts.len() - 1 {
            let turn = headings[i] - headings[i - 1];
            if turn.abs() < 1e-9 {
                continue;
            }
            let t = (turn.abs() / 2.0).tan();
            let c = (radius * t).min(0.5 * legs[i - 1].1).min(0.5 * legs[i].1);
            cut[i] = c;
            radii[i] = c / t;
        }
        for i in 0..legs.len() {
            let (len, h) = (legs[i].1, headings[i]);
            let (c0, c1) = (cut[i], cut[i + 1]);
            let start = [pts[i][0] + c0 * h.cos(), pts[i][1] + c0 * h.sin()];
            let line_len = len - c0 - c1;
            if line_len > 1e-12 {
                segments.push(Segment::Line {
                    start,
                    heading: h,
                    length: line_len,
                });
            }
            if i + 1 < legs.len() && cut[i + 1] > 0.0 {
                let turn = headings[i + 1] - h;
                let sign = turn.signum();
                let r = radii[i + 1];
                let p = pts[i + 1];
                let t1 = [p[0] - c1 * h.cos(), p[1] - c1 * h.sin()];
                // centre on the side the path turns to
                let n = [-h.sin() * sign, h.cos() * sign];
                let centre = [t1[0] + r * n[0], t1[1] + r * n[1]];
                segments.push(Segment::Arc {
                    centre,
                    radius: r,
                    start_angle: (t1[1] - centre[1]).atan2(t1[0] - centre[0]),
                    sweep: turn,
                });
            }
        }
        Self::from_segments(segments)
    }

    fn from_segments(segments: Vec<Segment>) -> Path {
        let mut starts = Vec::with_capacity(segments.len());
        let mut s = 0.0;
        for seg in &segments {
            starts.push(s);
            s += seg.length();
        }
        Path {
            segments,
            starts,
            length: s,
        }
    }

    /// Total arc length, m.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The point at arc length `s` (clamped to the path).
    pub fn eval(&self, s: f64) -> PathPoint {
        if self.segments.is_empty() {
            return PathPoint {
                pos: [0.0, 0.0],
                heading: 0.0,
                curvature: 0.0,
            };
        }
        let s = s.clamp(0.0, self.length);
        let i = self.starts.partition_point(|&x| x <= s).saturating_sub(1);
        let seg = &self.segments[i];
        seg.eval((s - self.starts[i]).min(seg.length()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounded_square_is_continuous_and_tangent() {
        let p = Path::rounded(
            &[[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 3.0], [0.0, 0.0]],
            0.5,
        );
        // three rounded corners: 4 * 3 m minus 3 cut-backs of 2 * 0.5 m plus 3 quarter arcs
        let expected = 12.0 - 3.0 + 3.0 * std::f64::consts::FRAC_PI_2 * 0.5;
        assert!((p.length() - expected).abs() < 1e-12, "{}", p.length());
        let mut prev = p.eval(0.0);
        let n = 20_000;
        for i in 1..=n {
            let q = p.eval(p.length() * i as f64 / n as f64);
            let step = (q.pos[0] - prev.pos[0]).hypot(q.pos[1] - prev.pos[1]);
            assert!(step < 1.01 * p.length() / n as f64 + 1e-12, "jump at {i}");
            assert!(
                (q.heading - prev.heading).abs() < 1e-2,
                "heading jump at {i}"
            );
            prev = q;
        }
        let end = p.eval(p.length());
        assert!(end.pos[0].abs() < 1e-12 && end.pos[1].abs() < 1e-12);
        assert!((end.heading - 3.0 * std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn short_legs_shrink_the_radius() {
        let p = Path::rounded(&[[0.0, 0.0], [0.4, 0.0], [0.4, 0.4]], 1.0);
        let q = p.eval(p.length());
        assert!((q.pos[0] - 0.4).abs() < 1e-12 && (q.pos[1] - 0.4).abs() < 1e-12);
        assert!(p.segments.iter().all(|s| match s {
            Segment::Arc { radius, .. } => *radius <= 0.2 + 1e-12,
            Segment::Line { .. } => true,
        }));
    }
}
