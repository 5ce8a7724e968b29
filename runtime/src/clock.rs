//! Which samples a temporal window covers: on a regularly sampled trace the window
//! `[lo, hi]` of sample i is samples `i + lo ..= i + hi`; on a trace with timestamps it is
//! the samples whose time lies in it, read as a piecewise-constant signal.
//!
//! Timestamps (`times`, strictly increasing) are converted to *ticks*, multiples of the
//! program's sample period (the period its windows were counted in), so a window
//! `[lo, hi]` is the time interval `[t + lo·dt, t + hi·dt]`. Each sample holds its value
//! until the next one (zero-order hold; the last one only at its own instant), and a
//! window covers every sample whose hold interval meets it: for a future window, the
//! sample active at `t + lo·dt` and every later one up to `t + hi·dt`. The robustness of a
//! temporal operator is itself evaluated at the sample times. With `times[k] = t₀ + k·dt`
//! this is exactly the sample semantics, and a single window over predicates agrees with
//! RTAMT's dense-time (piecewise-constant) monitor at the sample times inside the trace.

use std::fmt;

use crate::program::Window;

/// Relative slack when comparing ticks: `times = np.arange(n) * 0.1` must give the same
/// windows as the sample semantics although `3 * 0.1 / 0.1` is not exactly 3.
const SLACK: f64 = 1e-9;

/// Validated timestamps, in ticks from the first sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// The times as given (seconds, or whatever unit the period is in).
    times: Vec<f64>,
    /// `(times[k] − times[0]) / period`.
    ticks: Vec<f64>,
}

/// Why timestamps cannot be used. Every message names the `times` argument.
#[derive(Debug, Clone, PartialEq)]
pub enum TimesError {
    Length {
        expected: usize,
        found: usize,
    },
    NotFinite {
        index: usize,
        value: f64,
    },
    NotIncreasing {
        index: usize,
        previous: f64,
        value: f64,
    },
    Period(f64),
}

impl fmt::Display for TimesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TimesError::Length { expected, found } => write!(
                f,
                "times has {found} values, but the signals have {expected} samples: give one time per sample"
            ),
            TimesError::NotFinite { index, value } => {
                write!(f, "times is {value} at sample {index}; times must be finite numbers")
            }
            TimesError::NotIncreasing {
                index,
                previous,
                value,
            } => write!(
                f,
                "times must be strictly increasing, but times[{index}] = {value} follows {previous}"
            ),
            TimesError::Period(p) => {
                write!(f, "the sample period must be a positive number, got {p}")
            }
        }
    }
}

impl std::error::Error for TimesError {}

impl Timeline {
    /// `times` (one per sample of a trace of `len` samples), with windows counted in
    /// samples of `period`.
    pub fn new(times: &[f64], period: f64, len: usize) -> Result<Timeline, TimesError> {
        if !(period.is_finite() && period > 0.0) {
            return Err(TimesError::Period(period));
        }
        if times.len() != len {
            return Err(TimesError::Length {
                expected: len,
                found: times.len(),
            });
        }
        if let Some(index) = times.iter().position(|t| !t.is_finite()) {
            return Err(TimesError::NotFinite {
                index,
                value: times[index],
            });
        }
        if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(TimesError::NotIncreasing {
                index: k + 1,
                previous: times[k],
                value: times[k + 1],
            });
        }
        let t0 = times.first().copied().unwrap_or(0.0);
        // A tick within the slack of a whole number is that number, so `first_time` on
        // `times = t₀ + k·dt` counts whole samples as it does without timestamps.
        let ticks = times
            .iter()
            .map(|t| {
                let x = (t - t0) / period;
                let r = x.round();
                if (x - r).abs() <= SLACK * r.abs().max(1.0) {
                    r
                } else {
                    x
                }
            })
            .collect();
        Ok(Timeline {
            times: times.to_vec(),
            ticks,
        })
    }

    pub fn times(&self) -> &[f64] {
        &self.times
    }

    pub fn ticks(&self) -> &[f64] {
        &self.ticks
    }
}

/// How samples are placed in time.
#[derive(Debug, Clone, Copy)]
pub enum Clock<'a> {
    /// Sample k is at tick k (a regular trace of `n` samples).
    Samples(usize),
    /// Timestamps.
    Times(&'a Timeline),
}

fn le(a: f64, b: f64) -> bool {
    a <= b + SLACK * a.abs().max(b.abs()).max(1.0)
}

fn lt(a: f64, b: f64) -> bool {
    !le(b, a)
}

