//! The axes of our plots: 1-2-5 ticks over a range and their labels, decades on a log
//! axis, and where a value falls along an axis.

/// A step of 1, 2 or 5 times a power of ten giving the number of intervals over `span`
/// closest to `target` (the larger step on a tie).
fn nice_step(span: f64, target: usize) -> f64 {
    let target = target.max(1) as f64;
    let magnitude = 10f64.powf((span / target).log10().floor());
    let mut best = magnitude;
    for factor in [1.0, 2.0, 5.0, 10.0] {
        let step = factor * magnitude;
        if (span / step - target).abs() <= (span / best - target).abs() {
            best = step;
        }
    }
    best
}

/// Ticks `k * step` (step 1, 2 or 5 times a power of ten) from the last one at or below
/// `min` to the first one at or above `max`, about `target` intervals; and the step.
pub fn nice_ticks(min: f64, max: f64, target: usize) -> (Vec<f64>, f64) {
    let (min, max) = if min < max {
        (min, max)
    } else {
        let pad = if min == 0.0 { 1.0 } else { 0.1 * min.abs() };
        (min - pad, max + pad)
    };
    let step = nice_step(max - min, target);
    // Guard against rounding in min / step putting the first tick a step too far in.
    let first = (min / step + 1e-9).floor() as i64;
    let last = (max / step - 1e-9).ceil() as i64;
    let ticks = (first..=last).map(|k| k as f64 * step).collect();
    (ticks, step)
}

/// A tick label with as many digits as the step needs.
pub(crate) fn tick_label(value: f64, step: f64) -> String {
    if value.abs() < step * 1e-6 {
        return "0".to_string();
    }
    let step_exponent = (step.log10() + 1e-9).floor() as i32;
    let magnitude = value.abs();
    if !(1e-3..1e5).contains(&magnitude) {
        let value_exponent = (magnitude.log10() + 1e-9).floor() as i32;
        let digits = (value_exponent - step_exponent).clamp(0, 6) as usize;
        // Scientific, without trailing zeros in the mantissa: 1e-6, 2.5e-7.
        let text = format!("{value:.digits$e}");
        match text.split_once('e') {
            Some((mantissa, exponent)) if mantissa.contains('.') => {
                let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
                format!("{mantissa}e{exponent}")
            }
            _ => text,
        }
    } else {
        let decimals = (-step_exponent).max(0) as usize;
        format!("{value:.decimals$}")
    }
}

/// The label of the tick at `10^power` on a log axis.
fn decade_label(power: i32) -> String {
    if (0..=4).contains(&power) {
        format!("1{}", "0".repeat(power as usize))
    } else if (-3..0).contains(&power) {
        format!("0.{}1", "0".repeat((-power - 1) as usize))
    } else {
        format!("1e{power}")
    }
}

pub(crate) fn usable(value: f64, log: bool) -> bool {
    value.is_finite() && (!log || value > 0.0)
}

/// One axis: its range in drawing space (log10 of the data when logarithmic) and its
/// ticks (position in drawing space, label).
#[derive(Debug, Clone)]
pub(crate) struct Axis {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    pub(crate) log: bool,
    pub(crate) ticks: Vec<(f64, String)>,
}

