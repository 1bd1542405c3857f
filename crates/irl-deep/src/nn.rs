//! A small multilayer perceptron on `ndarray` (f64) with hand-written derivatives.
//!
//! Why not a framework: TRPO needs exact Fisher-vector products (`Jᵀ M J v`), which need a
//! forward-mode derivative (JVP) next to the usual reverse-mode one (VJP). No Rust framework
//! gives cheap second-order products, and at the sizes used here (two hidden layers of 64,
//! batches of 64–4096) this explicit version is faster than the framework ones anyway.
//!
//! Layout: all parameters live in one flat `Vec<f64>` (easy for Adam, conjugate gradients and
//! line searches); layer `i` is a view into it: its weight `(out, in)` row-major (the torch /
//! safetensors layout), then its bias `(out,)`. Activations ([`Activation`]): tanh (the
//! on-policy learners', SB3's PPO default) or ReLU (SB3's SAC / TD3 / DQN default) between
//! layers, none after the last. Activations live in a [`Workspace`] that is reused between calls, so the
//! training loop does not allocate.
//!
//! Precision ([`Precision`]): the parameters are always f64 (what optimisers, files and
//! checkpoints see); a network set to [`Precision::F32`] runs its forward and reverse passes on
//! an f32 copy of them, made once after each change, with f32 activations. That halves the
//! bytes and doubles the SIMD lanes of the matrix products, which is most of an off-policy
//! update at 256 × 256 (docs/design/defaults.md). The passes' inputs and outputs stay f64.
//! TRPO's Fisher-vector products ([`Mlp::jvp`]) and the discriminator's gradient penalty
//! keep f64 throughout.

use ndarray::linalg::general_mat_mul;
use ndarray::{Array2, ArrayView1, ArrayView2, ArrayViewMut2, Axis, LinalgScalar};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use std::sync::OnceLock;

/// tanh as `1 − 2/(e^{2x} + 1)` with an inlined, branch-free `exp` (so that loops over slices
/// vectorise; see [`tanh_inplace`]): cheaper than libm's `tanh` (docs/design/defaults.md).
///
/// Accuracy (measured against `f64::tanh` on [−20, 20], see the tests): absolute error
/// ≤ 4.5e-16 everywhere, relative error ≤ 2.5e-15 for |x| ≥ 0.1 (near 0 the relative error
/// grows like 2e-16/|x|, which does not matter for an activation whose output feeds a linear
/// layer: what the next layer sees is the absolute error). |x| ≥ 20 gives exactly ±1
/// (tanh(20) rounds to 1), ±inf gives ±1, NaN gives NaN.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    let x = x.clamp(-20.0, 20.0);
    1.0 - 2.0 / (exp_small(2.0 * x) + 1.0)
}

/// e^x for |x| ≤ 40 (no overflow handling needed there): x = n ln 2 + r with |r| ≤ ln2/2
/// (n by the round-to-nearest magic constant, ln 2 in two parts), e^r by its Taylor series to
/// degree 13 (truncation < 1e-17), 2^n built in the exponent bits. Relative error ≤ 2.3e-16.
/// Written without `mul_add` so the result is the same with and without FMA hardware.
#[inline(always)]
fn exp_small(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5·2^52
    let t = x * std::f64::consts::LOG2_E + MAGIC;
    let n = t - MAGIC;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    const C: [f64; 12] = [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
    ];
    let mut p = 1.0 / 6_227_020_800.0;
    for c in C {
        p = p * r + c;
    }
    p = p * r + 1.0;
    // t's low mantissa bits hold n (two's complement): 2^n = bits (n + 1023) << 52.
    let bits = t.to_bits().wrapping_sub(MAGIC.to_bits()).wrapping_add(1023) << 52;
    p * f64::from_bits(bits)
}

/// [`tanh`] over a slice, in place; uses AVX2 when the CPU has it (same results bit for bit:
/// the code has no fused multiply-adds, so only the vector width changes).
pub fn tanh_inplace(xs: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { tanh_avx2(xs) };
            return;
        }
    }
    for x in xs.iter_mut() {
        *x = tanh(*x);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn tanh_avx2(xs: &mut [f64]) {
    for x in xs.iter_mut() {
        *x = tanh(*x);
    }
}

/// How to draw the initial weights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Init {
    /// Orthogonal weights (as `torch.nn.init.orthogonal_`) scaled by `hidden_gain` for the
    /// hidden layers and `last_gain` for the output layer; zero biases. SB3 / CleanRL use
    /// √2 for hidden layers, 0.01 for a policy head and 1 for a value head.
    Orthogonal {
        /// Gain of the hidden layers' weights.
        hidden_gain: f64,
        /// Gain of the output layer's weights.
        last_gain: f64,
    },
    /// torch's `nn.Linear` default: weights and biases uniform in ±1/√fan_in.
    Uniform,
}

impl Init {
    /// Orthogonal, gains √2 (hidden) and 0.01 (head): the SB3 / CleanRL policy init.
    pub fn policy() -> Self {
        Init::Orthogonal {
            hidden_gain: std::f64::consts::SQRT_2,
            last_gain: 0.01,
        }
    }
    /// Orthogonal, gains √2 (hidden) and 1 (head): the SB3 / CleanRL value-function init.
    pub fn value() -> Self {
        Init::Orthogonal {
            hidden_gain: std::f64::consts::SQRT_2,
            last_gain: 1.0,
        }
    }
}

/// The nonlinearity between layers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Activation {
    /// tanh; its derivative is 1 − h² of the output h.
    #[default]
    Tanh,
    /// max(0, x); its derivative is 1 where the output h > 0, else 0.
    Relu,
}

