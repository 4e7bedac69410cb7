//! Ablations (`--ablate`): each switched-off deviation changes what it says and nothing else,
//! and the files record it.

use crate::common::domain;
use ivntr_compiler::state::State;
use ivntr_compiler::value::ObjId;
use ivntr_learner::ablation::{Ablation, Ablations, Input};
use ivntr_learner::group::Group;
use ivntr_learner::labels::Encoder;
use ivntr_learner::model_file;
use ivntr_learner::operators::{
    AtomStep, GroundAtom, OperatorPredicate, OperatorRules, learn_operators_with,
};
use ivntr_learner::pairs::Normaliser;
use std::collections::BTreeSet;

#[test]
fn ablations_are_named_sorted_and_serialised_by_name() {
    for a in Ablation::ALL {
        assert_eq!(Ablation::parse(a.name()), Some(a));
    }
    assert_eq!(Ablation::parse("everything"), None);
    let set = Ablations::new([Ablation::Tolerant, Ablation::Clamp, Ablation::Tolerant]);
    assert_eq!(set.list(), [Ablation::Clamp, Ablation::Tolerant]);
    assert_eq!(set.names(), "clamp,tolerant");
    assert_eq!(
        serde_json::to_string(&set).unwrap(),
        r#"["clamp","tolerant"]"#
    );
    assert_eq!(Ablations::default().names(), "none");
    assert_eq!(
        set.input(),
        Input {
            abs_differences: true,
            clamp: false
        }
    );
    assert_eq!(set.input().ablations(), Ablations::new([Ablation::Clamp]));
}

#[test]
fn every_ablation_has_its_row_in_the_deviations_table() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/deviations.md");
    let doc = std::fs::read_to_string(path).unwrap();
    for a in Ablation::ALL {
        let row = format!("| `{}` |", a.name());
        assert!(doc.contains(&row), "docs/deviations.md has no row {row}");
    }
}

#[test]
fn without_absolute_differences_the_input_loses_exactly_them() {
    let d = domain("blocks");
    let block = d.type_id("block").unwrap();
    let group = Group {
        types: vec![block, block],
        binding: vec![0, 1],
    };
    let ours = Encoder::new(&d, &group);
    let ablated = Encoder::with_input(
        &d,
        &group,
        Input {
            abs_differences: false,
            clamp: true,
        },
    );
    let k = ours.differences.len();
    assert!(k > 0);
    assert_eq!(ours.width(), ablated.width() + k);
    let task =
        ivntr_compiler::taskgen::generate_one(&d, ivntr_compiler::ir::Dist::Train, 0, 0).unwrap();
    let state: &State = &task.init;
    let g: Vec<ObjId> = (0..state.objects.types.len() as ObjId)
        .filter(|&o| state.objects.types[o as usize] == block)
        .take(2)
        .collect();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    ours.encode(state, &g, &mut a);
    ablated.encode(state, &g, &mut b);
    // Ours is the ablated input with the signed differences' absolute values inserted right
    // after them.
    assert_eq!(a.len(), b.len() + k);
    let found = (0..=b.len() - k).any(|s| {
        a[..s + k] == b[..s + k]
            && a[s + k..s + 2 * k]
                .iter()
                .zip(&a[s..s + k])
                .all(|(abs, x)| *abs == x.abs())
            && a[s + 2 * k..] == b[s + k..]
    });
    assert!(found, "{a:?}\n{b:?}");
}

#[test]
fn an_unclamped_normaliser_extrapolates() {
    let n = Normaliser::of_rows(1, [[0.0f32, 2.0].as_slice()]);
    assert_eq!(n.apply(&[3.0, -1.0]), [1.0, 0.0]);
    let open = n.with_input(Input {
        abs_differences: true,
        clamp: false,
    });
    assert_eq!(open.apply(&[3.0, -1.0, 1.0]), [1.5, -0.5, 0.5]);
}

