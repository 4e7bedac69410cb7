//! The oracle samplers propose parameters whose steps achieve their operator's effects.

use crate::common::*;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Dist;
use ivntr_compiler::sampler::sample;
use ivntr_compiler::simulator::step;
use ivntr_compiler::taskgen::generate;
use rand::SeedableRng;

#[test]
fn satellite_moves_reach_their_abstract_effects() {
    let d = domain("satellites");
    let mut m = Machine::new(&d);
    let mut rng = Rng::seed_from_u64(5);
    let (mut reached, mut tried) = (0, 0);
    for t in generate(&d, Dist::Test, 20, 1).unwrap() {
        for op_name in ["MoveTo", "MoveAway"] {
            let op = d.operators.iter().find(|o| o.name == op_name).unwrap();
            let ctrl = &d.controllers[op.controller];
            for (s, o) in [(0u32, 3u32), (1, 4), (2, 5)] {
                let mut p = sample(&mut m, op, &[s, o], &t.init, &mut rng).unwrap();
                for (v, b) in p.iter_mut().zip(&ctrl.params) {
                    *v = v.clamp(b.lo, b.hi);
                }
                let r = step(&mut m, &t.init, op.controller, &[s, o], &p, &mut rng).unwrap();
                tried += 1;
                let (sname, oname) = (
                    &t.init.objects.names[s as usize],
                    &t.init.objects.names[o as usize],
                );
                let ok = if op_name == "MoveTo" {
                    holds(&d, &r.state, "Sees", &[sname, oname])
                } else {
                    holds(&d, &r.state, "ViewClear", &[sname])
                };
                reached += (r.applied && ok) as usize;
            }
        }
    }
    // A move can still collide with another satellite, so not every sample succeeds.
    assert!(reached as f64 >= 0.9 * tried as f64, "{reached}/{tried}");
}

#[test]
fn samplers_are_deterministic_per_seed() {
    let d = domain("satellites");
    let t = &generate(&d, Dist::Train, 1, 0).unwrap()[0];
    let op = d.operators.iter().find(|o| o.name == "MoveAway").unwrap();
    let draw = |seed| {
        let mut m = Machine::new(&d);
        let mut rng = Rng::seed_from_u64(seed);
        (0..5)
            .map(|_| sample(&mut m, op, &[0, 2], &t.init, &mut rng).unwrap())
            .collect::<Vec<_>>()
    };
    assert_eq!(draw(9), draw(9));
    assert_ne!(draw(9), draw(10));
}
