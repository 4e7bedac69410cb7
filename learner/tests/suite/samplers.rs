//! Learned samplers: the acceptance classifier's negatives, what it learns, and a regressor
//! that keeps its held-out spread instead of memorising its training steps.

use crate::common::domain;
use ivntr_compiler::eval::Rng;
use ivntr_compiler::ir::{Dist, LiftedAtom};
use ivntr_compiler::state::State;
use ivntr_compiler::taskgen::generate_one;
use ivntr_compiler::value::ObjId;
use ivntr_learner::acceptance::{self, AcceptanceStep, Examples};
use ivntr_learner::model::LearnConfig;
use ivntr_learner::operators::GroundAtom;
use ivntr_learner::samplers::InputLayout;
use ivntr_learner::samplers::{GaussianSampler, SamplerStep};
use ivntr_planner::LiftedOperator;
use rand::{RngExt, SeedableRng};
use std::collections::BTreeSet;

/// `MoveTo(s, o)` adding predicate 0 over `(s, o)`.
fn move_to(d: &ivntr_compiler::ir::Domain) -> LiftedOperator {
    LiftedOperator {
        name: "MoveTo".into(),
        controller: d.controller_id("MoveTo").unwrap(),
        vars: vec![
            ("s".into(), d.type_id("satellite").unwrap()),
            ("o".into(), d.type_id("object").unwrap()),
        ],
        pre: vec![],
        distinct: vec![],
        add: vec![LiftedAtom {
            pred: 0,
            args: vec![0, 1],
        }],
        del: vec![],
    }
}

fn objects(s: &State, ty: &str, d: &ivntr_compiler::ir::Domain) -> Vec<ObjId> {
    s.objects.by_type[d.type_id(ty).unwrap()].clone()
}

#[test]
fn negatives_are_the_other_groundings_whose_effects_the_step_did_not_have() {
    let d = domain("satellites");
    let state = generate_one(&d, Dist::Train, 0, 0).unwrap().init;
    let (sats, objs) = (
        objects(&state, "satellite", &d),
        objects(&state, "object", &d),
    );
    assert_eq!((sats.len(), objs.len()), (2, 2));
    let op = move_to(&d);
    let bounds = [(0.0, 1.0), (0.0, 1.0)];
    let before: BTreeSet<GroundAtom> = BTreeSet::new();
    let after: BTreeSet<GroundAtom> = [(0, vec![sats[0], objs[0]])].into();
    let args = [sats[0], objs[0]];
    let step = AcceptanceStep {
        state: &state,
        objects: &args,
        params: &[0.25, 0.75],
        before: &before,
        after: &after,
    };
    let ex = Examples::build(&op, &bounds, &InputLayout::new(&d), &[step], 0);
    // 9 + 5 features, the equalities of the satellite's two ids with the object's, then the
    // two parameters scaled to the box.
    assert_eq!(ex.width, 18);
    assert_eq!((ex.positives(), ex.negatives()), (1, 3));
    assert_eq!(&ex.positive[16..], &[0.25, 0.75]);
    for r in ex.negative.chunks(18) {
        assert_eq!(&r[16..], &[0.25, 0.75]);
    }
    // A grounding whose add the step did have (an accidental second view) is no negative.
    let after2: BTreeSet<GroundAtom> =
        [(0, vec![sats[0], objs[0]]), (0, vec![sats[1], objs[0]])].into();
    let step2 = AcceptanceStep {
        after: &after2,
        ..step
    };
    let ex2 = Examples::build(&op, &bounds, &InputLayout::new(&d), &[step2], 0);
    assert_eq!(ex2.negatives(), 2);
    let mut s1o0 = Vec::new();
    ivntr_learner::samplers::input(
        &InputLayout::new(&d),
        &state,
        &[sats[1], objs[0]],
        &mut s1o0,
    );
    assert!(
        ex2.negative.chunks(18).all(|r| r[..16] != s1o0[..]),
        "(satellite1, object0) was explained by the step"
    );
}