#[test]
fn operator_rules_tolerate_and_separate_only_when_asked() {
    let d = domain("blocks");
    let stack = d
        .controllers
        .iter()
        .position(|c| c.name == "Stack")
        .unwrap();
    let clear = d.pred_id("Clear").unwrap();
    let preds: Vec<OperatorPredicate> = d
        .predicates
        .iter()
        .map(|p| OperatorPredicate {
            types: p.params.iter().map(|(_, t)| *t).collect(),
            effects: None,
        })
        .collect();
    // Stack(r, b, o) on objects 0 (the robot), 1 and 2: `Clear(o)` before 199 of 200 steps.
    let objects: Vec<ObjId> = vec![0, 1, 2];
    let with: BTreeSet<GroundAtom> = [(clear, vec![2])].into();
    let without: BTreeSet<GroundAtom> = BTreeSet::new();
    let steps: Vec<AtomStep> = (0..200)
        .map(|i| AtomStep {
            controller: stack,
            objects: &objects,
            before: if i == 7 { &without } else { &with },
            after: &without,
        })
        .collect();
    let op = |rules| {
        learn_operators_with(&d, &preds, &steps, rules)
            .into_iter()
            .find(|o| o.controller == stack)
            .unwrap()
    };
    let ours = op(OperatorRules::default());
    assert!(ours.pre.iter().any(|a| a.pred == clear && a.args == [2]));
    assert_eq!(ours.distinct, [(1, 2)]);
    let reference = op(OperatorRules::ablated(&Ablations::new([
        Ablation::Tolerant,
        Ablation::NotEqual,
    ])));
    assert!(reference.pre.is_empty(), "{:?}", reference.pre);
    assert!(reference.distinct.is_empty());
    assert_eq!(ours.add, reference.add);
    assert_eq!(ours.del, reference.del);
}

#[test]
fn a_model_records_its_ablations_and_reads_them_back() {
    let dir =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/models/satellites");
    let read = |f: &str| std::fs::read(dir.join(f)).unwrap();
    let spec = ivntr_domains::find("satellites").unwrap().source;
    let d = domain("satellites");
    let (manifest, classifiers, samplers) = (
        String::from_utf8(read("model.json")).unwrap(),
        read("classifiers.safetensors"),
        read("samplers.safetensors"),
    );
    assert!(!manifest.contains("\"ablations\""));
    let mut model = model_file::decode(&d, spec, &manifest, &classifiers, &samplers).unwrap();
    assert!(model.ablations.is_empty());
    assert!(
        model
            .samplers
            .iter()
            .flatten()
            .all(|s| s.gaussian.normaliser.clamp)
    );
    // Written out and read back: the manifest and the model it decodes to.
    let round_trip = |model: &ivntr_learner::model::Model| {
        let files = model_file::encode(&d, model, spec, 0).unwrap();
        let back = model_file::decode(
            &d,
            spec,
            &files.manifest,
            &files.classifiers,
            &files.samplers,
        )
        .unwrap();
        (files.manifest, back)
    };
    model.ablations = Ablations::new([Ablation::Acceptor, Ablation::Clamp]);
    let (written, back) = round_trip(&model);
    assert!(
        written.contains("\"ablations\": [\n    \"clamp\",\n    \"acceptor\"\n  ]"),
        "{}",
        &written[..400]
    );
    assert_eq!(back.ablations, model.ablations);
    // A rehearsed selection is recorded too, and only when it happened (the fixture's bytes
    // were written before the field existed).
    assert!(!manifest.contains("\"rehearsed\"") && !back.rehearsed);
    model.rehearsed = true;
    let (written, again) = round_trip(&model);
    assert!(written.contains("\"rehearsed\": true") && again.rehearsed);
    assert!(back.samplers.iter().flatten().all(|s| {
        !s.gaussian.normaliser.clamp && s.acceptor.as_ref().is_none_or(|a| !a.normaliser.clamp)
    }));
    // A base may record only the input encodings, and its width must be the ablated one.
    let mut v: serde_json::Value = serde_json::from_str(&manifest).unwrap();
    v["pool"]["bases"][0]["ablations"] = serde_json::json!(["tolerant"]);
    let text = serde_json::to_string_pretty(&v).unwrap();
    let e = model_file::decode(&d, spec, &text, &classifiers, &samplers).unwrap_err();
    assert!(e.to_string().contains("abs-differences and clamp"), "{e}");
    let binary = v["pool"]["bases"].as_array().unwrap().iter().position(|b| {
        b["types"].as_array().unwrap().len() == 2
            && !b["differences"].as_array().unwrap().is_empty()
    });
    if let Some(k) = binary {
        let mut v: serde_json::Value = serde_json::from_str(&manifest).unwrap();
        v["pool"]["bases"][k]["ablations"] = serde_json::json!(["abs-differences"]);
        let text = serde_json::to_string_pretty(&v).unwrap();
        let e = model_file::decode(&d, spec, &text, &classifiers, &samplers).unwrap_err();
        assert!(e.to_string().contains("input_width"), "{e}");
    }
}
