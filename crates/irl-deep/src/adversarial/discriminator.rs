//! GAIL's discriminator D_φ(s, a) = σ(z_φ(s, a)) = p(learner | s, a): an MLP giving the logit,
//! trained by cross-entropy between learner samples and demonstration samples (Adam).

use ndarray::{Array2, ArrayView2, Axis, concatenate};
use rand::Rng;

#[cfg(doc)]
use crate::adversarial::interpolates;
use crate::adversarial::{discriminator_loss, side_accuracies};
use crate::checkpoint::{State, Stateful};
use crate::nn::{Adam, AdamConfig, Init, Mlp, Workspace};

/// An MLP logit with its optimiser and scratch buffers.
#[derive(Clone, Debug)]
pub struct Discriminator {
    /// z_φ: inputs → hidden → the logit.
    pub net: Mlp,
    adam: Adam,
    ws: Workspace,
    grad: Vec<f64>,
    /// L2 weight decay added to the cross-entropy (0 = none).
    pub weight_decay: f64,
    /// Weight λ of the gradient penalty (λ/2)·E‖∇_x z(x̂)‖² (0 = none; see [`Self::step`]).
    pub grad_penalty: f64,
    /// Accuracy on the learner's and the teacher's rows of the last loss evaluation.
    pub last_accuracies: (f64, f64),
}

impl Discriminator {
    /// `n_in` inputs → `hidden` → 1 logit; torch's default (uniform) init as imitation's nets.
    pub fn new<R: Rng + ?Sized>(
        n_in: usize,
        hidden: &[usize],
        lr: f64,
        weight_decay: f64,
        rng: &mut R,
    ) -> Self {
        let mut sizes = vec![n_in];
        sizes.extend_from_slice(hidden);
        sizes.push(1);
        let net = Mlp::new(&sizes, Init::Uniform, rng);
        let n = net.n_params();
        Discriminator {
            adam: Adam::new(
                n,
                AdamConfig {
                    lr,
                    ..AdamConfig::default()
                },
            ),
            ws: net.workspace(),
            grad: vec![0.0; n],
            net,
            weight_decay,
            grad_penalty: 0.0,
            last_accuracies: (f64::NAN, f64::NAN),
        }
    }

    /// Logits z for the rows of `x`.
    pub fn logits(&mut self, x: ArrayView2<'_, f64>) -> Vec<f64> {
        self.net.forward(x, &mut self.ws).column(0).to_vec()
    }

    /// The cross-entropy (learner rows `x_l`, teacher rows `x_t`) plus ½·decay·‖φ‖², its
    /// gradient in `grad` (len n_params); returns (loss, accuracy).
    pub fn loss_and_grad(
        &mut self,
        x_l: ArrayView2<'_, f64>,
        x_t: ArrayView2<'_, f64>,
        grad: &mut [f64],
    ) -> (f64, f64) {
        let nl = x_l.nrows();
        let x = concatenate(Axis(0), &[x_l, x_t]).expect("same input width");
        let z = self.net.forward(x.view(), &mut self.ws).column(0).to_vec();
        let mut dz = vec![0.0; z.len()];
        let (dl, dt) = dz.split_at_mut(nl);
        let (mut loss, acc) = discriminator_loss(&z[..nl], &z[nl..], dl, dt);
        self.last_accuracies = side_accuracies(&z[..nl], &z[nl..]);
        let dout = Array2::from_shape_vec((z.len(), 1), dz).expect("column");
        self.net.vjp(&mut self.ws, dout.view(), grad, None);
        if self.weight_decay > 0.0 {
            let p = self.net.params();
            loss += 0.5 * self.weight_decay * p.iter().map(|v| v * v).sum::<f64>();
            for (g, v) in grad.iter_mut().zip(p) {
                *g += self.weight_decay * v;
            }
        }
        (loss, acc)
    }

    /// (λ/2)·mean_r ‖∇_x z(x̂_r)‖² over the rows of `x_hat`, its gradient added to `grad`.
    pub fn penalty_and_grad(&mut self, x_hat: ArrayView2<'_, f64>, grad: &mut [f64]) -> f64 {
        let c = vec![self.grad_penalty / x_hat.nrows().max(1) as f64; x_hat.nrows()];
        self.net.input_grad_penalty(x_hat, &c, &mut self.ws, grad)
    }

    /// One Adam step on the cross-entropy, plus the gradient penalty at the rows of `x_hat`
    /// (None: no penalty; the caller passes [`interpolates`] of the two batches when
    /// `grad_penalty` > 0); returns the cross-entropy and accuracy before the step.
    pub fn step(
        &mut self,
        x_l: ArrayView2<'_, f64>,
        x_t: ArrayView2<'_, f64>,
        x_hat: Option<ArrayView2<'_, f64>>,
    ) -> (f64, f64) {
        let mut g = std::mem::take(&mut self.grad);
        let out = self.loss_and_grad(x_l, x_t, &mut g);
        if let Some(x_hat) = x_hat {
            self.penalty_and_grad(x_hat, &mut g);
        }
        self.adam.step(self.net.params_mut(), &mut g);
        self.grad = g;
        out
    }
}

impl Stateful for Discriminator {
    fn save_state(&self, key: &str, s: &mut State) {
        self.net.save_state(&format!("{key}.net"), s);
        self.adam.save_state(&format!("{key}.adam"), s);
        let (l, t) = self.last_accuracies;
        s.put(&format!("{key}.last_accuracies"), &[l, t]);
    }
    fn load_state(&mut self, key: &str, s: &State) -> irl::Result<()> {
        self.net.load_state(&format!("{key}.net"), s)?;
        self.adam.load_state(&format!("{key}.adam"), s)?;
        let a = s.floats(&format!("{key}.last_accuracies"), 2)?;
        self.last_accuracies = (a[0], a[1]);
        Ok(())
    }
}