impl Activation {
    /// The name in files' metadata (`activation`): `tanh` or `relu`.
    pub fn name(self) -> &'static str {
        match self {
            Activation::Tanh => "tanh",
            Activation::Relu => "relu",
        }
    }

    /// The activation of a metadata name.
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "tanh" => Some(Activation::Tanh),
            "relu" => Some(Activation::Relu),
            _ => None,
        }
    }

    /// The derivative at an output `h` of this activation.
    #[inline(always)]
    fn deriv<T: Real>(self, h: T) -> T {
        match self {
            Activation::Tanh => T::one() - h * h,
            Activation::Relu => {
                if h > T::zero() {
                    T::one()
                } else {
                    T::zero()
                }
            }
        }
    }
}

/// The arithmetic the passes run in: f64 or f32 ([`Precision`]).
pub(crate) trait Real: LinalgScalar + PartialOrd + Send + Sync + std::fmt::Debug {
    /// The activation, in place.
    fn activate(a: Activation, xs: &mut [Self]);
    /// out[j] = Σ_r x[r, j], for a bias's gradient.
    fn column_sums(x: &ArrayView2<'_, Self>, out: &mut [Self]);
    /// c ← a b + β c.
    fn matmul(
        a: &ArrayView2<'_, Self>,
        b: &ArrayView2<'_, Self>,
        beta: Self,
        c: &mut ArrayViewMut2<'_, Self>,
    );
}

impl Real for f64 {
    fn activate(a: Activation, xs: &mut [f64]) {
        match a {
            Activation::Tanh => tanh_inplace(xs),
            Activation::Relu => xs.iter_mut().for_each(|x| *x = x.max(0.0)),
        }
    }
    /// Each column summed by ndarray, in the order every f64 result was made with.
    fn column_sums(x: &ArrayView2<'_, f64>, out: &mut [f64]) {
        for (g, col) in out.iter_mut().zip(x.axis_iter(Axis(1))) {
            *g = col.sum();
        }
    }
    /// matrixmultiply's (through ndarray), which every f64 result was made with.
    fn matmul(
        a: &ArrayView2<'_, f64>,
        b: &ArrayView2<'_, f64>,
        beta: f64,
        c: &mut ArrayViewMut2<'_, f64>,
    ) {
        general_mat_mul(1.0, a, b, beta, c);
    }
}

impl Real for f32 {
    fn activate(a: Activation, xs: &mut [f32]) {
        match a {
            Activation::Tanh => xs.iter_mut().for_each(|x| *x = x.tanh()),
            Activation::Relu => xs.iter_mut().for_each(|x| *x = x.max(0.0)),
        }
    }
    /// Row by row (x is row-major): the inner loop runs along memory and vectorises.
    fn column_sums(x: &ArrayView2<'_, f32>, out: &mut [f32]) {
        out.fill(0.0);
        for row in x.rows() {
            for (g, &v) in out.iter_mut().zip(row) {
                *g += v;
            }
        }
    }
    /// The `gemm` crate's, single-threaded (the learners run independent passes side by side
    /// instead): its AVX-512 kernels beat matrixmultiply's AVX2 ones at every shape of a
    /// 256 × 256 update, most on the thin ones (a one-output layer, a batch of one).
    fn matmul(
        a: &ArrayView2<'_, f32>,
        b: &ArrayView2<'_, f32>,
        beta: f32,
        c: &mut ArrayViewMut2<'_, f32>,
    ) {
        let ((m, k), (k2, n)) = (a.dim(), b.dim());
        assert!(
            k == k2 && c.dim() == (m, n),
            "matmul: shapes {:?} {:?} {:?}",
            a.dim(),
            b.dim(),
            c.dim()
        );
        let (sa, sb) = (a.strides(), b.strides());
        let (sc0, sc1) = (c.strides()[0], c.strides()[1]);
        // SAFETY: each pointer and its (row, column) strides describe its view's memory, as
        // ndarray guarantees for a view of these dimensions; `c` is borrowed mutably, so it
        // aliases neither input; `gemm` reads c only when β ≠ 0 (`read_dst`).
        unsafe {
            gemm::gemm(
                m,
                n,
                k,
                c.as_mut_ptr(),
                sc1,
                sc0,
                beta != 0.0,
                a.as_ptr(),
                sa[1],
                sa[0],
                b.as_ptr(),
                sb[1],
                sb[0],
                beta,
                1.0,
                false,
                false,
                false,
                gemm::Parallelism::None,
            );
        }
    }
}

/// The arithmetic of a network's forward and reverse passes (its parameters are f64 either
/// way; see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// f64 throughout (the default; TRPO's exact products need it).
    #[default]
    F64,
    /// Passes on an f32 copy of the parameters, with f32 activations.
    F32,
}

/// A multilayer perceptron `sizes[0] → sizes[1] → … → sizes[L]`: an [`Activation`] (tanh
/// unless set) between layers, linear output. Parameters are one flat vector; see the module
/// docs for the layout.
#[derive(Clone)]
pub struct Mlp {
    sizes: Vec<usize>,
    params: Vec<f64>,
    activation: Activation,
    /// Start of layer `i`'s weight in `params`; `offsets[L]` = number of parameters.
    offsets: Vec<usize>,
    precision: Precision,
    /// With [`Precision::F32`]: `params` rounded to f32, made on the first pass after a
    /// change (every `&mut self` method that can change `params` clears it).
    params32: OnceLock<Vec<f32>>,
}

