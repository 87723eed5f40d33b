//! The estimator's running evidence: weighted samples averaged per batch,
//! batches averaged with a memory, and their estimate with its standard
//! deviation ([`Running`]).

use super::{Estimate, MIN_BLOCKS};

/// Weighted samples, averaged per batch, batches averaged with a memory.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Running {
    /// The open batch: start, weight, weighted sum.
    batch: Option<(f64, f64, f64)>,
    sw: f64,
    swx: f64,
    swxx: f64,
    sww: f64,
    /// Batches (decayed like the sums).
    pub(super) n: f64,
    last: f64,
    /// The samples themselves (decayed with the batches): weight, weighted
    /// sum, weighted sum of squares, number.
    samples: [f64; 4],
    /// The open block of batches (start, weight, weighted sum), and the
    /// closed blocks (decayed with the batches): weight, weighted sum,
    /// weighted sum of squares, sum of squared weights, number. A block
    /// spans the longest time over which the samples can share an error
    /// (for the bearing, one baseline: consecutive baselines walk the same
    /// odometry path), so the blocks' scatter tells a slow error the
    /// batches' scatter hides.
    block: Option<(f64, f64, f64)>,
    blocks: [f64; 5],
}

impl Running {
    pub(super) fn add(&mut self, t: f64, x: f64, w: f64, batch_s: [f64; 2], memory_s: f64) -> bool {
        let [batch_s, block_s] = batch_s;
        if !(x.is_finite() && w.is_finite() && w > 0.0) {
            return false;
        }
        let mut closed = false;
        if let Some((start, bw, bwx)) = self.batch
            && t - start >= batch_s
        {
            self.close(start, bw, bwx, block_s, memory_s);
            self.batch = None;
            closed = true;
        }
        let (start, bw, bwx) = self.batch.unwrap_or((t, 0.0, 0.0));
        self.batch = Some((start, bw + w, bwx + w * x));
        let [sw, swx, swxx, n] = self.samples;
        self.samples = [sw + w, swx + w * x, swxx + w * x * x, n + 1.0];
        closed
    }

    pub(super) fn close(&mut self, t: f64, bw: f64, bwx: f64, block_s: f64, memory_s: f64) {
        let decay = if self.n > 0.0 {
            (-(t - self.last).max(0.0) / memory_s).exp()
        } else {
            1.0
        };
        self.last = t;
        let x = bwx / bw;
        self.sw = self.sw * decay + bw;
        self.swx = self.swx * decay + bw * x;
        self.swxx = self.swxx * decay + bw * x * x;
        self.sww = self.sww * decay * decay + bw * bw;
        self.n = self.n * decay + 1.0;
        self.samples = self.samples.map(|v| v * decay);
        let [sw, swx, swxx, sww, n] = self.blocks;
        self.blocks = [
            sw * decay,
            swx * decay,
            swxx * decay,
            sww * decay * decay,
            n * decay,
        ];
        let (start, kw, kwx) = match self.block {
            Some((start, kw, kwx)) if t - start < block_s => (start, kw * decay, kwx * decay),
            Some((_, kw, kwx)) => {
                let m = kwx / kw;
                let [sw, swx, swxx, sww, n] = self.blocks;
                self.blocks = [
                    sw + kw,
                    swx + kw * m,
                    swxx + kw * m * m,
                    sww + kw * kw,
                    n + 1.0,
                ];
                (t, 0.0, 0.0)
            }
            None => (t, 0.0, 0.0),
        };
        self.block = Some((start, kw + bw, kwx + bw * x));
    }

    /// The scatter of single samples about their weighted mean in their
    /// own standard deviations (the weights are inverse variances): the
    /// root mean square of `(x - mean) / std`, about one when the samples'
    /// variances tell their noise.
    pub(super) fn normalized_scatter(&self) -> Option<f64> {
        let [sw, swx, swxx, n] = self.samples;
        (sw > 0.0 && n > 0.0).then(|| ((swxx - swx * swx / sw) / n).max(0.0).sqrt())
    }

    /// Drops the open batch (the evidence stream broke).
    pub(super) fn interrupt(&mut self) {
        self.batch = None;
    }

    /// The weighted mean of the batches and its standard deviation, once
    /// there are `min` independent samples (`per_sample` batches counting
    /// as one, and batches of unequal weight as fewer). The weights are
    /// inverse variances, so the standard deviation is the inverse
    /// information, scaled by how much more the batches scatter than their
    /// weights say (their chi-square per batch, at least one), by
    /// `per_sample` for the correlation, and widened for a small number of
    /// samples as with Student's t. With blocks longer than `per_sample`
    /// batches (an error slower than that), once there are [`MIN_BLOCKS`]
    /// of them and their scatter says more, that is the standard
    /// deviation: the batch-means estimate over the blocks, widened the
    /// same way for their number. Until then the samples of a block are
    /// taken to share an error of variance `shared` (the model's).
    pub(super) fn estimate(
        &self,
        min: u32,
        per_sample: f64,
        per_block: f64,
        shared: f64,
    ) -> Option<Estimate> {
        if self.sw <= 0.0 || self.n <= 0.0 {
            return None;
        }
        let per_sample = per_sample.max(1.0);
        let n_eff = self.sw * self.sw / self.sww / per_sample;
        if n_eff + 1e-9 < f64::from(min) {
            return None;
        }
        let mean = self.swx / self.sw;
        let var = (self.swxx / self.sw - mean * mean).max(0.0);
        let chi2 = (var * self.sw / self.n).max(1.0);
        let small = n_eff / (n_eff - 2.0).max(1.0);
        let var = per_sample * chi2 * small / self.sw;
        let [bw, bwx, bwxx, bww, blocks] = self.blocks;
        let var = if per_block <= per_sample {
            var
        } else if blocks + 1e-9 < MIN_BLOCKS {
            let open = self.block.map_or(0.0, |(_, w, _)| w);
            var + shared * (bww + open * open) / (self.sw * self.sw)
        } else {
            let spread = (bwxx - bwx * bwx / bw).max(0.0) / ((blocks - 1.0) * bw);
            var.max(spread * blocks / (blocks - 2.0))
        };
        Some(Estimate {
            value: mean,
            std: var.sqrt(),
        })
    }
}
