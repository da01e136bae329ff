//! [`LatencyHistogram`]: a fixed-memory latency record for control loops (round trip of a
//! sample and its command), with exact counts at a fixed resolution and cheap percentiles, so
//! a 1 kHz loop can report p50/p99/max once a second without sorting or allocating.

use std::time::Duration;

/// Latencies counted in buckets of `resolution`, from 0 to `resolution * buckets`; larger
/// values are counted in an overflow bucket (their maximum is kept exactly).
///
/// ```
/// use std::time::Duration;
/// let mut h = hoppy_ros::latency::LatencyHistogram::new(Duration::from_micros(1), Duration::from_millis(10));
/// for us in [100, 120, 130, 5000] {
///     h.record(Duration::from_micros(us));
/// }
/// assert_eq!(h.count(), 4);
/// assert_eq!(h.percentile(0.5), Some(Duration::from_micros(120)));
/// assert_eq!(h.max(), Some(Duration::from_micros(5000)));
/// assert_eq!(h.count_above(Duration::from_millis(1)), 1);
/// ```
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    resolution_ns: u64,
    buckets: Vec<u64>,
    overflow: u64,
    count: u64,
    sum_ns: u128,
    max_ns: u64,
}

impl LatencyHistogram {
    /// A histogram of `resolution` wide buckets up to `range` (at least one bucket; a zero
    /// resolution is taken as 1 ns).
    pub fn new(resolution: Duration, range: Duration) -> Self {
        let resolution_ns = u64::try_from(resolution.as_nanos())
            .unwrap_or(u64::MAX)
            .max(1);
        let range_ns = u64::try_from(range.as_nanos()).unwrap_or(u64::MAX);
        let n = usize::try_from((range_ns / resolution_ns).max(1)).unwrap_or(usize::MAX);
        Self {
            resolution_ns,
            buckets: vec![0; n],
            overflow: 0,
            count: 0,
            sum_ns: 0,
            max_ns: 0,
        }
    }

    /// 1 us buckets up to 20 ms (160 kB): enough for a 1 kHz loop.
    pub fn for_control_loop() -> Self {
        Self::new(Duration::from_micros(1), Duration::from_millis(20))
    }

    /// Counts one latency.
    pub fn record(&mut self, latency: Duration) {
        let ns = u64::try_from(latency.as_nanos()).unwrap_or(u64::MAX);
        let i = ns / self.resolution_ns;
        match usize::try_from(i)
            .ok()
            .and_then(|i| self.buckets.get_mut(i))
        {
            Some(b) => *b += 1,
            None => self.overflow += 1,
        }
        self.count += 1;
        self.sum_ns += u128::from(ns);
        self.max_ns = self.max_ns.max(ns);
    }

    /// Latencies recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The largest latency recorded, exactly.
    pub fn max(&self) -> Option<Duration> {
        (self.count > 0).then(|| Duration::from_nanos(self.max_ns))
    }

    /// The mean latency.
    pub fn mean(&self) -> Option<Duration> {
        let n = u128::from(self.count);
        (n > 0).then(|| Duration::from_nanos(u64::try_from(self.sum_ns / n).unwrap_or(u64::MAX)))
    }

    /// The `q` quantile (0..=1; clamped), as the lower edge of its bucket (so within one
    /// resolution below the true value); the maximum when it falls in the overflow bucket.
    pub fn percentile(&self, q: f64) -> Option<Duration> {
        if self.count == 0 {
            return None;
        }
        let q = if q.is_nan() { 1.0 } else { q.clamp(0.0, 1.0) };
        // The rank (1-based) of the sample at quantile q, nearest-rank definition.
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0;
        for (i, n) in self.buckets.iter().enumerate() {
            seen += n;
            if seen >= rank {
                return Some(Duration::from_nanos(i as u64 * self.resolution_ns));
            }
        }
        Some(Duration::from_nanos(self.max_ns))
    }

    /// How many recorded latencies exceed `limit` (to the bucket resolution).
    pub fn count_above(&self, limit: Duration) -> u64 {
        let ns = u64::try_from(limit.as_nanos()).unwrap_or(u64::MAX);
        let first = usize::try_from(ns / self.resolution_ns + 1).unwrap_or(usize::MAX);
        let inside: u64 = self.buckets.iter().skip(first).sum();
        inside + self.overflow
    }

    /// One line for logs: `n=… p50=…us p99=…us max=…us`.
    pub fn summary(&self) -> String {
        let us = |d: Option<Duration>| d.map_or(f64::NAN, |d| d.as_secs_f64() * 1e6);
        format!(
            "n={} p50={:.0}us p99={:.0}us max={:.0}us",
            self.count,
            us(self.percentile(0.5)),
            us(self.percentile(0.99)),
            us(self.max())
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_match_a_sorted_reference() {
        let mut h = LatencyHistogram::new(Duration::from_micros(1), Duration::from_millis(5));
        // A deterministic spread: 1000 values between 50 us and about 2.05 ms.
        let mut v: Vec<u64> = (0..1000u64).map(|i| 50 + (i * 7919) % 2000).collect();
        for us in &v {
            h.record(Duration::from_micros(*us));
        }
        v.sort_unstable();
        for q in [0.0, 0.1, 0.5, 0.9, 0.99, 1.0] {
            let rank = ((q * 1000.0_f64).ceil() as usize).clamp(1, 1000);
            assert_eq!(
                h.percentile(q),
                Some(Duration::from_micros(v[rank - 1])),
                "q={q}"
            );
        }
        assert_eq!(h.max(), Some(Duration::from_micros(v[999])));
        let mean = v.iter().sum::<u64>() as f64 / 1000.0;
        let got = h.mean().map(|d| d.as_secs_f64() * 1e6).unwrap_or(0.0);
        assert!((got - mean).abs() < 1.0, "{got} vs {mean}");
    }

    #[test]
    fn overflow_keeps_the_exact_maximum_and_counts() {
        let mut h = LatencyHistogram::new(Duration::from_micros(10), Duration::from_micros(100));
        assert_eq!(h.percentile(0.5), None);
        assert_eq!(h.max(), None);
        h.record(Duration::from_micros(15));
        h.record(Duration::from_millis(3));
        h.record(Duration::from_millis(7));
        assert_eq!(h.count(), 3);
        assert_eq!(h.percentile(0.1), Some(Duration::from_micros(10)));
        assert_eq!(h.percentile(1.0), Some(Duration::from_millis(7)));
        assert_eq!(h.max(), Some(Duration::from_millis(7)));
        assert_eq!(h.count_above(Duration::from_micros(50)), 2);
        assert_eq!(h.count_above(Duration::from_micros(5)), 3);
        // The median falls in the overflow bucket: reported as the maximum.
        assert!(h.summary().starts_with("n=3 p50=7000us"), "{}", h.summary());
    }
}