impl PartialEq for Mlp {
    fn eq(&self, other: &Self) -> bool {
        self.sizes == other.sizes
            && self.params == other.params
            && self.activation == other.activation
            && self.precision == other.precision
    }
}

impl std::fmt::Debug for Mlp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mlp")
            .field("sizes", &self.sizes)
            .field("activation", &self.activation)
            .field("precision", &self.precision)
            .field("params", &self.params)
            .finish()
    }
}

impl Mlp {
    /// A network of the given sizes (input, hidden…, output) with initial weights from `init`.
    /// Panics if fewer than two sizes or a zero size is given (a programming error).
    pub fn new<R: Rng + ?Sized>(sizes: &[usize], init: Init, rng: &mut R) -> Self {
        let mut mlp = Self::zeros(sizes);
        let layers = mlp.n_layers();
        for i in 0..layers {
            let (n_in, n_out) = (sizes[i], sizes[i + 1]);
            let o = mlp.offsets[i];
            let (w, b) = mlp.params[o..o + n_out * n_in + n_out].split_at_mut(n_out * n_in);
            match init {
                Init::Orthogonal {
                    hidden_gain,
                    last_gain,
                } => {
                    let gain = if i + 1 == layers {
                        last_gain
                    } else {
                        hidden_gain
                    };
                    orthogonal(n_out, n_in, gain, rng, w);
                    b.fill(0.0);
                }
                Init::Uniform => {
                    let bound = 1.0 / (n_in as f64).sqrt();
                    for p in w.iter_mut().chain(b.iter_mut()) {
                        *p = bound * (2.0 * rng.next_u64() as f64 / u64::MAX as f64 - 1.0);
                    }
                }
            }
        }
        mlp
    }

    /// A network with all parameters zero (fill them with [`Mlp::set_params`]).
    pub fn zeros(sizes: &[usize]) -> Self {
        assert!(
            sizes.len() >= 2,
            "an MLP needs at least input and output sizes"
        );
        assert!(sizes.iter().all(|&n| n > 0), "MLP sizes must be positive");
        let mut offsets = vec![0];
        for w in sizes.windows(2) {
            let last = *offsets.last().unwrap();
            offsets.push(last + w[1] * w[0] + w[1]);
        }
        let n = *offsets.last().unwrap();
        Self {
            sizes: sizes.to_vec(),
            params: vec![0.0; n],
            activation: Activation::Tanh,
            offsets,
            precision: Precision::F64,
            params32: OnceLock::new(),
        }
    }

    /// The same network with another activation between its layers.
    pub fn with_activation(mut self, activation: Activation) -> Self {
        self.activation = activation;
        self
    }

