//! Axis ranges, tick labels and the handling of unusable samples.

/// Values beyond this magnitude are treated like non-finite ones (a diverged run).
const MAX_ABS: f64 = 1e300;

/// A value that can be drawn: finite and not absurdly large.
pub fn usable(v: f64) -> bool {
    v.is_finite() && v.abs() < MAX_ABS
}

/// Splits a sequence of optional points into unbroken segments.
pub fn segments<P>(points: impl Iterator<Item = Option<P>>) -> Vec<Vec<P>> {
    let mut out: Vec<Vec<P>> = Vec::new();
    let mut current = Vec::new();
    for p in points {
        match p {
            Some(p) => current.push(p),
            None if !current.is_empty() => out.push(std::mem::take(&mut current)),
            None => {}
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// Min and max of the usable values; (inf, -inf) if there are none.
pub fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.filter(|v| usable(*v)).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// [lo, hi] as a time axis: the full span, no margin, guarded against degenerate data.
pub fn full_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = min_max(values);
    if lo < hi && (hi - lo).is_finite() {
        (lo, hi)
    } else {
        padded_range(lo, hi)
    }
}

/// [lo, hi] widened by 5 % per side; a constant (or empty) data set gets a range around it.
pub fn padded_range(lo: f64, hi: f64) -> (f64, f64) {
    if lo > hi || !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let scale = lo.abs().max(hi.abs());
    let span = hi - lo;
    if span <= 1e-9 * scale || span < 1e-280 {
        let center = 0.5 * (lo + hi);
        let half = if scale > 0.0 { (0.1 * scale).max(1e-9) } else { 1.0 };
        return (center - half, center + half);
    }
    let margin = 0.05 * span;
    (lo - margin, hi + margin)
}

/// The padded range of the usable values.
pub fn padded_range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = min_max(values);
    padded_range(lo, hi)
}

/// Tick labels with a precision matching the axis span (scientific for very large/small values).
pub fn tick_formatter(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let step = ((hi - lo) / 10.0).abs().max(f64::MIN_POSITIVE);
    let magnitude = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e5).contains(&magnitude);
    let digits = if scientific {
        (magnitude / step).log10().ceil().clamp(1.0, 6.0) as usize
    } else {
        (-step.log10()).ceil().clamp(0.0, 8.0) as usize
    };
    move |v: &f64| {
        let v = if v.abs() < step * 1e-6 { 0.0 } else { *v };
        if scientific && v != 0.0 {
            format!("{v:.digits$e}")
        } else {
            format!("{v:.digits$}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_guarded() {
        assert_eq!(padded_range(f64::INFINITY, f64::NEG_INFINITY), (-1.0, 1.0));
        assert_eq!(padded_range(0.0, 0.0), (-1.0, 1.0));
        let (lo, hi) = padded_range(2.0, 2.0);
        assert!(lo < 2.0 && hi > 2.0);
        let (lo, hi) = padded_range(0.0, 10.0);
        assert!((lo + 0.5).abs() < 1e-12 && (hi - 10.5).abs() < 1e-12);
        assert_eq!(min_max([1.0, f64::NAN, -2.0, f64::INFINITY].into_iter()), (-2.0, 1.0));
        assert_eq!(segments([Some(1), None, None, Some(2), Some(3), None].into_iter()), vec![vec![1], vec![2, 3]]);
        assert_eq!(full_range([3.0, 1.0, 2.0].into_iter()), (1.0, 3.0));
    }
}
