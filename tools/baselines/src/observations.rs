//! Screening of one camera frame: the usable observations, closest first.

use crate::InputCounters;
use claploc_geometry::screen::screen_detection;
use rt_config::VisionConfig;
use scenario::Observation;
use shared_types::Label;

/// A screened observation with its range and vision standard deviation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Observed {
    /// Class.
    pub label: Label,
    /// Body frame position, m.
    pub body: [f64; 2],
    /// Distance from the body origin, m.
    pub range: f64,
    /// Per-axis standard deviation from the vision error model, m.
    pub sigma: f64,
}

/// The usable observations of the current frame (capacity fixed at
/// construction: filling it never allocates).
#[derive(Debug, Clone)]
pub(crate) struct ObservationBuffer {
    items: Vec<Observed>,
    capacity: usize,
}

impl ObservationBuffer {
    /// A buffer keeping at most `capacity` (>= 1) observations per frame.
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            items: Vec::with_capacity(capacity),
            capacity,
        }
    }

    /// The kept observations of the last [`load`](Self::load).
    pub fn items(&self) -> &[Observed] {
        &self.items
    }

    /// Screens a frame ([`screen_detection`]: non-finite values and ranges
    /// beyond `vision.max_range` rejected), keeps the `capacity` closest in
    /// arrival order (the farthest replaced: the RANSAC draws by index);
    /// counts the frame in `counters.frames`.
    pub fn load(
        &mut self,
        observations: &[Observation],
        vision: &VisionConfig,
        counters: &mut InputCounters,
    ) {
        counters.frames += 1;
        self.items.clear();
        for o in observations {
            let Ok((_, range)) = screen_detection(o.label as u8, o.x, o.y, vision.max_range) else {
                counters.rejected_observations += 1;
                continue;
            };
            let item = Observed {
                label: o.label,
                body: [o.x, o.y],
                range,
                sigma: vision.position_sigma(range),
            };
            if self.items.len() < self.capacity {
                self.items.push(item);
                continue;
            }
            counters.dropped_observations += 1;
            // full: replace the farthest kept one when this one is closer
            let (far, far_range) = self
                .items
                .iter()
                .enumerate()
                .map(|(i, k)| (i, k.range))
                .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
            if range < far_range {
                self.items[far] = item;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(label: Label, x: f64, y: f64) -> Observation {
        Observation {
            label,
            x,
            y,
            confidence: None,
        }
    }

    #[test]
    fn rejects_non_finite_and_far_and_keeps_the_closest() {
        let vision = VisionConfig::default();
        let mut c = InputCounters::default();
        let mut b = ObservationBuffer::new(2);
        b.load(
            &[
                obs(Label::L, f64::NAN, 0.0),
                obs(Label::T, 0.0, f64::INFINITY),
                obs(Label::X, 50.0, 0.0),
                obs(Label::L, 3.0, 0.0),
                obs(Label::G, 1.0, 0.0),
                obs(Label::T, 2.0, 0.0),
            ],
            &vision,
            &mut c,
        );
        assert_eq!(c.rejected_observations, 3);
        assert_eq!(c.dropped_observations, 1);
        let mut ranges: Vec<f64> = b.items().iter().map(|o| o.range).collect();
        ranges.sort_by(f64::total_cmp);
        assert_eq!(ranges, vec![1.0, 2.0]);
        assert!(b.items().iter().all(|o| o.sigma > 0.0));
    }
}
