//! The optimisers: Adam with bias correction (the default recipe), plain gradient descent (the
//! paper's Algorithm 1), and the cosine learning-rate schedule.

use super::nn::{Grads, Mlp, Real};

/// The Adam optimiser (Kingma & Ba) with bias correction.
#[derive(Clone, Debug)]
pub struct Adam<T: Real> {
    m: Grads<T>,
    v: Grads<T>,
    t: i32,
    /// `β₁` (default 0.9).
    pub beta1: f64,
    /// `β₂` (default 0.999).
    pub beta2: f64,
    /// `ε` (default 1e-8).
    pub eps: f64,
}

impl<T: Real> Adam<T> {
    /// Zero moments shaped like `mlp`, default hyper-parameters.
    pub fn new(mlp: &Mlp<T>) -> Self {
        Adam {
            m: Grads::zeros_like(mlp),
            v: Grads::zeros_like(mlp),
            t: 0,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }

    /// One step with learning rate `lr` on gradients `g`.
    pub fn step(&mut self, mlp: &mut Mlp<T>, g: &Grads<T>, lr: f64) {
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        let update = |p: &mut T, m: &mut T, v: &mut T, g: T| {
            let gf = g.f64();
            let mf = b1 * m.f64() + (1.0 - b1) * gf;
            let vf = b2 * v.f64() + (1.0 - b2) * gf * gf;
            *m = T::of(mf);
            *v = T::of(vf);
            *p -= T::of(lr * (mf / c1) / ((vf / c2).sqrt() + self.eps));
        };
        for (k, layer) in mlp.layers.iter_mut().enumerate() {
            for ((p, m), (v, g)) in layer
                .w
                .iter_mut()
                .zip(self.m.w[k].iter_mut())
                .zip(self.v.w[k].iter_mut().zip(g.w[k].iter()))
            {
                update(p, m, v, *g);
            }
            for ((p, m), (v, g)) in layer
                .b
                .iter_mut()
                .zip(self.m.b[k].iter_mut())
                .zip(self.v.b[k].iter_mut().zip(g.b[k].iter()))
            {
                update(p, m, v, *g);
            }
        }
    }
}

/// Plain gradient descent (Algorithm 1 of the paper): `θ ← θ − lr · g`.
pub fn sgd_step<T: Real>(mlp: &mut Mlp<T>, g: &Grads<T>, lr: f64) {
    for (k, layer) in mlp.layers.iter_mut().enumerate() {
        layer.w -= &g.w[k] * T::of(lr);
        layer.b -= &g.b[k] * T::of(lr);
    }
}

/// Cosine learning-rate decay from `lr0` at step 0 to 0 at step `total`.
pub fn cosine_lr(lr0: f64, step: usize, total: usize) -> f64 {
    let t = step as f64 / total.max(1) as f64;
    lr0 * 0.5 * (1.0 + (std::f64::consts::PI * t.min(1.0)).cos())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::loss::{loss_and_grad, LossParams, NegativeLoss};
    use crate::learning::nn::Act;
    use lbssd_core::SplitMix64 as SplitMix;
    use nalgebra::DMatrix;

    #[test]
    fn adam_minimises_a_separable_problem() {
        // Two clusters must map to opposite codes: positives within a cluster, negatives across.
        let mut rng = SplitMix(1);
        let d = 4;
        let b = 64;
        let centre = |c: usize, k: usize| if (c + k).is_multiple_of(2) { 1.0 } else { -1.0 };
        let mut l = DMatrix::<f64>::zeros(d, b);
        let mut r = DMatrix::<f64>::zeros(d, b);
        let mut pos = Vec::new();
        for p in 0..b {
            let (ca, cb) = (p % 2, if p % 4 < 2 { p % 2 } else { 1 - p % 2 });
            for k in 0..d {
                l[(k, p)] = centre(ca, k) + 0.1 * rng.normal();
                r[(k, p)] = centre(cb, k) + 0.1 * rng.normal();
            }
            pos.push(ca == cb);
        }
        let p = LossParams {
            alpha: 0.25,
            lambda: 0.06,
            gamma: 0.0,
            negative: NegativeLoss::Hinge { margin: 2.0 },
            decorrelation: 0.0,
        };
        let mut mlp = Mlp::<f64>::new(&[d, 8, 4], Act::Tanh, 9);
        let mut adam = Adam::new(&mlp);
        let first = loss_and_grad(&mlp, &l, &r, &pos, &p, 1).0.total();
        for step in 0..300 {
            let (_, g) = loss_and_grad(&mlp, &l, &r, &pos, &p, 2);
            adam.step(&mut mlp, &g, cosine_lr(0.05, step, 300));
        }
        let last = loss_and_grad(&mlp, &l, &r, &pos, &p, 1).0.total();
        assert!(last < 0.2 * first, "loss {first} -> {last}");
        // The learned codes are constant within a cluster and differ across the two.
        let s = mlp.pre_activation(l.clone());
        let bits = |c: usize| (0..4).map(|k| s[(k, c)] > 0.0).collect::<Vec<_>>();
        for p in 2..b {
            assert_eq!(bits(p), bits(p % 2), "column {p}");
        }
        assert_ne!(bits(0), bits(1));
    }

    #[test]
    fn cosine_schedule_endpoints() {
        assert_eq!(cosine_lr(1e-3, 0, 100), 1e-3);
        assert!(cosine_lr(1e-3, 100, 100).abs() < 1e-18);
        assert!((cosine_lr(1e-3, 50, 100) - 5e-4).abs() < 1e-12);
    }
}