    /// The activation between layers.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// The same network with its passes in another [`Precision`].
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.set_precision(precision);
        self
    }

    /// Run the passes in another [`Precision`] from now on.
    pub fn set_precision(&mut self, precision: Precision) {
        self.precision = precision;
        self.params32 = OnceLock::new();
    }

    /// The arithmetic of the passes.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// The parameters rounded to f32 (made once per change).
    fn params32(&self) -> &[f32] {
        self.params32
            .get_or_init(|| self.params.iter().map(|&p| p as f32).collect())
    }

    /// Layer sizes: input, hidden…, output.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }
    /// Number of linear layers `L`.
    pub fn n_layers(&self) -> usize {
        self.sizes.len() - 1
    }
    /// Input width.
    pub fn n_in(&self) -> usize {
        self.sizes[0]
    }
    /// Output width.
    pub fn n_out(&self) -> usize {
        *self.sizes.last().unwrap()
    }
    /// Number of parameters.
    pub fn n_params(&self) -> usize {
        self.params.len()
    }
    /// All parameters, flat (layer by layer: weight `(out, in)` row-major, then bias).
    pub fn params(&self) -> &[f64] {
        &self.params
    }
    /// All parameters, flat, mutable (for optimisers).
    pub fn params_mut(&mut self) -> &mut [f64] {
        self.params32 = OnceLock::new();
        &mut self.params
    }
    /// Overwrite all parameters. Panics on a length mismatch.
    pub fn set_params(&mut self, p: &[f64]) {
        self.params32 = OnceLock::new();
        self.params.copy_from_slice(p);
    }
    /// Range of layer `i`'s weight in the flat parameter vector.
    pub fn weight_range(&self, i: usize) -> std::ops::Range<usize> {
        let o = self.offsets[i];
        o..o + self.sizes[i + 1] * self.sizes[i]
    }
    /// Range of layer `i`'s bias in the flat parameter vector.
    pub fn bias_range(&self, i: usize) -> std::ops::Range<usize> {
        let e = self.weight_range(i).end;
        e..e + self.sizes[i + 1]
    }
    /// Layer `i`'s weight `(out, in)`.
    pub fn weight(&self, i: usize) -> ArrayView2<'_, f64> {
        Self::weight_of(&self.params, &self.sizes, &self.offsets, i)
    }
    /// Layer `i`'s bias `(out,)`.
    pub fn bias(&self, i: usize) -> ArrayView1<'_, f64> {
        ArrayView1::from(&self.params[self.bias_range(i)])
    }

    fn weight_of<'a>(
        p: &'a [f64],
        sizes: &[usize],
        offsets: &[usize],
        i: usize,
    ) -> ArrayView2<'a, f64> {
        let (n_in, n_out) = (sizes[i], sizes[i + 1]);
        let o = offsets[i];
        ArrayView2::from_shape((n_out, n_in), &p[o..o + n_out * n_in]).unwrap()
    }

    /// A workspace sized for this network (it grows to any batch on first use).
    pub fn workspace(&self) -> Workspace {
        Workspace::default()
    }

    /// Forward pass on a batch `x` `(batch, n_in)`; returns the outputs `(batch, n_out)`.
    /// The activations stay in `ws` for a following [`Mlp::vjp`] / [`Mlp::jvp`].
    /// Panics if `x` has the wrong width.
    pub fn forward<'w>(
        &self,
        x: ArrayView2<'_, f64>,
        ws: &'w mut Workspace,
    ) -> ArrayView2<'w, f64> {
        assert_eq!(x.ncols(), self.n_in(), "MLP input width");
        ws.prepare(&self.sizes, x.nrows(), false, self.precision);
        match self.precision {
            Precision::F64 => ws.view_mut(0).assign(&x),
            Precision::F32 => {
                for (h, &v) in ws.h32[0].iter_mut().zip(x.iter()) {
                    *h = v as f32;
                }
            }
        }
        self.forward_layers(ws)
    }

    /// [`Mlp::forward`] on the identity batch: row s is the one-hot input e_s (batch =
    /// `n_in`), so the first layer is a column gather, W e_s + b = W[:, s] + b, and the
    /// n_in × n_in input is never built (a tabular reward network over 10⁶ states). The
    /// following [`Mlp::vjp`] / [`Mlp::jvp`] know the input from `ws`.
    pub fn forward_identity<'w>(&self, ws: &'w mut Workspace) -> ArrayView2<'w, f64> {
        ws.prepare(&self.sizes, self.n_in(), true, self.precision);
        self.forward_layers(ws)
    }

    fn forward_layers<'w>(&self, ws: &'w mut Workspace) -> ArrayView2<'w, f64> {
        let (batch, identity) = (ws.batch, ws.identity);
        match self.precision {
            Precision::F64 => {
                let net = self.layers(&self.params);
                net.forward(&mut ws.h, batch, identity);
            }
            Precision::F32 => {
                let net = self.layers(self.params32());
                net.forward(&mut ws.h32, batch, identity);
                let n = batch * self.n_out();
                let last = &ws.h32[self.n_layers()][..n];
                ws.out.clear();
                ws.out.extend(last.iter().map(|&v| f64::from(v)));
            }
        }
        self.output(ws)
    }

    /// Outputs of the last [`Mlp::forward`] in `ws`.
    pub fn output<'w>(&self, ws: &'w Workspace) -> ArrayView2<'w, f64> {
        match self.precision {
            Precision::F64 => ws.view(self.n_layers()),
            Precision::F32 => {
                ArrayView2::from_shape((ws.batch, self.n_out()), &ws.out[..ws.batch * self.n_out()])
                    .unwrap()
            }
        }
    }

    /// The layer structure over parameters `p` (self's, or their f32 copy).
    fn layers<'p, T: Real>(&'p self, p: &'p [T]) -> Layers<'p, T> {
        Layers {
            sizes: &self.sizes,
            offsets: &self.offsets,
            p,
            activation: self.activation,
        }
    }

    /// Reverse mode (vector–Jacobian product) after [`Mlp::forward`] on the same `ws`: given
    /// `dout` = ∂L/∂output `(batch, n_out)`, writes ∂L/∂params into `grad` (overwriting it)
    /// and, if given, ∂L/∂input into `dx` `(batch, n_in)`. Panics on shape mismatches.
    pub fn vjp(
        &self,
        ws: &mut Workspace,
        dout: ArrayView2<'_, f64>,
        grad: &mut [f64],
        dx: Option<ArrayViewMut2<'_, f64>>,
    ) {
        assert_eq!(grad.len(), self.n_params(), "MLP vjp: gradient length");
        self.backward(ws, dout, Some(grad), dx);
    }

    /// [`Mlp::vjp`] for ∂L/∂input alone, into `dx` `(batch, n_in)`: the parameters' gradient
    /// is not formed (half the work of the layers' backward pass), as for SAC's actor loss,
    /// which goes through the critics without updating them.
    pub fn vjp_input(
        &self,
        ws: &mut Workspace,
        dout: ArrayView2<'_, f64>,
        dx: ArrayViewMut2<'_, f64>,
    ) {
        self.backward(ws, dout, None, Some(dx));
    }

    fn backward(
        &self,
        ws: &mut Workspace,
        dout: ArrayView2<'_, f64>,
        grad: Option<&mut [f64]>,
        dx: Option<ArrayViewMut2<'_, f64>>,
    ) {
        let (batch, identity) = (ws.batch, ws.identity);
        assert_eq!(dout.dim(), (batch, self.n_out()), "MLP vjp: dout shape");
        if let Some(dx) = &dx {
            assert_eq!(dx.dim(), (batch, self.n_in()), "MLP vjp: dx shape");
        }
        let n = batch * self.n_out();
        match self.precision {
            Precision::F64 => {
                ArrayViewMut2::from_shape((batch, self.n_out()), &mut ws.d_a[..n])
                    .unwrap()
                    .assign(&dout);
                let net = self.layers(&self.params);
                net.backward(&ws.h, &mut ws.d_a, &mut ws.d_b, batch, identity, grad, dx);
            }
            Precision::F32 => {
                for (d, &v) in ws.d_a32[..n].iter_mut().zip(dout.iter()) {
                    *d = v as f32;
                }
                let net = self.layers(self.params32());
                let want_grad = grad.is_some();
                if want_grad {
                    ws.grad32.resize(self.n_params(), 0.0);
                }
                let mut dx32 = dx.as_ref().map(|_| {
                    ws.dx32.resize(batch * self.n_in(), 0.0);
                    ArrayViewMut2::from_shape((batch, self.n_in()), &mut ws.dx32[..]).unwrap()
                });
                net.backward(
                    &ws.h32,
                    &mut ws.d_a32,
                    &mut ws.d_b32,
                    batch,
                    identity,
                    want_grad.then_some(&mut ws.grad32[..]),
                    dx32.as_mut().map(|v| v.view_mut()),
                );
                if let Some(grad) = grad {
                    for (g, &v) in grad.iter_mut().zip(&ws.grad32) {
                        *g = f64::from(v);
                    }
                }
                if let Some(mut dx) = dx {
                    for (d, &v) in dx.iter_mut().zip(&ws.dx32) {
                        *d = f64::from(v);
                    }
                }
            }
        }
    }

    /// Forward mode (Jacobian–vector product) after [`Mlp::forward`] on the same `ws`: the
    /// directional derivative of the outputs `(batch, n_out)` along the parameter direction
    /// `v` (inputs held fixed). Panics if `v` has the wrong length.
    pub fn jvp<'w>(&self, ws: &'w mut Workspace, v: &[f64]) -> ArrayView2<'w, f64> {
        assert_eq!(v.len(), self.n_params(), "MLP jvp: direction length");
        assert_eq!(self.precision, Precision::F64, "MLP jvp: f64 networks only");
        let batch = ws.batch;
        let layers = self.n_layers();
        for i in 0..layers {
            let (n_in, n_out) = (self.sizes[i], self.sizes[i + 1]);
            let dw = Self::weight_of(v, &self.sizes, &self.offsets, i);
            let db = ArrayView1::from(&v[self.bias_range(i)]);
            let mut ty =
                ArrayViewMut2::from_shape((batch, n_out), &mut ws.t_b[..batch * n_out]).unwrap();
            for mut row in ty.rows_mut() {
                row.assign(&db);
            }
            if i == 0 && ws.identity {
                ty += &dw.t();
            } else {
                let h_in = ArrayView2::from_shape((batch, n_in), &ws.h[i][..batch * n_in]).unwrap();
                general_mat_mul(1.0, &h_in, &dw.t(), 1.0, &mut ty);
            }
            if i > 0 {
                // The tangent of this layer's input is non-zero from the second layer on.
                let t_in = ArrayView2::from_shape((batch, n_in), &ws.t_a[..batch * n_in]).unwrap();
                general_mat_mul(1.0, &t_in, &self.weight(i).t(), 1.0, &mut ty);
            }
            if i + 1 < layers {
                let h_out =
                    ArrayView2::from_shape((batch, n_out), &ws.h[i + 1][..batch * n_out]).unwrap();
                let act = self.activation;
                ndarray::Zip::from(&mut ty)
                    .and(&h_out)
                    .for_each(|t, &h| *t *= act.deriv(h));
            }
            std::mem::swap(&mut ws.t_a, &mut ws.t_b);
        }
        let n_out = self.n_out();
        ArrayView2::from_shape((batch, n_out), &ws.t_a[..batch * n_out]).unwrap()
    }

    /// The input-gradient penalty P = ½ Σ_r c_r ‖∇_x z(x_r)‖² of a one-output network at the
    /// rows of `x`, and its gradient ∂P/∂params added to `grad`; returns P.
    ///
    /// Exact double backpropagation: with g_r = ∇_x z(x_r) held fixed, ∂P/∂θ is the parameter
    /// gradient of Σ_r ∂z(x_r)/∂x · (c_r g_r), the forward-mode derivative of z along
    /// v_r = c_r g_r in input space. So: a reverse pass for g, a tangent pass along v that
    /// keeps each layer's tangent, and a reverse pass through the primal and tangent chains
    /// (with t = (1 − h²)·ȧ, ∂t/∂h = −2h·ȧ is where the curvature of tanh enters).
    /// Allocates its buffers (called once per discriminator step). Panics on shape mismatches.
    pub fn input_grad_penalty(
        &self,
        x: ArrayView2<'_, f64>,
        c: &[f64],
        ws: &mut Workspace,
        grad: &mut [f64],
    ) -> f64 {
        assert_eq!(self.n_out(), 1, "input_grad_penalty: one output");
        assert_eq!(
            self.precision,
            Precision::F64,
            "input_grad_penalty: f64 networks only"
        );
        assert_eq!(
            self.activation,
            Activation::Tanh,
            "input_grad_penalty: written for tanh (its curvature term)"
        );
        assert_eq!(c.len(), x.nrows(), "input_grad_penalty: one weight per row");
        assert_eq!(
            grad.len(),
            self.n_params(),
            "input_grad_penalty: gradient length"
        );
        let batch = x.nrows();
        let layers = self.n_layers();
        self.forward(x, ws);
        let h = |i: usize| ws.view(i);
        let dtanh = |hv: f64| 1.0 - hv * hv;
        // g = ∇_x z: δ_{L−1} = 1, δ_{i−1} = (δ_i W_i)·(1 − h_i²), g = δ_0 W_0.
        let mut delta = Array2::<f64>::ones((batch, 1));
        for i in (0..layers).rev() {
            let mut prev = delta.dot(&self.weight(i));
            if i > 0 {
                ndarray::Zip::from(&mut prev)
                    .and(&h(i))
                    .for_each(|d, &hv| *d *= dtanh(hv));
            }
            delta = prev;
        }
        let g = delta;
        let mut penalty = 0.0;
        let mut v = g;
        for (mut row, &cr) in v.rows_mut().into_iter().zip(c) {
            penalty += 0.5 * cr * row.dot(&row);
            row *= cr;
        }
        // Tangent pass along v: t_0 = v, ȧ_i = t_i W_iᵀ, t_{i+1} = (1 − h_{i+1}²)·ȧ_i.
        let mut t = vec![v];
        let mut a_dot = Vec::with_capacity(layers);
        for i in 0..layers {
            let ad = t[i].dot(&self.weight(i).t());
            if i + 1 < layers {
                let mut next = ad.clone();
                ndarray::Zip::from(&mut next)
                    .and(&h(i + 1))
                    .for_each(|tv, &hv| *tv *= dtanh(hv));
                t.push(next);
            }
            a_dot.push(ad);
        }
        // Reverse through both chains: ǡ (adjoint of ȧ) starts at 1, ā (of a) at 0.
        let mut adj_t = Array2::<f64>::ones((batch, 1));
        let mut adj_a = Array2::<f64>::zeros((batch, 1));
        for i in (0..layers).rev() {
            let (n_in, n_out) = (self.sizes[i], self.sizes[i + 1]);
            let o = self.offsets[i];
            let (gw, gb) = grad[o..o + n_out * n_in + n_out].split_at_mut(n_out * n_in);
            let mut gw = ArrayViewMut2::from_shape((n_out, n_in), gw).unwrap();
            general_mat_mul(1.0, &adj_t.t(), &t[i], 1.0, &mut gw);
            general_mat_mul(1.0, &adj_a.t(), &h(i), 1.0, &mut gw);
            for (g, col) in gb.iter_mut().zip(adj_a.axis_iter(Axis(1))) {
                *g += col.sum();
            }
            if i > 0 {
                let w = self.weight(i);
                let t_bar = adj_t.dot(&w);
                let mut h_bar = adj_a.dot(&w);
                let mut next_adj_t = t_bar.clone();
                ndarray::Zip::from(&mut next_adj_t)
                    .and(&mut h_bar)
                    .and(&h(i))
                    .and(&a_dot[i - 1])
                    .and(&t_bar)
                    .for_each(|nt, hb, &hv, &ad, &tb| {
                        *nt *= dtanh(hv);
                        *hb = (*hb - 2.0 * hv * ad * tb) * dtanh(hv);
                    });
                adj_t = next_adj_t;
                adj_a = h_bar;
            }
        }
        penalty
    }

    /// Convenience: forward pass into a new array (allocates a workspace; not for hot loops).
    pub fn predict(&self, x: ArrayView2<'_, f64>) -> Array2<f64> {
        let mut ws = self.workspace();
        self.forward(x, &mut ws).to_owned()
    }
}

