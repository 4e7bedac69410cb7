//! Point-cloud classifiers (Engrave): a group whose types carry clouds gets a PointNet encoder,
//! trained once on the group's single-entry probes; a classifier on its features recovers a
//! predicate that only the clouds show, deterministically, and survives a round trip through
//! the weights file; a pose relation between two blocks reads their poses, not their clouds.

use crate::common::{agreement, demos, domain};
use ivntr_learner::classifier::Classifier;
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Labels, oracle_vector};
use ivntr_learner::pairs::{Normaliser, Pairs};
use ivntr_learner::pointnet::{PretrainConfig, pretrain, probe_heads};
use ivntr_learner::search::{GroupData, SearchConfig, allowed_rows};
use ivntr_learner::training::{Job, TrainConfig, train_parallel};
use ivntr_learner::transitions::Transitions;

/// A classifier of `pred`'s true effect vector on `group`'s data, reading raw inputs.
fn learn(data: &GroupData, v: &ivntr_learner::labels::EffectVector) -> Classifier {
    let job = Job {
        train: Labels::new(&data.train, v),
        val: Labels::new(&data.val, v),
        seed: 0,
    };
    assert!(!job.train.one.is_empty());
    let c = train_parallel(
        &data.train,
        &data.val,
        &data.normaliser,
        &[job],
        &TrainConfig::default(),
        1,
    )
    .unwrap()
    .remove(0);
    Classifier {
        clouds: data.clouds.clone(),
        ..c
    }
}

/// FaceUp is an `unobserved` flag: the network sees only which way the clouds' points and
/// normals look. A block's dent (the bottom of an engraved pair) likewise.
#[test]
fn engrave_face_up_is_recovered_from_the_clouds_alone() {
    let d = domain("engrave");
    let t = Transitions::from_demos(&demos(&d, 30), 0);
    let block = d.type_id("block").unwrap();
    let group = Group {
        types: vec![block],
        binding: vec![0],
    };
    let start = std::time::Instant::now();
    let data = GroupData::new(&d, &t, &group, &SearchConfig::default()).unwrap();
    eprintln!(
        "encoder trained, {} + {} pairs embedded in {:.1} s",
        data.train.len(),
        data.val.len(),
        start.elapsed().as_secs_f64()
    );
    let encoder = data
        .clouds
        .clone()
        .expect("a block's clouds get an encoder");
    assert_eq!(encoder.shape.sets, 1, "pcd and norm are one point set");
    assert_eq!(encoder.shape.channels, 6);
    assert_eq!(data.train.width, encoder.out_width());

    let v = oracle_vector(&d, d.pred_id("FaceUp").unwrap());
    let c = learn(&data, &v);
    let a = agreement(&d, &group, "FaceUp", &c, &t);
    eprintln!("FaceUp: {:.2}%", 100.0 * a);
    assert!(a >= 0.99, "FaceUp agreement {a}");

    // Same seed, same encoder, bit for bit (a short pretraining: the steps are the same code).
    let raw = Pairs::build(&d, &group, &t, &t.train);
    let norm = Normaliser::fit(&raw);
    let heads = probe_heads(&raw, &allowed_rows(&d, &t, &group));
    let short = PretrainConfig {
        steps: 20,
        ..PretrainConfig::default()
    };
    let e1 = pretrain(&raw, &norm, &heads, 7, &short).unwrap();
    let e2 = pretrain(&raw, &norm, &heads, 7, &short).unwrap();
    assert!(e1.same_as(&e2), "pretraining is deterministic per seed");
    let e3 = pretrain(&raw, &norm, &heads, 8, &short).unwrap();
    assert!(!e1.same_as(&e3), "another seed, other weights");
    let rows = &data_rows(&d, &group, &t)[..];
    assert_eq!(e1.embed(rows).unwrap(), e2.embed(rows).unwrap());
    // The cache answers as the point network does.
    assert_eq!(e1.embed(rows).unwrap(), e1.clone().embed(rows).unwrap());

    // Through the weights file and back: the same logits.
    let mut named = ivntr_learner::tensors::Named::default();
    named.push_classifier("B1", &c).unwrap();
    let bytes = named.serialize().unwrap();
    let loaded = ivntr_learner::tensors::Loaded::parse(&bytes, "test").unwrap();
    let shape = ivntr_learner::labels::Encoder::new(&d, &group).cloud_shape();
    let back = loaded
        .classifier_of("B1", shape, c.hidden(), c.val_loss)
        .unwrap();
    assert_eq!(back.logits(rows).unwrap(), c.logits(rows).unwrap());
    assert!(
        loaded
            .classifier("B1", shape.width(), c.hidden(), c.val_loss)
            .is_err(),
        "a cloud classifier read without its encoder is refused"
    );
}

