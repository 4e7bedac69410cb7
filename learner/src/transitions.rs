//! Transitions `(s, controller(objects), s')` from demonstrations, split 80/20 into train and
//! validation *by demonstration*: a seeded shuffle of the demonstrations decides which are held
//! out, and every transition of a held-out demonstration is a validation transition.
//!
//! Split by transition (as the reference does), about 96% of the validation states were also
//! states of training transitions (a step's after-state is the next step's before-state), so
//! validation losses and the agreement reported on "held-out" states measured memory as much
//! as generalisation.

use ivntr_compiler::eval::Rng;
use ivntr_compiler::state::State;
use ivntr_compiler::value::ObjId;
use ivntr_planner::demos::Demo;
use rand::{RngExt, SeedableRng};

/// One step of a demonstration.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// The state before.
    pub before: State,
    /// The state after.
    pub after: State,
    /// The controller.
    pub controller: usize,
    /// Its objects.
    pub objects: Vec<ObjId>,
}

/// Transitions with their split.
#[derive(Clone, Debug)]
pub struct Transitions {
    /// Every transition, in demonstration order.
    pub all: Vec<Transition>,
    /// Indices of the training transitions.
    pub train: Vec<usize>,
    /// Indices of the validation transitions.
    pub val: Vec<usize>,
    /// Which demonstration each transition comes from.
    pub demo: Vec<usize>,
    /// The held-out demonstrations, ascending.
    pub val_demos: Vec<usize>,
}

/// Fraction of transitions used for training.
pub const TRAIN_FRACTION: f64 = 0.8;

impl Transitions {
    /// Every step of every demonstration; the demonstrations are split by a Fisher–Yates
    /// shuffle seeded with `seed`, a fifth held out (at least one when there are two or more).
    pub fn from_demos(demos: &[Demo], seed: u64) -> Self {
        let mut all = Vec::new();
        let mut demo = Vec::new();
        for (k, d) in demos.iter().enumerate() {
            for (i, a) in d.actions.iter().enumerate() {
                all.push(Transition {
                    before: d.states[i].clone(),
                    after: d.states[i + 1].clone(),
                    controller: a.controller,
                    objects: a.objects.clone(),
                });
                demo.push(k);
            }
        }
        let mut order: Vec<usize> = (0..demos.len()).collect();
        let mut rng = Rng::seed_from_u64(seed);
        for i in (1..order.len()).rev() {
            let j = rng.random_range(0..=i);
            order.swap(i, j);
        }
        let n = demos.len();
        let mut cut = ((n as f64) * TRAIN_FRACTION).round() as usize;
        if n >= 2 {
            cut = cut.clamp(1, n - 1);
        }
        let mut val_demos = order[cut.min(n)..].to_vec();
        val_demos.sort_unstable();
        let held = {
            let mut h = vec![false; n];
            for &k in &val_demos {
                h[k] = true;
            }
            h
        };
        let (val, train): (Vec<usize>, Vec<usize>) = (0..all.len()).partition(|&i| held[demo[i]]);
        Transitions {
            all,
            train,
            val,
            demo,
            val_demos,
        }
    }
}