/// A network's layers over its parameters in f64 or in their f32 copy: the passes, written
/// once for both precisions.
struct Layers<'p, T> {
    sizes: &'p [usize],
    offsets: &'p [usize],
    p: &'p [T],
    activation: Activation,
}

impl<T: Real> Layers<'_, T> {
    fn weight(&self, i: usize) -> ArrayView2<'_, T> {
        let (n_in, n_out) = (self.sizes[i], self.sizes[i + 1]);
        let o = self.offsets[i];
        ArrayView2::from_shape((n_out, n_in), &self.p[o..o + n_out * n_in]).unwrap()
    }

    fn bias(&self, i: usize) -> ArrayView1<'_, T> {
        let o = self.offsets[i] + self.sizes[i + 1] * self.sizes[i];
        ArrayView1::from(&self.p[o..o + self.sizes[i + 1]])
    }

    /// h[i + 1] = act(h[i] Wᵢᵀ + bᵢ) layer by layer (no activation after the last); with
    /// `identity` the input is the identity batch and h[0] is not read.
    fn forward(&self, h: &mut [Vec<T>], batch: usize, identity: bool) {
        let layers = self.sizes.len() - 1;
        for i in 0..layers {
            let w = self.weight(i);
            let b = self.bias(i);
            let (lo, hi) = h.split_at_mut(i + 1);
            let n_out = self.sizes[i + 1];
            let mut y =
                ArrayViewMut2::from_shape((batch, n_out), &mut hi[0][..batch * n_out]).unwrap();
            for mut row in y.rows_mut() {
                row.assign(&b);
            }
            if i == 0 && identity {
                y.zip_mut_with(&w.t(), |a, &b| *a = *a + b);
            } else {
                let h_in =
                    ArrayView2::from_shape((batch, self.sizes[i]), &lo[i][..batch * self.sizes[i]])
                        .unwrap();
                T::matmul(&h_in, &w.t(), T::one(), &mut y);
            }
            if i + 1 < layers {
                T::activate(
                    self.activation,
                    y.as_slice_mut().expect("contiguous activations"),
                );
            }
        }
    }

    /// The reverse pass from ∂L/∂output in `d_a` (`(batch, n_out)` at its start): the
    /// parameters' gradient into `grad`, the input's into `dx`; `d_a`, `d_b` are scratch.
    #[allow(clippy::too_many_arguments)]
    fn backward(
        &self,
        h: &[Vec<T>],
        d_a: &mut Vec<T>,
        d_b: &mut Vec<T>,
        batch: usize,
        identity: bool,
        mut grad: Option<&mut [T]>,
        mut dx: Option<ArrayViewMut2<'_, T>>,
    ) {
        let layers = self.sizes.len() - 1;
        for i in (0..layers).rev() {
            let (n_in, n_out) = (self.sizes[i], self.sizes[i + 1]);
            let delta = ArrayView2::from_shape((batch, n_out), &d_a[..batch * n_out]).unwrap();
            if let Some(grad) = grad.as_deref_mut() {
                let o = self.offsets[i];
                let (gw, gb) = grad[o..o + n_out * n_in + n_out].split_at_mut(n_out * n_in);
                let mut gw = ArrayViewMut2::from_shape((n_out, n_in), gw).unwrap();
                if i == 0 && identity {
                    gw.assign(&delta.t()); // δᵀ I
                } else {
                    let h_in =
                        ArrayView2::from_shape((batch, n_in), &h[i][..batch * n_in]).unwrap();
                    T::matmul(&delta.t(), &h_in, T::zero(), &mut gw);
                }
                T::column_sums(&delta, gb);
            }
            let w = self.weight(i);
            if i > 0 {
                let mut prev =
                    ArrayViewMut2::from_shape((batch, n_in), &mut d_b[..batch * n_in]).unwrap();
                T::matmul(&delta, &w, T::zero(), &mut prev);
                // Through the activation, from its output h (the input of this layer).
                let act = self.activation;
                for (d, &hv) in d_b[..batch * n_in].iter_mut().zip(&h[i][..batch * n_in]) {
                    *d = *d * act.deriv(hv);
                }
                std::mem::swap(d_a, d_b);
            } else if let Some(dx) = dx.as_mut() {
                T::matmul(&delta, &w, T::zero(), dx);
            }
        }
    }
}

