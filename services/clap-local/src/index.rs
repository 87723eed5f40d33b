//! The map pair index: every pair of map landmarks, grouped by label pair and
//! sorted by distance, built once at start so that finding the map pairs
//! compatible with an observed pair is a binary search.

use rt_config::MapLandmark;
use shared_types::Label;

/// One map pair: landmark `i` has the bucket's first label, `j` the second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPair {
    /// Distance between the two landmarks, m.
    pub distance: f64,
    /// Index of the landmark with the first label of the bucket.
    pub i: u16,
    /// Index of the landmark with the second label of the bucket.
    pub j: u16,
    /// Direction from `i` to `j` in the field frame, rad.
    pub angle: f64,
    /// Cosine and sine of `angle`.
    pub dir: [f64; 2],
    /// Midpoint of the two landmarks, field frame, m.
    pub mid: [f64; 2],
}

/// Map pairs by unordered label pair, each bucket sorted by distance.
///
/// Bucket (a, b) with a < b holds every (i, j) with label(i) = a and
/// label(j) = b. Bucket (a, a) holds each unordered pair once, i < j; the
/// caller generates both orderings (the mirrored hypothesis).
#[derive(Debug, Clone)]
pub struct PairIndex {
    pairs: Vec<MapPair>,
    /// `start[bucket]..start[bucket + 1]` is the bucket's range in `pairs`.
    start: [usize; Label::COUNT * Label::COUNT + 1],
}

fn bucket(a: Label, b: Label) -> usize {
    a as usize * Label::COUNT + b as usize
}

impl PairIndex {
    /// Indexes every pair of `map`.
    pub fn new(map: &[MapLandmark]) -> Self {
        let mut by_bucket: Vec<Vec<MapPair>> = vec![Vec::new(); Label::COUNT * Label::COUNT];
        for (i, a) in map.iter().enumerate() {
            for (j, b) in map.iter().enumerate() {
                if i == j || a.label > b.label || (a.label == b.label && i > j) {
                    continue;
                }
                let distance = (a.x - b.x).hypot(a.y - b.y);
                let angle = (b.y - a.y).atan2(b.x - a.x);
                by_bucket[bucket(a.label, b.label)].push(MapPair {
                    distance,
                    i: i as u16,
                    j: j as u16,
                    angle,
                    dir: [angle.cos(), angle.sin()],
                    mid: [(a.x + b.x) / 2.0, (a.y + b.y) / 2.0],
                });
            }
        }
        let mut pairs = Vec::new();
        let mut start = [0usize; Label::COUNT * Label::COUNT + 1];
        for (k, mut v) in by_bucket.into_iter().enumerate() {
            v.sort_by(|x, y| {
                x.distance
                    .total_cmp(&y.distance)
                    .then(x.i.cmp(&y.i))
                    .then(x.j.cmp(&y.j))
            });
            start[k] = pairs.len();
            pairs.extend(v);
        }
        start[Label::COUNT * Label::COUNT] = pairs.len();
        Self { pairs, start }
    }

    /// Map pairs of labels (a, b), a <= b, with distance within
    /// `[distance - tolerance, distance + tolerance]`.
    pub fn compatible(&self, a: Label, b: Label, distance: f64, tolerance: f64) -> &[MapPair] {
        debug_assert!(a <= b);
        let k = bucket(a, b);
        let bucket = &self.pairs[self.start[k]..self.start[k + 1]];
        let lo = bucket.partition_point(|p| p.distance < distance - tolerance);
        let hi = bucket.partition_point(|p| p.distance <= distance + tolerance);
        &bucket[lo..hi.max(lo)]
    }

    /// Number of indexed pairs.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True when the map has fewer than two landmarks.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rt_config::FieldDimensions;

    #[test]
    fn indexes_every_pair_once() {
        let map = FieldDimensions::ADULT_SIZE.landmark_map();
        let idx = PairIndex::new(&map.landmarks);
        assert_eq!(idx.len(), 31 * 30 / 2);
        // a lookup equals a scan
        let scan = map
            .landmarks
            .iter()
            .enumerate()
            .flat_map(|(i, a)| {
                map.landmarks
                    .iter()
                    .enumerate()
                    .map(move |(j, b)| (i, a, j, b))
            })
            .filter(|(i, a, j, b)| {
                a.label == Label::L && b.label == Label::T && i != j && {
                    let d = (a.x - b.x).hypot(a.y - b.y);
                    (d - 3.0).abs() <= 0.5
                }
            })
            .count();
        assert_eq!(idx.compatible(Label::L, Label::T, 3.0, 0.5).len(), scan);
        assert!(idx.compatible(Label::G, Label::G, 100.0, 1.0).is_empty());
    }
}
