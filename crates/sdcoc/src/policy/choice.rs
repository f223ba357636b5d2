//! The policy table's marker for inadmissible points and the tie-break between controls
//! (see [`super`]), in a module of their own so that the solvers and the solution format can
//! use them without depending on the lookahead policy.

/// Entry of a policy table at an inadmissible grid point (no control applies there).
pub const NO_CONTROL: u32 = u32::MAX;

/// Picks a control from action values `q` by the documented tie-break: among
/// `{u : max q - q[u] <= epsilon}`, the closest index to `neutral`, ties toward the smaller
/// index.
///
/// ```
/// use sdcoc::policy::choose;
/// assert_eq!(choose(&[1.0, 1.0, 1.0], 1, 1e-9), 1);
/// assert_eq!(choose(&[2.0, 1.0, 2.0], 1, 1e-9), 0);
/// assert_eq!(choose(&[1.0, 1.0, 3.0], 0, 1e-9), 2);
/// ```
pub fn choose(q: &[f64], neutral: usize, epsilon: f64) -> usize {
    let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut pick = usize::MAX;
    let mut pick_dist = usize::MAX;
    for (u, &qu) in q.iter().enumerate() {
        if best - qu <= epsilon {
            let dist = u.abs_diff(neutral);
            if dist < pick_dist {
                pick = u;
                pick_dist = dist;
            }
        }
    }
    if pick == usize::MAX { neutral } else { pick }
}
