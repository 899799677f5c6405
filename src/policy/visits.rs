//! Expected visits of each product state under a policy: the occupancy
//! `x(w) = [w = v0] + Σ_v x(v) Σ_a π(a | v) P(w | v, a)` of the chain the policy induces
//! ([`crate::sparse::chain::visits`]).

use super::evaluate::{Distribution, Induced, induced};
use crate::product::ProductMdp;

/// Visits of every product state (0 where the policy never goes).
pub fn visits<D: Distribution + ?Sized>(p: &ProductMdp, dist: &D) -> Result<Vec<f64>, String> {
    let Induced { order, chain } = induced(p, dist)?;
    let mut b = vec![0.0; order.len()];
    b[0] = 1.0;
    let local = crate::sparse::chain::visits(&chain, &b)?;
    let mut x = vec![0.0; p.n_states()];
    for (a, &v) in order.iter().enumerate() {
        x[v as usize] = local[a];
    }
    Ok(x)
}
