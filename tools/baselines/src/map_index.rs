//! The landmark map grouped by label, for nearest same-label association.

use rt_config::LandmarkMap;
use shared_types::Label;

/// Map landmarks sorted by label; `ranges[label]` indexes `points`.
#[derive(Debug, Clone)]
pub(crate) struct MapIndex {
    points: Vec<[f64; 2]>,
    ranges: [(usize, usize); Label::COUNT],
}

impl MapIndex {
    /// Indexes a map (any order of landmarks).
    pub fn new(map: &LandmarkMap) -> Self {
        let mut points = Vec::with_capacity(map.len());
        let mut ranges = [(0, 0); Label::COUNT];
        for label in Label::ALL {
            let start = points.len();
            points.extend(map.of_label(label).map(|l| [l.x, l.y]));
            ranges[label as usize] = (start, points.len());
        }
        Self { points, ranges }
    }

    /// Number of landmarks.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Position of landmark `index` (an index returned by this map).
    pub fn point(&self, index: usize) -> [f64; 2] {
        self.points[index]
    }

    /// Indices of the landmarks of one label.
    pub fn of_label(&self, label: Label) -> core::ops::Range<usize> {
        let (a, b) = self.ranges[label as usize];
        a..b
    }

    /// The nearest landmark of `label` to `q` (field frame): index and
    /// squared distance, `None` when the map has none of that label.
    #[inline]
    pub fn nearest(&self, label: Label, q: [f64; 2]) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for i in self.of_label(label) {
            let p = self.points[i];
            let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            if best.is_none_or(|(_, b)| d2 < b) {
                best = Some((i, d2));
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rt_config::FieldDimensions;

    #[test]
    fn nearest_respects_labels() {
        let idx = MapIndex::new(&FieldDimensions::ADULT_SIZE.landmark_map());
        assert_eq!(idx.len(), 31);
        let (i, d2) = idx.nearest(Label::X, [4.5, 0.2]).unwrap();
        assert_eq!(idx.point(i), [4.9, 0.0]);
        assert!((d2 - (0.16 + 0.04)).abs() < 1e-12);
        let (i, _) = idx.nearest(Label::G, [6.0, 0.0]).unwrap();
        assert_eq!(idx.point(i)[0], 7.0);
        assert_eq!(idx.of_label(Label::L).len(), 12);
    }
}