/// Err(`Invalid`) when an MLP of `n_in` → `hidden` → `n_out` would not fit in memory with its
/// gradient and Adam's two moments (the size it would need named in the error).
pub fn ensure_fits(n_in: usize, hidden: &[usize], n_out: usize) -> irl::Result<()> {
    let mut sizes = vec![n_in as u128];
    sizes.extend(hidden.iter().map(|&h| h as u128));
    sizes.push(n_out as u128);
    let params: u128 = sizes.windows(2).map(|w| (w[0] + 1) * w[1]).sum();
    irl::mem::ensure_fits(
        irl::mem::f64_bytes(4 * params),
        &format!("a network with hidden widths {hidden:?}"),
    )
}

/// Reusable buffers for [`Mlp::forward`], [`Mlp::vjp`] and [`Mlp::jvp`]: the input and every
/// layer's output (after tanh for hidden layers), plus scratch for the backward and tangent
/// passes. Buffers only grow, so a training loop allocates on its first batch only.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    batch: usize,
    /// The last forward pass was [`Mlp::forward_identity`] (`h[0]` unused).
    identity: bool,
    widths: Vec<usize>,
    h: Vec<Vec<f64>>,
    d_a: Vec<f64>,
    d_b: Vec<f64>,
    t_a: Vec<f64>,
    t_b: Vec<f64>,
    /// [`Precision::F32`]'s activations, backward scratch, parameter and input gradients,
    /// and the f64 copy of its outputs.
    h32: Vec<Vec<f32>>,
    d_a32: Vec<f32>,
    d_b32: Vec<f32>,
    grad32: Vec<f32>,
    dx32: Vec<f32>,
    out: Vec<f64>,
}

