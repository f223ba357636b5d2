//! Node-major values and expectations of one part of a block during a pass: the part's own
//! nodes, updated in place, and read-only ghost copies of the other part's nodes it reads.

/// One part of a block during a pass: its own nodes `lo..lo + len` (node-major values and
/// expectations of that range, updated in place) and the ghost copies of the other nodes
/// it reads (node-major, starting at node `glo`: values copied, expectations re-summed, before
/// the pass).
pub(super) struct Part<'a> {
    pub(super) nw: usize,
    pub(super) lo: usize,
    pub(super) len: usize,
    pub(super) v: &'a mut [f64],
    pub(super) ev: &'a mut [f64],
    pub(super) glo: usize,
    pub(super) gv: &'a [f64],
    pub(super) gev: &'a mut [f64],
}

impl Part<'_> {
    /// Read access to the part's current values.
    #[inline(always)]
    pub(super) fn view(&self) -> View<'_> {
        View {
            nw: self.nw,
            lo: self.lo,
            len: self.len,
            v: self.v,
            ev: self.ev,
            glo: self.glo,
            gv: self.gv,
            gev: self.gev,
        }
    }
}

/// Read access to node-major values `v` and expectations `ev`: nodes `lo..lo + len` from the
/// own slices, the others from the ghost slices (which start at node `glo`).
#[derive(Clone, Copy)]
pub(super) struct View<'a> {
    pub(super) nw: usize,
    pub(super) lo: usize,
    pub(super) len: usize,
    pub(super) v: &'a [f64],
    pub(super) ev: &'a [f64],
    pub(super) glo: usize,
    pub(super) gv: &'a [f64],
    pub(super) gev: &'a [f64],
}

impl<'a> View<'a> {
    /// All of `v` and `ev` (no ghost).
    pub(super) fn whole(nw: usize, v: &'a [f64], ev: &'a [f64]) -> Self {
        View {
            nw,
            lo: 0,
            len: v.len() / nw,
            v,
            ev,
            glo: 0,
            gv: &[],
            gev: &[],
        }
    }

    /// `V(node, w_i)` of an own node.
    #[inline(always)]
    pub(super) fn own(&self, node: usize, i: usize) -> f64 {
        self.v[(node - self.lo) * self.nw + i]
    }

    /// `EV_i(node)`.
    #[inline(always)]
    pub(super) fn ev(&self, node: usize, i: usize) -> f64 {
        let (slice, first) = self.ev_plane(node);
        slice[(node - first) * self.nw + i]
    }

    /// The expectations slice holding `node` and the node it starts at.
    #[inline(always)]
    pub(super) fn ev_plane(&self, node: usize) -> (&'a [f64], usize) {
        if node.wrapping_sub(self.lo) < self.len {
            (self.ev, self.lo)
        } else {
            (self.gev, self.glo)
        }
    }

    /// `V(node, .)`.
    #[inline(always)]
    pub(super) fn v_row(&self, node: usize) -> &'a [f64] {
        let nw = self.nw;
        if node.wrapping_sub(self.lo) < self.len {
            &self.v[(node - self.lo) * nw..(node - self.lo + 1) * nw]
        } else {
            &self.gv[(node - self.glo) * nw..(node - self.glo + 1) * nw]
        }
    }
}
