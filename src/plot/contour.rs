//! Contour lines of a gridded field by marching squares, joined into
//! polylines, and the band index of a value between levels.
//!
//! The potential grids of docs/model.md §8 have `null` (unreachable) cells; a
//! square with any missing corner draws nothing, so no line crosses the
//! edge of the workspace.

use std::collections::HashMap;

/// Where a crossing lies: on the horizontal grid edge from node (r, c) to
/// (r, c+1), or the vertical one from (r, c) to (r+1, c).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Edge {
    H(usize, usize),
    V(usize, usize),
}

/// Isolines `P = level` of `values[row][col]` sampled at `(xs[col],
/// ys[row])`, as polylines in data coordinates. Closed loops repeat their
/// first point at the end.
pub(crate) fn isolines(
    xs: &[f64],
    ys: &[f64],
    values: &[Vec<Option<f64>>],
    level: f64,
) -> Vec<Vec<(f64, f64)>> {
    let value = |r: usize, c: usize| values.get(r).and_then(|row| row.get(c)).copied().flatten();
    let above = |v: f64| v >= level;
    // The crossing point on an edge whose two nodes straddle the level.
    let point = |e: Edge| -> (f64, f64) {
        let ((r0, c0), (r1, c1)) = match e {
            Edge::H(r, c) => ((r, c), (r, c + 1)),
            Edge::V(r, c) => ((r, c), (r + 1, c)),
        };
        let (a, b) = (
            value(r0, c0).unwrap_or(level),
            value(r1, c1).unwrap_or(level),
        );
        let t = if a != b { (level - a) / (b - a) } else { 0.5 };
        (
            xs[c0] + t * (xs[c1] - xs[c0]),
            ys[r0] + t * (ys[r1] - ys[r0]),
        )
    };

    let mut segments: Vec<[Edge; 2]> = Vec::new();
    for r in 0..ys.len().saturating_sub(1) {
        for c in 0..xs.len().saturating_sub(1) {
            let (Some(v00), Some(v01), Some(v11), Some(v10)) = (
                value(r, c),
                value(r, c + 1),
                value(r + 1, c + 1),
                value(r + 1, c),
            ) else {
                continue;
            };
            let (bottom, right, top, left) = (
                Edge::H(r, c),
                Edge::V(r, c + 1),
                Edge::H(r + 1, c),
                Edge::V(r, c),
            );
            let case = (above(v00) as u8)
                | (above(v01) as u8) << 1
                | (above(v11) as u8) << 2
                | (above(v10) as u8) << 3;
            // Corners counter-clockwise: 00 (bit 0), 01 (bit 1), 11 (bit 2), 10 (bit 3).
            match case {
                1 | 14 => segments.push([left, bottom]),
                2 | 13 => segments.push([bottom, right]),
                3 | 12 => segments.push([left, right]),
                4 | 11 => segments.push([right, top]),
                6 | 9 => segments.push([bottom, top]),
                7 | 8 => segments.push([left, top]),
                5 | 10 => {
                    // Saddle: the centre's mean value decides which
                    // diagonal pair of corners is connected.
                    let centre_above = above(0.25 * (v00 + v01 + v11 + v10));
                    let corner00_above = case == 5;
                    if centre_above == corner00_above {
                        segments.push([left, top]);
                        segments.push([bottom, right]);
                    } else {
                        segments.push([left, bottom]);
                        segments.push([right, top]);
                    }
                }
                // 0 and 15: all corners on one side (and no other value
                // fits in four bits).
                _ => {}
            }
        }
    }
    chains(&segments)
        .into_iter()
        .map(|ch| ch.into_iter().map(point).collect())
        .collect()
}

