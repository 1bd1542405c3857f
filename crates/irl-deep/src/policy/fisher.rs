//! TRPO's exact Fisher-vector product F v of the mean KL, through one JVP and one VJP of
//! the policy network.

use ndarray::{Array2, ArrayView2};

use super::dist::log_softmax_into;
use super::{ActionSpace, Policy};
use crate::nn::Workspace;

impl Policy {
    /// The Fisher information of the mean KL at the current parameters on inputs `x`, as an
    /// operator: `F v = (1/N) Σᵢ Jᵢᵀ Mᵢ Jᵢ v`, the Hessian of `mean KL(π_θ ‖ π_{θ+δ})` at δ = 0.
    /// Categorical: `M = diag p − ppᵀ` over logits; Gaussian: `diag 1/σ²` on the mean and
    /// `2·I` on the log-std block.
    pub fn fisher(&self, x: ArrayView2<'_, f64>) -> Fisher<'_> {
        let mut ws = self.net.workspace();
        let out = self.net.forward(x, &mut ws);
        let batch = x.nrows();
        let m = match self.space {
            ActionSpace::Discrete(_) => {
                let mut p = Array2::zeros(out.dim());
                for (z, o) in out.rows().into_iter().zip(p.rows_mut()) {
                    log_softmax_into(z, o);
                }
                p.mapv_inplace(f64::exp);
                p
            }
            ActionSpace::Continuous { .. } => {
                Array2::from_shape_fn((1, out.ncols()), |(_, j)| (-2.0 * self.log_std[j]).exp())
            }
        };
        Fisher {
            policy: self,
            ws,
            m,
            u: Array2::zeros((batch, self.space.n_outputs())),
        }
    }
}

/// The Fisher-vector-product operator of [`Policy::fisher`] (forward pass done once).
pub struct Fisher<'p> {
    policy: &'p Policy,
    ws: Workspace,
    /// Probabilities `(batch, n)` or inverse variances `(1, d)`.
    m: Array2<f64>,
    u: Array2<f64>,
}

impl Fisher<'_> {
    /// `out = F v` (both of length [`Policy::n_params`]).
    pub fn apply(&mut self, v: &[f64], out: &mut [f64]) {
        let pol = self.policy;
        let n_net = pol.net.n_params();
        assert_eq!(v.len(), pol.n_params(), "Fisher: vector length");
        assert_eq!(out.len(), pol.n_params(), "Fisher: output length");
        let batch = self.u.nrows();
        let inv_n = 1.0 / batch.max(1) as f64;
        let t = pol.net.jvp(&mut self.ws, &v[..n_net]);
        match pol.space {
            ActionSpace::Discrete(_) => {
                for ((t, p), mut u) in t
                    .rows()
                    .into_iter()
                    .zip(self.m.rows())
                    .zip(self.u.rows_mut())
                {
                    let pt: f64 = t.iter().zip(p.iter()).map(|(a, b)| a * b).sum();
                    for j in 0..t.len() {
                        u[j] = p[j] * (t[j] - pt) * inv_n;
                    }
                }
            }
            ActionSpace::Continuous { .. } => {
                let iv = self.m.row(0);
                for (t, mut u) in t.rows().into_iter().zip(self.u.rows_mut()) {
                    for j in 0..t.len() {
                        u[j] = t[j] * iv[j] * inv_n;
                    }
                }
                for (o, x) in out[n_net..].iter_mut().zip(&v[n_net..]) {
                    *o = 2.0 * x;
                }
            }
        }
        pol.net
            .vjp(&mut self.ws, self.u.view(), &mut out[..n_net], None);
    }
}
