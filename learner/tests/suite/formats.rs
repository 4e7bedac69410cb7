//! The model and pool files: a committed model (the fuzzing fixture, `fuzz/models/satellites`)
//! reads back and writes out byte for byte, and each kind of damage is refused with the
//! [`FormatError`] variant that names it.

use ivntr_learner::format_error::{Artifact, FormatError};
use ivntr_learner::model_file;
use ivntr_learner::tensors::WeightsError;
use serde_json::Value;
use std::path::PathBuf;

struct Fixture {
    spec: &'static str,
    manifest: String,
    classifiers: Vec<u8>,
    samplers: Vec<u8>,
}

fn fixture() -> Fixture {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/models/satellites");
    let read = |f: &str| std::fs::read(dir.join(f)).expect("the committed fixture model");
    Fixture {
        spec: ivntr_domains::find("satellites").unwrap().source,
        manifest: String::from_utf8(read("model.json")).unwrap(),
        classifiers: read("classifiers.safetensors"),
        samplers: read("samplers.safetensors"),
    }
}

fn decode(fx: &Fixture, manifest: &str) -> Result<ivntr_learner::model::Model, FormatError> {
    let d = crate::common::domain("satellites");
    model_file::decode(&d, fx.spec, manifest, &fx.classifiers, &fx.samplers)
}

fn edited(fx: &Fixture, edit: impl Fn(&mut Value)) -> String {
    let mut v: Value = serde_json::from_str(&fx.manifest).unwrap();
    edit(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

#[test]
fn a_model_reads_back_and_writes_out_byte_for_byte() {
    let fx = fixture();
    let d = crate::common::domain("satellites");
    let model = decode(&fx, &fx.manifest).unwrap();
    let seed = serde_json::from_str::<Value>(&fx.manifest).unwrap()["seed"]
        .as_u64()
        .unwrap();
    let files = model_file::encode(&d, &model, fx.spec, seed).unwrap();
    assert_eq!(files.classifiers, fx.classifiers);
    assert_eq!(files.samplers, fx.samplers);
    // The climb's steps are a report of how the selection went, not part of the model: a model
    // read back has none. The fixture predates the `missed` score, which reads back as NaN and
    // is written as `null`, and the `stuck` one, which reads back as 0. Everything else is the
    // same text.
    let expected = edited(&fx, |v| {
        let s = &v["selection"];
        v["selection"] = serde_json::json!({
            "stuck": s.get("stuck").cloned().unwrap_or(serde_json::json!(0.0)),
            "missed": s.get("missed").cloned().unwrap_or(Value::Null),
            "by_steps": s["by_steps"],
            "unsound": s["unsound"],
            "by_near": s["by_near"],
            "by_length": s["by_length"],
            "added": [],
        });
    });
    let expected = format!("{expected}\n");
    let first = files
        .manifest
        .lines()
        .zip(expected.lines())
        .position(|(a, b)| a != b);
    assert_eq!(first, None, "model.json differs at line {first:?}");
    assert_eq!(files.manifest.len(), expected.len());
}

#[test]
fn each_kind_of_damage_is_refused_with_its_own_error() {
    let fx = fixture();
    let shape = decode(
        &fx,
        &edited(&fx, |v| {
            v["operators"][1].as_object_mut().unwrap().remove("pre");
        }),
    )
    .unwrap_err();
    match &shape {
        FormatError::Shape { path, .. } => assert_eq!(path, "operators[1]"),
        other => panic!("{other}"),
    }
    assert!(shape.to_string().contains("missing field `pre`"), "{shape}");
    let wrong_type = decode(
        &fx,
        &edited(&fx, |v| v["pool"]["bases"][0]["hidden"] = "wide".into()),
    )
    .unwrap_err();
    assert!(
        matches!(&wrong_type, FormatError::Shape { path, .. } if path == "pool.bases[0].hidden"),
        "{wrong_type}"
    );
    let effect = decode(
        &fx,
        &edited(&fx, |v| {
            let e = v["pool"]["candidates"][0]["effects"]
                .as_object_mut()
                .unwrap();
            let first = e.keys().next().unwrap().clone();
            e[&first] = "sometimes".into();
        }),
    )
    .unwrap_err();
    assert!(
        effect.to_string().contains("unknown variant `sometimes`"),
        "{effect}"
    );
    let older = decode(&fx, &edited(&fx, |v| v["schema"] = "ivntr.model/3".into())).unwrap_err();
    assert!(
        matches!(
            &older,
            FormatError::OlderSchema { found, artifact: Artifact::Model, .. } if found == "ivntr.model/3"
        ),
        "{older}"
    );
    let other_spec =
        decode(&fx, &edited(&fx, |v| v["spec_hash"] = "fnv1a64:0".into())).unwrap_err();
    assert!(
        matches!(&other_spec, FormatError::OtherSpec { recorded, .. } if recorded == "fnv1a64:0"),
        "{other_spec}"
    );
    let invalid = decode(
        &fx,
        &edited(&fx, |v| v["operators"][0]["controller"] = "Teleport".into()),
    )
    .unwrap_err();
    assert!(
        matches!(&invalid, FormatError::Invalid { what, .. } if what == "operator 1"),
        "{invalid}"
    );
    assert!(matches!(
        decode(&fx, "{ not json").unwrap_err(),
        FormatError::Json { .. }
    ));
    let d = crate::common::domain("satellites");
    let truncated = model_file::decode(
        &d,
        fx.spec,
        &fx.manifest,
        &fx.classifiers[..fx.classifiers.len() / 2],
        &fx.samplers,
    )
    .unwrap_err();
    assert!(
        matches!(&truncated, FormatError::Weights(WeightsError::Corrupt { file, .. }) if file == "classifiers.safetensors"),
        "{truncated}"
    );
}

#[test]
fn a_pool_reads_back_and_writes_out_byte_for_byte() {
    use ivntr_learner::pool_file;
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/pools/satellites");
    let text = std::fs::read_to_string(dir.join("pool.json")).unwrap();
    let weights = std::fs::read(dir.join("pool.safetensors")).unwrap();
    let d = crate::common::domain("satellites");
    let spec = ivntr_domains::find("satellites").unwrap().source;
    let pool = pool_file::read(&d, spec, &text, &weights).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    let info = pool_file::RunInfo {
        seed: v["seed"].as_u64().unwrap(),
        demos: v["demos"].as_u64().unwrap() as usize,
        transitions: v["transitions"].as_u64().unwrap() as usize,
        spec_hash: model_file::spec_hash(spec),
    };
    let again = serde_json::to_string_pretty(&pool_file::manifest(&d, &pool, &info)).unwrap();
    assert!(
        again.trim_end() == text.trim_end(),
        "pool.json does not round-trip"
    );
    assert_eq!(pool_file::weights(&pool).unwrap(), weights);
    // Another domain's spec is refused before the file's shape is looked at.
    let blocks = crate::common::domain("blocks");
    let other = ivntr_domains::find("blocks").unwrap().source;
    assert!(matches!(
        pool_file::read(&blocks, other, &text, &weights).unwrap_err(),
        FormatError::OtherSpec {
            artifact: Artifact::Pool,
            ..
        }
    ));
}
