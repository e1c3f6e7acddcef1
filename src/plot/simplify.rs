//! Polyline simplification (Ramer–Douglas–Peucker) in pixel units.
//!
//! A 5 s simulation at 1 ms is 5000 samples, most of which a 700-pixel
//! chart cannot show apart. Keeping only the samples that move the drawn
//! line by more than a fraction of a pixel keeps the SVG small while every
//! vertex drawn is still a sample of the data.

/// The subsequence of `points` (always keeping the first and last) such
/// that every dropped point lies within `tol_px` pixels of the kept
/// polyline, where one pixel is `unit.0` data units along x and `unit.1`
/// along y.
pub(crate) fn simplify(points: &[(f64, f64)], unit: (f64, f64), tol_px: f64) -> Vec<(f64, f64)> {
    if points.len() <= 2 {
        return points.to_vec();
    }
    let px = |p: (f64, f64)| (p.0 / unit.0, p.1 / unit.1);
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    // Explicit stack instead of recursion: depth stays bounded on any input.
    let mut stack = vec![(0usize, points.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (px(points[a]), px(points[b]));
        let (far, dist) = ((a + 1)..b)
            .map(|i| (i, segment_distance(px(points[i]), pa, pb)))
            .fold(
                (a, -1.0),
                |best, cur| if cur.1 > best.1 { cur } else { best },
            );
        if dist > tol_px {
            keep[far] = true;
            stack.push((a, far));
            stack.push((far, b));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(*p))
        .collect()
}

/// Distance from `p` to the segment `a`–`b`.
pub(crate) fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((p.0 - a.0 - t * dx).powi(2) + (p.1 - a.1 - t * dy).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distance_to_polyline(p: (f64, f64), line: &[(f64, f64)]) -> f64 {
        line.windows(2)
            .map(|w| segment_distance(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn every_dropped_sample_stays_within_the_tolerance_and_most_are_dropped() {
        // A damped spiral like a settling end-point, 5000 samples, with
        // anisotropic pixel units (as in a time-series chart).
        let pts: Vec<(f64, f64)> = (0..5000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                let r = (-t).exp();
                (t + 0.02 * r * (9.0 * t).cos(), 0.3 * r * (9.0 * t).sin())
            })
            .collect();
        let unit = (5.0 / 800.0, 0.6 / 300.0);
        let kept = simplify(&pts, unit, 0.3);
        assert_eq!(kept.first(), pts.first());
        assert_eq!(kept.last(), pts.last());
        assert!(kept.len() < pts.len() / 10, "kept {}", kept.len());
        let px: Vec<_> = kept.iter().map(|p| (p.0 / unit.0, p.1 / unit.1)).collect();
        for p in &pts {
            let d = distance_to_polyline((p.0 / unit.0, p.1 / unit.1), &px);
            assert!(d <= 0.3 + 1e-9, "{p:?} is {d} px off");
        }
        // Kept points are samples, in order.
        let mut it = pts.iter();
        for k in &kept {
            assert!(it.any(|p| p == k));
        }
    }

    #[test]
    fn a_straight_line_keeps_only_its_ends_and_short_inputs_pass_through() {
        let line: Vec<_> = (0..100).map(|i| (i as f64, 2.0 * i as f64)).collect();
        assert_eq!(simplify(&line, (1.0, 1.0), 0.1), vec![line[0], line[99]]);
        assert_eq!(simplify(&line[..2], (1.0, 1.0), 0.1), line[..2].to_vec());
        assert!(simplify(&[], (1.0, 1.0), 0.1).is_empty());
        // A sharp corner survives.
        let corner = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (2.0, 2.0)];
        assert_eq!(
            simplify(&corner, (0.01, 0.01), 0.5),
            vec![(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]
        );
    }
}