impl Workspace {
    fn prepare(&mut self, sizes: &[usize], batch: usize, identity: bool, precision: Precision) {
        self.batch = batch;
        self.identity = identity;
        if self.widths != sizes {
            self.widths = sizes.to_vec();
            self.h = vec![Vec::new(); sizes.len()];
            self.h32 = vec![Vec::new(); sizes.len()];
        }
        // The backward and tangent scratch holds layer outputs (the input's gradient goes
        // to the caller's buffer), so the input width does not size it.
        let widest = batch * sizes.iter().skip(1).copied().max().unwrap_or(0);
        match precision {
            Precision::F64 => {
                grow_layers(&mut self.h, sizes, batch, identity);
                for b in [&mut self.d_a, &mut self.d_b, &mut self.t_a, &mut self.t_b] {
                    if b.len() < widest {
                        b.resize(widest, 0.0);
                    }
                }
            }
            Precision::F32 => {
                grow_layers(&mut self.h32, sizes, batch, identity);
                for b in [&mut self.d_a32, &mut self.d_b32] {
                    if b.len() < widest {
                        b.resize(widest, 0.0);
                    }
                }
            }
        }
    }

    /// Batch size of the last forward pass.
    pub fn batch(&self) -> usize {
        self.batch
    }

    fn view(&self, layer: usize) -> ArrayView2<'_, f64> {
        let n = self.widths[layer];
        ArrayView2::from_shape((self.batch, n), &self.h[layer][..self.batch * n]).unwrap()
    }

    fn view_mut(&mut self, layer: usize) -> ArrayViewMut2<'_, f64> {
        let n = self.widths[layer];
        ArrayViewMut2::from_shape((self.batch, n), &mut self.h[layer][..self.batch * n]).unwrap()
    }
}

/// Grow each layer's buffer to `batch` rows (the input's too, unless `identity`).
fn grow_layers<T: Real>(h: &mut [Vec<T>], sizes: &[usize], batch: usize, identity: bool) {
    for (k, (h, &n)) in h.iter_mut().zip(sizes).enumerate() {
        if !(identity && k == 0) && h.len() < batch * n {
            h.resize(batch * n, T::zero());
        }
    }
}