/// Joins segments that share an edge crossing into maximal chains. Each
/// crossing belongs to at most the two squares beside its edge, so the
/// segments form paths and cycles.
fn chains(segments: &[[Edge; 2]]) -> Vec<Vec<Edge>> {
    let mut at: HashMap<Edge, Vec<usize>> = HashMap::with_capacity(2 * segments.len());
    for (i, s) in segments.iter().enumerate() {
        for e in s {
            at.entry(*e).or_default().push(i);
        }
    }
    let mut used = vec![false; segments.len()];
    let mut out = Vec::new();
    // Open chains start at a crossing with one segment; then the cycles.
    let starts: Vec<usize> = (0..segments.len())
        .filter(|&i| segments[i].iter().any(|e| at[e].len() == 1))
        .chain(0..segments.len())
        .collect();
    for first in starts {
        if used[first] {
            continue;
        }
        let s = segments[first];
        let mut head = if at[&s[0]].len() == 1 { s[0] } else { s[1] };
        if at[&s[0]].len() != 1 && at[&s[1]].len() != 1 {
            head = s[0];
        }
        let mut chain = vec![head];
        let mut seg = first;
        loop {
            used[seg] = true;
            let s = segments[seg];
            let next = if s[0] == head { s[1] } else { s[0] };
            chain.push(next);
            head = next;
            match at[&head].iter().find(|&&j| !used[j]) {
                Some(&j) => seg = j,
                None => break,
            }
        }
        out.push(chain);
    }
    out
}

/// The band of `v` among ascending `levels`: 0 below the first level,
/// `levels.len()` at or above the last.
pub(crate) fn band(levels: &[f64], v: f64) -> usize {
    levels.partition_point(|&l| l <= v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::potential::linspace;

    fn grid(
        f: impl Fn(f64, f64) -> Option<f64>,
        n: usize,
    ) -> (Vec<f64>, Vec<f64>, Vec<Vec<Option<f64>>>) {
        let xs = linspace(-1.0, 1.0, n);
        let ys = linspace(-1.0, 1.0, n);
        let v = ys
            .iter()
            .map(|&y| xs.iter().map(|&x| f(x, y)).collect())
            .collect();
        (xs, ys, v)
    }

    #[test]
    fn a_circle_becomes_one_closed_loop_on_the_circle() {
        let (xs, ys, v) = grid(|x, y| Some(x * x + y * y), 61);
        let lines = isolines(&xs, &ys, &v, 0.36);
        assert_eq!(lines.len(), 1);
        let l = &lines[0];
        assert_eq!(l.first(), l.last(), "closed");
        assert!(l.len() > 40);
        for p in l {
            let r = (p.0 * p.0 + p.1 * p.1).sqrt();
            // Linear interpolation of r² on a 1/30 grid: error ≪ the spacing.
            assert!((r - 0.6).abs() < 2e-3, "{p:?} at r = {r}");
        }
    }

    #[test]
    fn a_linear_field_gives_one_straight_open_line_exactly() {
        let (xs, ys, v) = grid(|x, y| Some(2.0 * x - y), 21);
        let lines = isolines(&xs, &ys, &v, 0.3);
        assert_eq!(lines.len(), 1);
        let l = &lines[0];
        assert_ne!(l.first(), l.last());
        for p in l {
            assert!((2.0 * p.0 - p.1 - 0.3).abs() < 1e-12);
        }
        // It runs from one side of the grid to another.
        let on_edge = |p: &(f64, f64)| p.0.abs().max(p.1.abs()) > 1.0 - 1e-12;
        assert!(on_edge(&l[0]) && on_edge(l.last().unwrap()));
    }

    #[test]
    fn missing_cells_stop_lines_and_two_bumps_give_two_loops() {
        // A hole in the middle of the circle's path cuts the loop open.
        let (xs, ys, v) = grid(
            |x, y| (x > 0.4 || y.abs() > 0.2).then_some(x * x + y * y),
            61,
        );
        let lines = isolines(&xs, &ys, &v, 0.36);
        assert_eq!(lines.len(), 1);
        assert_ne!(lines[0].first(), lines[0].last());
        for p in &lines[0] {
            assert!(p.0 > 0.4 - 1e-9 || p.1.abs() > 0.2 - 1.0 / 30.0);
        }
        let (xs, ys, v) = grid(
            |x, y| Some(((x - 0.5).powi(2) + y * y).min((x + 0.5).powi(2) + y * y)),
            81,
        );
        let lines = isolines(&xs, &ys, &v, 0.04);
        assert_eq!(lines.len(), 2);
        assert!(lines.iter().all(|l| l.first() == l.last()));
    }

    #[test]
    fn band_counts_levels_at_or_below() {
        let levels = [1.0, 2.0, 4.0];
        assert_eq!(band(&levels, 0.5), 0);
        assert_eq!(band(&levels, 1.0), 1);
        assert_eq!(band(&levels, 3.9), 2);
        assert_eq!(band(&levels, 4.0), 3);
        assert_eq!(band(&[], 7.0), 0);
    }
}
