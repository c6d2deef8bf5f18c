//! The replay's frames: every `stride`-th recorded sample (and the last one), so that a
//! long run fits the file; and, for the plots, the smallest and largest value of each
//! signal between one frame and the next, so that what happens between frames (chattering,
//! a short spike) stays visible as a band.

/// The samples shown as frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Frames {
    /// Row of each frame in the time series.
    pub rows: Vec<usize>,
    /// Samples between frames.
    pub stride: usize,
    /// Rows of the time series.
    pub samples: usize,
}

impl Frames {
    /// Every `stride`-th of `samples` rows from the first, and the last row.
    pub fn every(samples: usize, stride: usize) -> Self {
        let stride = stride.max(1);
        let mut rows: Vec<usize> = (0..samples).step_by(stride).collect();
        if samples > 0 && rows.last() != Some(&(samples - 1)) {
            rows.push(samples - 1);
        }
        Self {
            rows,
            stride,
            samples,
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there is no frame.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The rows of frame `k`'s bucket: from its row up to the next frame's row (excluded;
    /// the last frame's bucket is its row alone).
    pub fn bucket(&self, k: usize) -> std::ops::Range<usize> {
        let start = self.rows[k];
        let end = self.rows.get(k + 1).copied().unwrap_or(start + 1);
        start..end.min(self.samples)
    }

    /// `column` at the frames.
    pub fn sample(&self, column: &[f64]) -> Vec<f64> {
        self.rows.iter().map(|&r| column[r]).collect()
    }

    /// `columns` at the frames, frame by frame: frame `k` holds `columns[j][row_k]` at
    /// `k * columns.len() + j`.
    pub fn interleave(&self, columns: &[&[f64]]) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.len() * columns.len());
        for &r in &self.rows {
            out.extend(columns.iter().map(|c| c[r]));
        }
        out
    }

    /// The smallest and largest finite value of `column` in each frame's bucket (NaN for a
    /// bucket without a finite value).
    pub fn envelope(&self, column: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut low = Vec::with_capacity(self.len());
        let mut high = Vec::with_capacity(self.len());
        for k in 0..self.len() {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for &x in &column[self.bucket(k)] {
                if x.is_finite() {
                    lo = lo.min(x);
                    hi = hi.max(x);
                }
            }
            if lo > hi {
                (lo, hi) = (f64::NAN, f64::NAN);
            }
            low.push(lo);
            high.push(hi);
        }
        (low, high)
    }
}

/// Samples between frames for about `frame_rate_hz` frames per second of simulated time,
/// given the sample times: `round(1 / (period * rate))`, at least 1.
pub fn stride_for(times: &[f64], frame_rate_hz: f64) -> usize {
    if times.len() < 2 || frame_rate_hz.is_nan() || frame_rate_hz <= 0.0 {
        return 1;
    }
    let period = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
    if period.is_nan() || period <= 0.0 {
        return 1;
    }
    let stride = (1.0 / (period * frame_rate_hz)).round();
    if stride >= 1.0 && stride < usize::MAX as f64 {
        stride as usize
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_take_every_stride_and_the_last_sample() {
        let f = Frames::every(10, 4);
        assert_eq!(f.rows, vec![0, 4, 8, 9]);
        assert_eq!(f.bucket(0), 0..4);
        assert_eq!(f.bucket(2), 8..9);
        assert_eq!(f.bucket(3), 9..10);
        assert_eq!(Frames::every(9, 4).rows, vec![0, 4, 8]);
        assert!(Frames::every(0, 4).is_empty());
    }

    #[test]
    fn the_envelope_holds_every_sample_between_frames() {
        let x = [0.0, 5.0, -3.0, 1.0, 2.0, f64::NAN, f64::NAN];
        let f = Frames::every(x.len(), 3);
        assert_eq!(f.sample(&x)[..2], [0.0, 1.0]);
        let (lo, hi) = f.envelope(&x);
        assert_eq!((lo[0], hi[0]), (-3.0, 5.0));
        assert_eq!((lo[1], hi[1]), (1.0, 2.0));
        assert!(lo[2].is_nan() && hi[2].is_nan());
        let y = [10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0];
        assert_eq!(f.interleave(&[&x[..], &y[..]])[..4], [0.0, 10.0, 1.0, 13.0]);
    }

    #[test]
    fn the_stride_gives_the_frame_rate() {
        let t: Vec<f64> = (0..150_001).map(|n| n as f64 / 500.0).collect();
        assert_eq!(stride_for(&t, 25.0), 20);
        assert_eq!(stride_for(&t, 1000.0), 1);
        assert_eq!(stride_for(&t[..1], 25.0), 1);
        // t = 100 s is a frame at 25 frames per second.
        assert!(Frames::every(t.len(), 20)
            .rows
            .iter()
            .any(|&r| t[r] == 100.0));
    }
}