impl Axis {
    /// An axis covering `values` (all usable); `None` when there are none.
    pub(crate) fn covering(
        values: impl Iterator<Item = f64> + Clone,
        log: bool,
        target: usize,
    ) -> Option<Self> {
        let min = values.clone().fold(f64::INFINITY, f64::min);
        let max = values.fold(f64::NEG_INFINITY, f64::max);
        if min > max {
            return None;
        }
        if !log {
            let (ticks, step) = nice_ticks(min, max, target);
            return Some(Self {
                lo: ticks[0],
                hi: ticks[ticks.len() - 1],
                log,
                ticks: ticks.iter().map(|&t| (t, tick_label(t, step))).collect(),
            });
        }
        let (mut tmin, mut tmax) = (min.log10(), max.log10());
        if tmax - tmin < 1e-12 {
            tmin -= 0.5;
            tmax += 0.5;
        }
        let (lo_decade, hi_decade) = (tmin.floor() as i32, tmax.ceil() as i32);
        if hi_decade - lo_decade >= 2 {
            // Ticks at powers of ten, every 1, 2, 5, ... decades.
            let step = (nice_step(f64::from(hi_decade - lo_decade), target).round() as i32).max(1);
            let lo = lo_decade.div_euclid(step) * step;
            let hi = -((-hi_decade).div_euclid(step) * step);
            let ticks = (lo..=hi)
                .step_by(step as usize)
                .map(|p| (f64::from(p), decade_label(p)))
                .collect();
            Some(Self {
                lo: f64::from(lo),
                hi: f64::from(hi),
                log,
                ticks,
            })
        } else {
            // Within about a decade: linear 1-2-5 ticks, placed logarithmically.
            let (vmin, vmax) = (10f64.powf(tmin), 10f64.powf(tmax));
            let (ticks, step) = nice_ticks(vmin, vmax, target.saturating_sub(1));
            let ticks: Vec<f64> = ticks.into_iter().filter(|&t| t > 0.0).collect();
            let lo = ticks.first().map_or(vmin, |&t| t.min(vmin)).log10();
            let hi = ticks.last().map_or(vmax, |&t| t.max(vmax)).log10();
            Some(Self {
                lo,
                hi,
                log,
                ticks: ticks
                    .iter()
                    .map(|&t| (t.log10(), tick_label(t, step)))
                    .collect(),
            })
        }
    }

    /// Position of a data value along the axis, 0 at `lo` and 1 at `hi`.
    pub(crate) fn fraction(&self, value: f64) -> f64 {
        let v = if self.log { value.log10() } else { value };
        if self.hi > self.lo {
            (v - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        }
    }

    /// Position of a tick (already in drawing space), 0 at `lo` and 1 at `hi`.
    pub(crate) fn tick_fraction(&self, tick: f64) -> f64 {
        if self.hi > self.lo {
            (tick - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_nice_step(step: f64) -> bool {
        let mantissa = step / 10f64.powf(step.log10().floor());
        [1.0, 2.0, 5.0, 10.0]
            .iter()
            .any(|m| (mantissa - m).abs() < 1e-9)
    }

    #[test]
    fn ticks_are_nice_and_cover_the_range() {
        let ranges = [
            (0.0, 1.0),
            (0.013, 0.087),
            (-3.7, 12.2),
            (1e-7, 3.3e-7),
            (999.0, 1001.0),
            (5.0, 5.0),
            (0.0, 0.0),
            (-1e9, 1e9),
            (0.1, 0.30000000000000004),
        ];
        for (min, max) in ranges {
            let (ticks, step) = nice_ticks(min, max, 6);
            assert!(is_nice_step(step), "step {step} for {min}..{max}");
            assert!(
                ticks.len() >= 3 && ticks.len() <= 13,
                "{ticks:?} for {min}..{max}"
            );
            // Covering, up to rounding noise far below a step.
            let noise = 1e-9 * step;
            assert!(ticks[0] <= min + noise, "{ticks:?} for {min}..{max}");
            assert!(
                *ticks.last().unwrap() >= max - noise,
                "{ticks:?} for {min}..{max}"
            );
            for t in &ticks {
                let k = t / step;
                assert!((k - k.round()).abs() < 1e-6, "{t} not a multiple of {step}");
            }
        }
        let (ticks, step) = nice_ticks(0.0, 1.0, 5);
        assert_eq!(step, 0.2);
        let labels: Vec<String> = ticks.iter().map(|&t| tick_label(t, step)).collect();
        assert_eq!(labels, ["0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!(tick_label(2.5e-7, 5e-8), "2.5e-7");
        assert_eq!(tick_label(300000.0, 100000.0), "3e5");
        assert_eq!(tick_label(1e-6, 2e-7), "1e-6");
    }
}