/// Whether a classifier's first layer reads nothing past the first `flat` columns.
fn reads_flat_only(c: &Classifier, flat: usize) -> bool {
    let w = c.layers[0].0.to_vec2::<f32>().unwrap();
    w[flat..].iter().all(|row| row.iter().all(|&x| x == 0.0))
}

/// A pose relation between two blocks is learned from their flat features (poses and their
/// differences), not from the pooled cloud features that let a classifier fit the
/// demonstrations without it; a relation only the clouds show (Matched: the relief of one
/// block mirrors the other's) keeps them.
///
/// With the seed invention gives the On vector's network (as here, on 100 demonstrations of
/// seed 0), the flat classifier reads 100 % of held-out groundings right and the one on every
/// input 91.9 %. Not from every seed: from network seed 0 the flat one reached 91.7 %, a
/// reminder that one network per vector is a draw, and the pool's other On-like candidates
/// matter.
#[test]
fn engrave_on_reads_poses_and_matched_reads_clouds() {
    let d = domain("engrave");
    let t = Transitions::from_demos(&demos(&d, 100), 0);
    let block = d.type_id("block").unwrap();
    let group = Group {
        types: vec![block, block],
        binding: vec![0, 1],
    };
    // Invention's settings for binary groups (a wider network, more steps).
    let search = ivntr_learner::pool::InventConfig::new(0, 2).binary;
    let data = GroupData::new(&d, &t, &group, &search).unwrap();
    let flat = data.clouds.as_ref().unwrap().shape.flat;
    assert!(flat > 0 && flat < data.train.width);
    let cfg = search.train.clone();
    let mut scores = Vec::new();
    for pred in ["On", "Matched"] {
        let v = oracle_vector(&d, d.pred_id(pred).unwrap());
        let job = Job {
            train: Labels::new(&data.train, &v),
            val: Labels::new(&data.val, &v),
            // The seed invention gives this vector's network.
            seed: ivntr_learner::search::job_seed(search.seed, &group, &v),
        };
        let kept = data.train_all(std::slice::from_ref(&job), &cfg, 2).unwrap();
        let full =
            train_parallel(&data.train, &data.val, &data.normaliser, &[job], &cfg, 2).unwrap();
        let with_clouds = |c: &Classifier| Classifier {
            clouds: data.clouds.clone(),
            ..c.clone()
        };
        let (k, f) = (with_clouds(&kept[0]), with_clouds(&full[0]));
        let (ak, af) = (
            agreement(&d, &group, pred, &k, &t),
            agreement(&d, &group, pred, &f, &t),
        );
        eprintln!(
            "{pred}: kept {:.2}% (val loss {}, flat only: {}), every input {:.2}% (val loss {})",
            100.0 * ak,
            k.val_loss,
            reads_flat_only(&k, flat),
            100.0 * af,
            f.val_loss
        );
        scores.push((reads_flat_only(&k, flat), ak, af));
    }
    let (on, matched) = (scores[0], scores[1]);
    assert!(on.0, "On is kept on the flat features");
    assert!(on.1 > on.2, "and reads held-out states better so: {on:?}");
    assert!(!matched.0, "Matched keeps the clouds");
    assert!(matched.1 >= 0.95, "{matched:?}");
}

/// Raw inputs of every grounding of the held-out states.
fn data_rows(d: &ivntr_compiler::ir::Domain, group: &Group, t: &Transitions) -> Vec<f32> {
    let encoder = ivntr_learner::labels::Encoder::new(d, group);
    let mut rows = Vec::new();
    for &i in t.val.iter().take(20) {
        let s = &t.all[i].before;
        for g in ivntr_learner::labels::groundings(group, s) {
            encoder.encode(s, &g, &mut rows);
        }
    }
    rows
}