/// Fill `w` (`rows × cols`, row-major) with a scaled orthogonal matrix, as
/// `torch.nn.init.orthogonal_`: QR of a standard-normal matrix (of the taller orientation),
/// Q with the signs of diag(R), times `gain`. Gram–Schmidt (twice, for stability) stands in
/// for Householder QR; R's diagonal is then positive, which is torch's sign convention.
fn orthogonal<R: Rng + ?Sized>(rows: usize, cols: usize, gain: f64, rng: &mut R, w: &mut [f64]) {
    // Work on a tall matrix `a` (n × k, n ≥ k), column-orthonormalised.
    let (n, k) = if rows >= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let mut a: Vec<f64> = (0..n * k).map(|_| StandardNormal.sample(rng)).collect();
    // a[r*k + c]: column c of the tall matrix.
    for c in 0..k {
        for _ in 0..2 {
            for p in 0..c {
                let dot: f64 = (0..n).map(|r| a[r * k + c] * a[r * k + p]).sum();
                for r in 0..n {
                    a[r * k + c] -= dot * a[r * k + p];
                }
            }
        }
        let norm = (0..n).map(|r| a[r * k + c].powi(2)).sum::<f64>().sqrt();
        for r in 0..n {
            a[r * k + c] /= norm;
        }
    }
    for r in 0..rows {
        for c in 0..cols {
            w[r * cols + c] = gain
                * if rows >= cols {
                    a[r * k + c]
                } else {
                    a[c * k + r]
                };
        }
    }
}

/// Adam's settings (torch defaults, plus optional gradient-norm clipping).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamConfig {
    /// Learning rate (step size).
    pub lr: f64,
    /// Decay rate β₁ of the first-moment (mean) estimate.
    pub beta1: f64,
    /// Decay rate β₂ of the second-moment (uncentred variance) estimate.
    pub beta2: f64,
    /// torch's default is 1e-8; SB3 / CleanRL PPO use 1e-5.
    pub eps: f64,
    /// Clip the gradient's global L2 norm to this (torch `clip_grad_norm_`), if set.
    pub max_grad_norm: Option<f64>,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            lr: 3e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            max_grad_norm: None,
        }
    }
}

/// Adam (Kingma & Ba), step for step as `torch.optim.Adam` (bias-corrected, eps outside the
/// square root), on a flat parameter vector.
#[derive(Clone, Debug)]
pub struct Adam {
    /// The settings (`lr` changed by [`Adam::set_lr`]).
    pub config: AdamConfig,
    m: Vec<f64>,
    v: Vec<f64>,
    t: u64,
}

impl Adam {
    /// Adam for `n` parameters.
    pub fn new(n: usize, config: AdamConfig) -> Self {
        Self {
            config,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// Set the learning rate (for annealing schedules, see [`linear_schedule`]).
    pub fn set_lr(&mut self, lr: f64) {
        self.config.lr = lr;
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// One step *descending* along `grad` (clipped in place first if `max_grad_norm` is set).
    /// Returns the gradient's L2 norm before clipping.
    pub fn step(&mut self, params: &mut [f64], grad: &mut [f64]) -> f64 {
        assert_eq!(params.len(), self.m.len(), "Adam: parameter count");
        assert_eq!(grad.len(), self.m.len(), "Adam: gradient length");
        let norm = match self.config.max_grad_norm {
            Some(max) => clip_grad_norm(&mut [grad], max),
            None => grad.iter().map(|g| g * g).sum::<f64>().sqrt(),
        };
        self.t += 1;
        let AdamConfig {
            lr,
            beta1,
            beta2,
            eps,
            ..
        } = self.config;
        let moments = (&mut self.m[..], &mut self.v[..]);
        irl::learn::optim::adam_update(
            params,
            grad,
            moments,
            self.t,
            lr,
            (beta1, beta2, eps),
            true,
        );
        norm
    }
}

impl crate::checkpoint::Stateful for Adam {
    fn save_state(&self, key: &str, s: &mut crate::checkpoint::State) {
        s.put(&format!("{key}.m"), &self.m);
        s.put(&format!("{key}.v"), &self.v);
        s.put(&format!("{key}.lr"), &[self.config.lr]);
        s.put_count(&format!("{key}.t"), self.t);
    }
    fn load_state(&mut self, key: &str, s: &crate::checkpoint::State) -> irl::Result<()> {
        let n = self.m.len();
        self.m = s.finite(&format!("{key}.m"), n)?.to_vec();
        self.v = s.finite(&format!("{key}.v"), n)?.to_vec();
        self.config.lr = s.finite(&format!("{key}.lr"), 1)?[0];
        self.t = s.count(&format!("{key}.t"), i32::MAX as u64)?;
        Ok(())
    }
}

/// Scale `grads` (several flat blocks sharing one norm) so that their joint Euclidean norm is
/// at most `max_norm`, as torch's `clip_grad_norm_`: by max_norm / (norm + 1e-6) when that is
/// below 1 (a non-finite norm scales nothing). Returns the norm before clipping.
pub fn clip_grad_norm(grads: &mut [&mut [f64]], max_norm: f64) -> f64 {
    let norm = grads
        .iter()
        .map(|g| g.iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        .sqrt();
    let coef = max_norm / (norm + 1e-6);
    if norm.is_finite() && coef < 1.0 {
        for g in grads.iter_mut() {
            g.iter_mut().for_each(|x| *x *= coef);
        }
    }
    norm
}

/// Shuffle the minibatch order `idx` in place (Fisher–Yates from the end, one draw per
/// position, from the learner's own stream): PPO's epochs, TRPO's critic, behaviour cloning.
pub fn shuffle<R: rand::Rng + ?Sized>(idx: &mut [usize], rng: &mut R) {
    use rand::RngExt;
    for i in (1..idx.len()).rev() {
        let j = rng.random_range(0..=i);
        idx.swap(i, j);
    }
}

/// Linear annealing as in CleanRL: the rate for update `k` of `n` (0-based) is
/// `lr0 · (1 − k/n)`.
pub fn linear_schedule(lr0: f64, k: usize, n: usize) -> f64 {
    lr0 * (1.0 - k as f64 / n.max(1) as f64)
}
