//! Tick labels: plotters' own format for numbers (one to five decimals,
//! the fewest that show the tick), without the sign of a tick that lies a
//! rounding error below zero.

use plotters::data::float::FloatPrettyPrinter;

/// The label of the tick at `v`: as plotters writes it (`-0.1`, `0.0`,
/// `0.25`), and zero as `0.0` where the tick's key point came out as
/// `-1e-17` (plotters would write `-0.0`).
pub(super) fn tick(v: &f64) -> String {
    let label = FloatPrettyPrinter {
        allow_scientific: false,
        min_decimal: 1,
        max_decimal: 5,
    }
    .print(*v);
    match label.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => label,
    }
}

#[cfg(test)]
mod tests {
    use super::tick;

    #[test]
    fn zero_has_no_sign_and_other_ticks_keep_plotters_format() {
        assert_eq!(tick(&-1.3877787807814457e-17), "0.0");
        assert_eq!(tick(&-0.0), "0.0");
        assert_eq!(tick(&0.0), "0.0");
        assert_eq!(tick(&-0.1), "-0.1");
        assert_eq!(tick(&-0.05), "-0.05");
        assert_eq!(tick(&0.25), "0.25");
        assert_eq!(tick(&500.0), "500.0");
    }
}
