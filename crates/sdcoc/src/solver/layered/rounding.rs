//! The rounding floor of the layered stopping rule (see [`GaussSeidelPlan::rounding_floor`]):
//! why a layer at `delta = 1` can stall above `epsilon` on a graded grid, and the level below
//! which a pass's change is rounding noise.

use super::parts::Parts;
use super::plan::{Block, GaussSeidelPlan};
use super::view::View;

impl GaussSeidelPlan {
    /// The rounding noise of the change of a pass on block `blk` at the current values: the
    /// largest, over the block's admissible states and their (near-)maximizing controls, of
    /// `ROUNDING_ULPS * f64::EPSILON * (|r| + delta (|sum| + s |V|)) / (1 - delta s)`.
    ///
    /// The backup with the self-loop removed, `(r + delta (sum - s V)) / (1 - delta s)`,
    /// subtracts `s V` from `sum ~ V`: the numerator's absolute rounding error is a few ulp
    /// of `V`, and the division amplifies it by `1 / (1 - delta s)` (the same holds for the
    /// compiled evaluation records). So once the values are right to that level, a pass
    /// still changes a state by up to that much (forward passes re-sum the expectations,
    /// backward passes update them incrementally, so the two see other roundings and the
    /// state flips between two values), and where a step moves the state by a small part of
    /// a large cell (`s` near 1: graded grids at `delta = 1`) that exceeds a small
    /// `epsilon`; the stopping rule would never fire. Plain value iteration measures the
    /// Bellman residual instead, which is not amplified.
    pub(super) fn rounding_floor(&self, blk: &Block, parts: &Parts, delta: f64) -> f64 {
        const ROUNDING_ULPS: f64 = 4.0;
        let two = parts.bufs.len() == 2;
        let nw = self.n_w;
        let mut floor: f64 = 0.0;
        for (p, buf) in parts.bufs.iter().enumerate() {
            let nodes = if two { &blk.parts[p][0] } else { &blk.order[0] };
            let view = View {
                nw,
                lo: buf.lo,
                len: buf.len,
                v: &buf.v,
                ev: &buf.ev,
                glo: buf.glo,
                gv: &buf.gv,
                gev: &buf.gev,
            };
            for &k in nodes {
                let k = k as usize;
                for i in 0..nw {
                    if !self.state_ok[k * nw + i] {
                        continue;
                    }
                    let own = view.own(k, i).abs();
                    // (q, noise) of a control; controls within their noise of the best
                    // count (the max may pick any of them).
                    let each = |u: usize| {
                        let (r, sum, sw) = self.parts(k, i, u, &view);
                        let a = delta * sw;
                        let q = self.q(k, i, u, delta, &view);
                        let noise = if sw > 0.0 && a < 1.0 {
                            (r.abs() + delta * (sum.abs() + sw * own)) / (1.0 - a)
                        } else {
                            r.abs() + delta * sum.abs()
                        };
                        (q, ROUNDING_ULPS * f64::EPSILON * noise)
                    };
                    let best = (0..self.m)
                        .map(|u| each(u).0)
                        .fold(f64::NEG_INFINITY, f64::max);
                    let state = (0..self.m)
                        .map(each)
                        .filter(|&(q, noise)| q >= best - noise)
                        .fold(0.0, |m: f64, (_, noise)| m.max(noise));
                    floor = floor.max(state);
                }
            }
        }
        floor
    }
}