impl Clock<'_> {
    pub fn len(&self) -> usize {
        match self {
            Clock::Samples(n) => *n,
            Clock::Times(t) => t.ticks.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The samples window `w` covers after sample i (`i + w`), or `None` when the trace
    /// ends before it starts.
    pub fn future_range(&self, i: usize, w: Window) -> Option<(usize, usize)> {
        let n = self.len();
        match self {
            Clock::Samples(_) => {
                let lo = usize::try_from(w.lo).ok()?.checked_add(i)?;
                if lo >= n {
                    return None;
                }
                let hi =
                    w.hi.and_then(|h| usize::try_from(h).ok())
                        .and_then(|h| h.checked_add(i))
                        .map_or(n - 1, |h| h.min(n - 1));
                Some((lo, hi))
            }
            Clock::Times(t) => {
                let x = &t.ticks;
                let start = x[i] + w.lo as f64;
                if !le(start, x[n - 1]) {
                    return None;
                }
                // The sample active at `start`: the last one at or before it.
                let first = x
                    .partition_point(|&v| le(v, start))
                    .saturating_sub(1)
                    .max(i);
                let last = match w.hi {
                    Some(h) => {
                        let end = x[i] + h as f64;
                        x.partition_point(|&v| le(v, end)) - 1
                    }
                    None => n - 1,
                };
                Some((first, last.max(first)))
            }
        }
    }

    /// The samples window `w` covers before sample i (`i − w`), or `None` when it ends
    /// before the trace starts.
    pub fn past_range(&self, i: usize, w: Window) -> Option<(usize, usize)> {
        match self {
            Clock::Samples(_) => {
                let lo = usize::try_from(w.lo).ok()?;
                if lo > i {
                    return None;
                }
                let first =
                    w.hi.and_then(|h| usize::try_from(h).ok())
                        .map_or(0, |h| i.saturating_sub(h));
                Some((first, i - lo))
            }
            Clock::Times(t) => {
                let x = &t.ticks;
                let end = x[i] - w.lo as f64;
                if lt(end, 0.0) {
                    return None;
                }
                let last = x.partition_point(|&v| le(v, end)) - 1;
                let first = match w.hi {
                    // The sample active at `x[i] − hi` (the first one if that is before
                    // the trace starts).
                    Some(h) => {
                        let start = x[i] - h as f64;
                        x.partition_point(|&v| le(v, start)).saturating_sub(1)
                    }
                    None => 0,
                };
                Some((first.min(last), last))
            }
        }
    }

    /// `first_time` of a formula that first holds at sample k: its time from the start,
    /// in samples of the period.
    pub fn tick(&self, k: usize) -> f64 {
        match self {
            Clock::Samples(_) => k as f64,
            Clock::Times(t) => t.ticks[k],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_times_give_the_sample_windows() {
        let n = 40;
        let times: Vec<f64> = (0..n).map(|k| 3.0 + k as f64 * 0.1).collect();
        let tl = Timeline::new(&times, 0.1, n).unwrap();
        let (s, t) = (Clock::Samples(n), Clock::Times(&tl));
        for lo in 0..6u64 {
            for hi in [Some(lo), Some(lo + 3), Some(lo + 50), None] {
                let w = Window::new(lo, hi);
                for i in 0..n {
                    assert_eq!(s.future_range(i, w), t.future_range(i, w), "F{w} at {i}");
                    assert_eq!(s.past_range(i, w), t.past_range(i, w), "P{w} at {i}");
                }
            }
        }
    }

    #[test]
    fn irregular_windows_hold_the_last_value() {
        let tl = Timeline::new(&[0.0, 1.0, 2.5, 4.0], 1.0, 4).unwrap();
        let c = Clock::Times(&tl);
        // [2, 3] from t = 0: the sample at 1.0 is active at 2.0, then 2.5.
        assert_eq!(c.future_range(0, Window::new(2, Some(3))), Some((1, 2)));
        // [0, 1] from t = 2.5: only 2.5 itself (4.0 is later).
        assert_eq!(c.future_range(2, Window::new(0, Some(1))), Some((2, 2)));
        assert_eq!(c.future_range(3, Window::new(1, None)), None);
        // Past [1, 2] from t = 4.0: [2.0, 3.0] is covered by the sample at 1.0 (held) and 2.5.
        assert_eq!(c.past_range(3, Window::new(1, Some(2))), Some((1, 2)));
        assert_eq!(c.past_range(0, Window::new(1, Some(2))), None);
    }

    #[test]
    fn bad_times_name_the_argument() {
        let e = Timeline::new(&[0.0, 1.0, 1.0], 1.0, 3).unwrap_err();
        assert_eq!(
            e.to_string(),
            "times must be strictly increasing, but times[2] = 1 follows 1"
        );
        let e = Timeline::new(&[0.0, f64::NAN], 1.0, 2).unwrap_err();
        assert!(e.to_string().starts_with("times is NaN at sample 1"), "{e}");
        let e = Timeline::new(&[0.0], 1.0, 2).unwrap_err();
        assert!(e.to_string().starts_with("times has 1 values"), "{e}");
    }
}