/// Steps of `MoveTo` on fresh train states whose parameters are a point 0.1 from the object,
/// in a seeded direction (as the oracle's ring around the object).
fn steps_at_object(
    d: &ivntr_compiler::ir::Domain,
    seeds: std::ops::Range<u64>,
) -> Vec<(State, [ObjId; 2], [f64; 2])> {
    seeds
        .map(|i| {
            let s = generate_one(d, Dist::Train, 7, i).unwrap().init;
            let sat = objects(&s, "satellite", d)[(i % 2) as usize];
            let obj = objects(&s, "object", d)[(i / 2 % 2) as usize];
            let o = d.type_id("object").unwrap();
            let x = s.object(obj)[d.types[o].feature("x").unwrap().offset];
            let y = s.object(obj)[d.types[o].feature("y").unwrap().offset];
            let a = i as f64 * 2.399;
            (s, [sat, obj], [x + 0.1 * a.cos(), y + 0.1 * a.sin()])
        })
        .collect()
}

#[test]
fn the_acceptor_tells_the_demonstrated_object_from_the_others() {
    let d = domain("satellites");
    let op = move_to(&d);
    let bounds = [(0.0, 1.0), (0.0, 1.0)];
    let data = steps_at_object(&d, 0..300);
    let none = BTreeSet::new();
    let afters: Vec<BTreeSet<GroundAtom>> = data
        .iter()
        .map(|(_, o, _)| [(0, o.to_vec())].into())
        .collect();
    let steps: Vec<AcceptanceStep> = data
        .iter()
        .zip(&afters)
        .map(|((s, o, p), after)| AcceptanceStep {
            state: s,
            objects: o,
            params: p,
            before: &none,
            after,
        })
        .collect();
    let ex = Examples::build(&op, &bounds, &InputLayout::new(&d), &steps, 0);
    assert_eq!((ex.positives(), ex.negatives()), (300, 900));
    let cfg = LearnConfig::for_domain(&d, 0).sampler;
    let acceptor = acceptance::train(&ex, &cfg, 0).unwrap().unwrap();
    // Fresh states: the parameters around the step's object should be accepted, the same
    // offset around another object (objects are at least 0.36 apart) rejected.
    let (mut right, mut wrong, mut n) = (0, 0, 0);
    for (s, o, p) in steps_at_object(&d, 1000..1100) {
        let other = *objects(&s, "object", &d)
            .iter()
            .find(|&&x| x != o[1])
            .unwrap();
        let mut feats = Vec::new();
        ivntr_learner::samplers::input(&InputLayout::new(&d), &s, &o, &mut feats);
        // The same offset around the other object.
        let (ox, oy) = {
            let t = d.type_id("object").unwrap();
            let f = |n: &str, o: ObjId| s.object(o)[d.types[t].feature(n).unwrap().offset];
            (
                p[0] - f("x", o[1]) + f("x", other),
                p[1] - f("y", o[1]) + f("y", other),
            )
        };
        let mut rows = Vec::new();
        acceptance::row(&feats, &p, &bounds, &mut rows);
        acceptance::row(&feats, &[ox, oy], &bounds, &mut rows);
        let v = acceptor.predict(&rows).unwrap();
        right += v[0] as usize;
        wrong += !v[1] as usize;
        n += 1;
    }
    eprintln!("accepted {right}/{n} demonstrated, rejected {wrong}/{n} misplaced");
    // Balanced accuracy: one that ignored the parameters or the objects would score 50%.
    assert!(
        (right + wrong) * 100 >= 2 * n * 80,
        "accepted {right}/{n} demonstrated, rejected {wrong}/{n} misplaced"
    );
}

