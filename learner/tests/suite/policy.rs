//! The GNN, Transformer and FOSAE baselines' behaviour cloning: deterministic, better than
//! chance at naming the demonstrated controller on held-out steps (GNN), and their files
//! round-trip to the same rankings.

use crate::common::{demos, domain};
use ivntr_compiler::eval::Rng;
use ivntr_learner::policy::training::{CloneConfig, Cloned, clone_behaviour};
use ivntr_learner::policy::{Architecture, NetworkPolicy, policy_file};
use ivntr_planner::abstraction::SpecAbstraction;
use ivntr_planner::shooting::{Policy, candidates};
use rand::SeedableRng;

fn small(arch: Architecture, seed: u64) -> CloneConfig {
    CloneConfig {
        hidden: Some(64),
        steps: 800,
        batch: 128,
        ..CloneConfig::new(arch, seed)
    }
}

#[test]
fn cloning_is_deterministic_and_names_held_out_controllers_better_than_the_majority() {
    let d = domain("satellites");
    let demos = demos(&d, 80);
    let tiny = CloneConfig {
        hidden: Some(16),
        steps: 20,
        ..small(Architecture::Gnn, 3)
    };
    let text = "same spec text";
    let files = || {
        let c = clone_behaviour(&d, &demos, &tiny).expect("trains");
        policy_file::encode(&d, &c, text, 3).expect("encodes")
    };
    let (fa, fb) = (files(), files());
    assert_eq!(fa.manifest, fb.manifest);
    assert_eq!(fa.weights, fb.weights, "same seed, same weights");
    let a = clone_behaviour(&d, &demos, &small(Architecture::Gnn, 3)).expect("trains");
    let fa = policy_file::encode(&d, &a, text, 3).expect("encodes");

    // The held-out steps are the first tenth; the most frequent controller among them is what
    // a policy that ignores the state would get right at best.
    let steps: Vec<usize> = demos
        .iter()
        .flat_map(|x| x.actions.iter().map(|s| s.controller))
        .collect();
    let held = &steps[..a.report.validation];
    let majority = (0..d.controllers.len())
        .map(|c| held.iter().filter(|&&h| h == c).count())
        .max()
        .unwrap() as f64
        / held.len() as f64;
    eprintln!(
        "held-out controller accuracy {:.2}, majority {majority:.2}",
        a.report.controller_accuracy
    );
    assert!(
        a.report.controller_accuracy > majority + 0.2,
        "held-out controller accuracy {:.2}, majority {majority:.2}",
        a.report.controller_accuracy
    );

    // Read back, it ranks the candidates of a demonstration state exactly as before.
    let back = policy_file::decode(&d, text, &fa.manifest, &fa.weights).expect("decodes");
    let ops = SpecAbstraction::oracle_operators(&d);
    let demo = &demos[0];
    let state = &demo.states[0];
    let cands = candidates(&mut SpecAbstraction::new(&d), &ops, state).expect("candidates");
    let mut rng = Rng::seed_from_u64(0);
    let rank = |c: &Cloned, rng: &mut Rng| {
        NetworkPolicy::new(&d, c, &ops, &demo.task.goal)
            .rank(state, &cands, cands.len(), rng)
            .expect("ranks")
    };
    assert_eq!(rank(&a, &mut rng), rank(&back, &mut rng));
    assert!(
        policy_file::decode(&d, "another spec", &fa.manifest, &fa.weights).is_err(),
        "a policy of another spec is refused"
    );
}

#[test]
fn a_transformer_policy_is_deterministic_and_round_trips() {
    let d = domain("satellites");
    let demos = demos(&d, 10);
    let cfg = CloneConfig {
        hidden: Some(16),
        steps: 10,
        batch: 16,
        ..CloneConfig::new(Architecture::Transformer, 1)
    };
    let text = "spec";
    let files = |c: &Cloned| policy_file::encode(&d, c, text, 1).expect("encodes");
    let a = clone_behaviour(&d, &demos, &cfg).expect("trains");
    let b = clone_behaviour(&d, &demos, &cfg).expect("trains");
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.weights, fb.weights, "same seed, same weights");
    assert!(
        fa.manifest.contains("\"approach\": \"transformer\""),
        "{}",
        fa.manifest
    );
    let back = policy_file::decode(&d, text, &fa.manifest, &fa.weights).expect("decodes");
    let ops = SpecAbstraction::oracle_operators(&d);
    let demo = &demos[1];
    let state = &demo.states[1];
    let cands = candidates(&mut SpecAbstraction::new(&d), &ops, state).expect("candidates");
    let scores = |c: &Cloned| {
        NetworkPolicy::new(&d, c, &ops, &demo.task.goal)
            .scores(state, &cands)
            .expect("scores")
    };
    assert_eq!(scores(&a), scores(&back));
    // A width the heads do not divide is refused.
    let bad = CloneConfig {
        hidden: Some(18),
        ..cfg
    };
    assert!(clone_behaviour(&d, &demos, &bad).is_err());
}

