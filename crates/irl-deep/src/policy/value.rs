//! The state-value network of PPO, TRPO and the adversarial generators.

use ndarray::{ArrayView1, ArrayView2, Axis};
use rand::Rng;

use crate::nn::{Init, Mlp, Workspace};

/// A state-value MLP (one output; SB3 / CleanRL init: orthogonal, gains √2 and 1).
#[derive(Clone, Debug, PartialEq)]
pub struct ValueNet {
    /// The MLP `obs_dim` → hidden → 1.
    pub net: Mlp,
}

impl ValueNet {
    /// A value network for `obs_dim` inputs with the given hidden sizes.
    pub fn new<R: Rng + ?Sized>(obs_dim: usize, hidden: &[usize], rng: &mut R) -> Self {
        let mut sizes = vec![obs_dim];
        sizes.extend_from_slice(hidden);
        sizes.push(1);
        Self {
            net: Mlp::new(&sizes, Init::value(), rng),
        }
    }

    /// V(xᵢ) for network inputs `x` `(batch, obs_dim)`.
    pub fn forward<'w>(
        &self,
        x: ArrayView2<'_, f64>,
        ws: &'w mut Workspace,
    ) -> ArrayView1<'w, f64> {
        let out = self.net.forward(x, ws);
        out.index_axis_move(Axis(1), 0)
    }

    /// After [`ValueNet::forward`]: the gradient of `Σᵢ dv[i]·V(xᵢ)` into `grad` (overwritten).
    pub fn backward(&self, ws: &mut Workspace, dv: ArrayView1<'_, f64>, grad: &mut [f64]) {
        let dout = dv.insert_axis(Axis(1));
        self.net.vjp(ws, dout, grad, None);
    }
}