#[test]
fn the_regressor_keeps_the_spread_of_parameters_it_cannot_predict() {
    // Parameters drawn uniformly on the box, independent of the state: the right answer is a
    // box-wide Gaussian (σ ≈ 0.29), and a regressor that memorised its 300 training steps
    // would propose a narrow spot for any state.
    let d = domain("satellites");
    let mut rng = Rng::seed_from_u64(3);
    let data: Vec<(State, [ObjId; 2], [f64; 2])> = steps_at_object(&d, 0..300)
        .into_iter()
        .map(|(s, o, _)| (s, o, [rng.random::<f64>(), rng.random::<f64>()]))
        .collect();
    let steps: Vec<SamplerStep> = data
        .iter()
        .map(|(s, o, p)| (s, o.as_slice(), p.as_slice()))
        .collect();
    let cfg = LearnConfig::for_domain(&d, 0).sampler;
    let controller = d.controller_id("MoveAway").unwrap();
    let gaussian = GaussianSampler::train(&d, controller, &steps, &cfg, 0, true)
        .unwrap()
        .unwrap();
    // The regressor's own draws (proposals are also cut to the box, which narrows them).
    for (s, o, _) in steps_at_object(&d, 500..505) {
        let draws = gaussian.draw(&s, &o, 400, &mut rng).unwrap();
        for k in 0..2 {
            let mean = draws.iter().map(|p| p[k]).sum::<f64>() / 400.0;
            let sd = (draws.iter().map(|p| (p[k] - mean).powi(2)).sum::<f64>() / 400.0).sqrt();
            eprintln!("parameter {k}: spread {sd:.3}, mean {mean:.3}");
            assert!(sd > 0.2, "parameter {k}: spread {sd:.3}, mean {mean:.3}");
            // 300 noisy steps let the mean drift with the state by about 0.1.
            assert!((mean - 0.5).abs() < 0.2, "parameter {k}: mean {mean:.3}");
        }
    }
}

/// A full-turn parameter is an angle: Measure-Mul's HandViewObject azimuth `phi in [-pi, pi]`
/// faces the target, and the targets facing west sit at both ends of the box. Read on the
/// line, the regressor's mean falls between the two clusters and its proposals miss both; on
/// the circle ([`ivntr_learner::samplers::circular`]) they land next to the demonstrated
/// azimuth, also at the seam. Held-out demonstrations, 200 for training.
#[test]
fn the_regressor_proposes_azimuths_across_the_seam_of_the_circle() {
    use crate::common::demos;
    use std::f64::consts::{PI, TAU};
    let d = domain("measure-mul");
    let all = demos(&d, 260);
    let (train, held) = all.split_at(200);
    let controller = d.controller_id("HandViewObject").unwrap();
    let phi = d.controllers[controller]
        .params
        .iter()
        .position(|b| b.name == "phi")
        .unwrap();
    let bounds = &d.controllers[controller].params[phi];
    assert!(ivntr_learner::samplers::circular((bounds.lo, bounds.hi)));
    let steps = |demos: &[ivntr_planner::demos::Demo]| -> Vec<(State, Vec<ObjId>, Vec<f64>)> {
        demos
            .iter()
            .flat_map(|demo| {
                demo.actions
                    .iter()
                    .enumerate()
                    .filter(|(_, a)| a.controller == controller)
                    .map(|(i, a)| (demo.states[i].clone(), a.objects.clone(), a.params.clone()))
            })
            .collect()
    };
    let fit = steps(train);
    let fit: Vec<SamplerStep> = fit
        .iter()
        .map(|(s, o, p)| (s, o.as_slice(), p.as_slice()))
        .collect();
    let cfg = LearnConfig::for_domain(&d, 0).sampler;
    let held = steps(held);
    let off = |a: f64, b: f64| {
        let r = (a - b).rem_euclid(TAU);
        r.min(TAU - r)
    };
    // Proposals at the held-out steps by the seam, and how many within 0.3 rad of the
    // demonstrated azimuth, as the planner takes them (cut to the box).
    let near_seam = |angles: bool| {
        let gaussian = GaussianSampler::train(&d, controller, &fit, &cfg, 0, angles)
            .unwrap()
            .unwrap();
        let mut rng = Rng::seed_from_u64(5);
        let (mut seam, mut near) = (0, 0);
        for (s, o, p) in held.iter().filter(|(_, _, p)| p[phi].abs() > PI - 0.5) {
            for draw in gaussian.draw(s, o, 20, &mut rng).unwrap() {
                let a = draw[phi].clamp(bounds.lo, bounds.hi);
                seam += 1;
                near += (off(a, p[phi]) < 0.3) as usize;
            }
        }
        eprintln!("angles {angles}: {near} of {seam} proposals at the seam within 0.3 rad");
        (near, seam)
    };
    let (near, seam) = near_seam(true);
    assert!(seam >= 100, "{seam} proposals at the seam");
    assert!(near * 10 >= seam * 8, "{near} of {seam} within 0.3 rad");
    // Ablated, as the reference reads it: between the clusters (when written, 217 of 480).
    let (line, _) = near_seam(false);
    assert!(
        line * 10 < seam * 7,
        "on the line, {line} of {seam} within 0.3 rad"
    );
}
