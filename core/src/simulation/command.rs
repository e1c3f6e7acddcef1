//! A time-varying tension command: values at instants, linear between
//! them, then a constant terminal tension (docs/model.md §22). It is the
//! input signal of [`simulate_command`](super::simulate_command); a
//! tracking plan produces one, and the bridge plays one on a rig.

use nalgebra::Vector6;

/// `tension[k]` at `t[k]` (`t[0] = 0`, increasing, the last = `T`), linear
/// in time between instants, and `terminal` for `t > T`: a step at `T` from
/// the last instant's value to the constant internal force the arm rests
/// under.
#[derive(Debug, Clone, PartialEq)]
pub struct TensionCommand {
    /// Command instants \[s\].
    pub t: Vec<f64>,
    /// The tension at each instant \[N\].
    pub tension: Vec<Vector6<f64>>,
    /// The constant tension from `T` on \[N\].
    pub terminal: Vector6<f64>,
}

impl TensionCommand {
    /// The command of its wire arrays (a plan response's `command`), as
    /// they are: no check of lengths or values.
    pub fn from_arrays(t: &[f64], tension: &[[f64; 6]], terminal: &[f64; 6]) -> TensionCommand {
        TensionCommand {
            t: t.to_vec(),
            tension: tension.iter().map(|a| Vector6::from(*a)).collect(),
            terminal: Vector6::from(*terminal),
        }
    }

    /// The arrival time `T`, the last instant.
    pub fn arrival(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }

    /// The breaks of the command as pieces of a right-hand side
    /// (`integrate_piecewise`): piece `k < K` is the segment
    /// `[t_k, t_{k+1}]`, piece `K` the terminal hold.
    pub fn breaks(&self) -> &[f64] {
        self.t.get(1..).unwrap_or(&[])
    }

    /// The tension on piece `k` at `t`: the segment's linear interpolation
    /// (extended to its closed ends, so each piece is smooth up to its
    /// breaks), or `terminal` on the last piece.
    pub fn on_piece(&self, k: usize, t: f64) -> Vector6<f64> {
        match (self.t.get(k), self.t.get(k + 1)) {
            (Some(&t0), Some(&t1)) => {
                let s = (t - t0) / (t1 - t0);
                self.tension[k] * (1.0 - s) + self.tension[k + 1] * s
            }
            _ => self.terminal,
        }
    }

    /// The tension at `t`: linear between instants on `[0, T]` (the last
    /// instant's value at `T` itself), `terminal` after `T`, the first
    /// instant's value before 0.
    pub fn at(&self, t: f64) -> Vector6<f64> {
        if t > self.arrival() {
            return self.terminal;
        }
        let k = self.t.partition_point(|&tk| tk <= t).saturating_sub(1);
        if k + 1 >= self.t.len() {
            return self.tension.last().copied().unwrap_or(self.terminal);
        }
        self.on_piece(k, t.max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_between_instants_then_terminal() {
        let c = TensionCommand {
            t: vec![0.0, 0.1, 0.2],
            tension: vec![
                Vector6::repeat(10.0),
                Vector6::repeat(20.0),
                Vector6::repeat(40.0),
            ],
            terminal: Vector6::repeat(5.0),
        };
        assert_eq!(c.arrival(), 0.2);
        assert_eq!(c.breaks(), &[0.1, 0.2]);
        assert!((c.at(0.05)[0] - 15.0).abs() < 1e-12);
        assert!((c.at(0.15)[3] - 30.0).abs() < 1e-12);
        assert_eq!(c.at(0.2)[0], 40.0);
        assert_eq!(c.at(0.2 + 1e-12)[0], 5.0);
        assert_eq!(c.at(-1.0)[0], 10.0);
        // Pieces agree with `at` inside and are extended to their ends.
        assert_eq!(c.on_piece(1, 0.2)[0], 40.0);
        assert_eq!(c.on_piece(2, 0.2)[0], 5.0);
        assert!((c.on_piece(0, 0.07) - c.at(0.07)).norm() < 1e-12);
    }
}