/// FOSAE: the autoencoder trains first and deterministically, its latent bits vary between
/// states (they say something about them), extend the global row the GNN reads, are read for
/// states with more objects than any training state, and the policy round-trips; a manifest
/// without its autoencoder, or a GNN's with one, is refused.
#[test]
fn a_fosae_policy_reads_latent_bits_and_round_trips() {
    use ivntr_learner::policy::fosae::SaeConfig;
    let d = domain("satellites");
    let demos = demos(&d, 20);
    let cfg = CloneConfig {
        hidden: Some(16),
        steps: 20,
        batch: 16,
        sae: SaeConfig {
            steps: 200,
            ..SaeConfig::default()
        },
        ..CloneConfig::new(Architecture::Fosae, 2)
    };
    let text = "spec";
    let files = |c: &Cloned| policy_file::encode(&d, c, text, 2).expect("encodes");
    let a = clone_behaviour(&d, &demos, &cfg).expect("trains");
    let b = clone_behaviour(&d, &demos, &cfg).expect("trains");
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.weights, fb.weights, "same seed, same weights");
    assert_eq!(fa.manifest, fb.manifest);
    assert_eq!(a.architecture(), Architecture::Fosae);
    let v: serde_json::Value = serde_json::from_str(&fa.manifest).expect("json");
    assert_eq!(v["approach"], "fosae");
    let sae = a.sae.as_ref().expect("an autoencoder");
    let latent = sae.sizes().latent();
    assert_eq!(latent, 64, "8 units of 8 bits");
    assert_eq!(
        v["global_dim"].as_u64(),
        Some((a.layout.global_dim + latent) as u64)
    );
    let report = a.report.sae.as_ref().expect("its report");
    assert!(report.loss.is_finite());
    assert!(
        report.bit_changes > 0.0,
        "the latents never change from one state to the next: {report:?}"
    );

    // The network's input: the graph's global row, then the bits.
    let mut machine = ivntr_compiler::eval::Machine::new(&d);
    let demo = &demos[1];
    let state = &demo.states[1];
    let graph = a
        .layout
        .encode(&mut machine, state, &demo.task.goal)
        .expect("encodes");
    let input = a.input(&graph).expect("reads");
    assert_eq!(input.global_row.len(), a.layout.global_dim + latent);
    assert!(
        input.global_row[a.layout.global_dim..]
            .iter()
            .all(|&x| x == 0.0 || x == 1.0)
    );
    // Twice the objects of the state: more than any training state has.
    let rows = [input.node_rows.clone(), input.node_rows.clone()].concat();
    let bits = sae
        .latents(&rows, 2 * graph.nodes)
        .expect("any number of objects");
    assert_eq!(bits.len(), latent);

    let back = policy_file::decode(&d, text, &fa.manifest, &fa.weights).expect("decodes");
    assert_eq!(back.architecture(), Architecture::Fosae);
    let ops = SpecAbstraction::oracle_operators(&d);
    let cands = candidates(&mut SpecAbstraction::new(&d), &ops, state).expect("candidates");
    let scores = |c: &Cloned| {
        NetworkPolicy::new(&d, c, &ops, &demo.task.goal)
            .scores(state, &cands)
            .expect("scores")
    };
    assert_eq!(scores(&a), scores(&back));

    let mut without = v.clone();
    without.as_object_mut().unwrap().remove("sae");
    let Err(err) = policy_file::decode(&d, text, &without.to_string(), &fa.weights) else {
        panic!("a fosae policy without its autoencoder is read");
    };
    assert!(err.to_string().contains("sae"), "{err}");
    let mut gnn = v.clone();
    gnn["approach"] = "gnn".into();
    assert!(policy_file::decode(&d, text, &gnn.to_string(), &fa.weights).is_err());
}

/// Mutated policy files (bytes flipped, truncated, fields swapped) are refused or read, never
/// a panic: the loader checks everything before candle sees it.
#[test]
fn mutated_policy_files_never_panic() {
    use rand::RngExt;
    let d = domain("satellites");
    let demos = demos(&d, 5);
    let text = "spec";
    for arch in [
        Architecture::Gnn,
        Architecture::Transformer,
        Architecture::Fosae,
    ] {
        let cfg = CloneConfig {
            hidden: Some(8),
            steps: 2,
            batch: 8,
            ..CloneConfig::new(arch, 0)
        };
        let c = clone_behaviour(&d, &demos, &cfg).expect("trains");
        let f = policy_file::encode(&d, &c, text, 0).expect("encodes");
        let mut rng = Rng::seed_from_u64(7);
        for case in 0..400 {
            let mut manifest = f.manifest.clone().into_bytes();
            let mut weights = f.weights.clone();
            let target = if case % 2 == 0 {
                &mut manifest
            } else {
                &mut weights
            };
            match rng.random_range(0..3) {
                0 => {
                    let i = rng.random_range(0..target.len());
                    target[i] = rng.random();
                }
                1 => {
                    let n = rng.random_range(0..target.len());
                    target.truncate(n);
                }
                _ => {
                    let i = rng.random_range(0..target.len());
                    target[i] = b"0123456789-\"{}[],:e"[rng.random_range(0..19)];
                }
            }
            let manifest = String::from_utf8_lossy(&manifest);
            let _ = policy_file::decode(&d, text, &manifest, &weights);
        }
    }
}
