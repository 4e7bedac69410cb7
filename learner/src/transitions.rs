//! Transitions `(s, controller(objects), s')` from demonstrations, split 80/20 into train and
//! validation by a seeded shuffle.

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
}

/// Fraction of transitions used for training.
pub const TRAIN_FRACTION: f64 = 0.8;

impl Transitions {
    /// Every step of every demonstration, split by a Fisher–Yates shuffle seeded with `seed`.
    pub fn from_demos(demos: &[Demo], seed: u64) -> Self {
        let all: Vec<Transition> = demos
            .iter()
            .flat_map(|d| {
                d.actions.iter().enumerate().map(move |(i, a)| Transition {
                    before: d.states[i].clone(),
                    after: d.states[i + 1].clone(),
                    controller: a.controller,
                    objects: a.objects.clone(),
                })
            })
            .collect();
        let mut order: Vec<usize> = (0..all.len()).collect();
        let mut rng = Rng::seed_from_u64(seed);
        for i in (1..order.len()).rev() {
            let j = rng.random_range(0..=i);
            order.swap(i, j);
        }
        let cut = ((all.len() as f64) * TRAIN_FRACTION).round() as usize;
        let (train, val) = order.split_at(cut.min(order.len()));
        Transitions {
            all,
            train: train.to_vec(),
            val: val.to_vec(),
        }
    }
}
