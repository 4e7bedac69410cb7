//! `ivntr invent` end to end: a small run writes a pool whose manifest names its tensors, whose
//! bytes do not depend on the thread count, and whose report recovers IsCalibrated.

use std::path::Path;
use std::process::Output;

use crate::support::run as ivntr;

fn ok(out: &Output) -> &Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn invent(demos: &Path, out: &Path, threads: &str) -> serde_json::Value {
    let o = ivntr(&[
        "invent",
        "satellites",
        "--demos",
        demos.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--unary-budget",
        "6",
        "--binary-budget",
        "2",
        "--binary-steps",
        "150",
        "--threads",
        threads,
        "--json",
    ]);
    serde_json::from_slice(&ok(&o).stdout).expect("json report")
}

#[test]
fn invent_writes_a_deterministic_pool_and_reports_agreement() {
    let dir = std::env::temp_dir().join(format!("ivntr-invent-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demos = dir.join("demos.json");
    ok(&ivntr(&[
        "demos",
        "satellites",
        "-n",
        "40",
        "--quiet",
        "-o",
        demos.to_str().unwrap(),
    ]));
    let (a, b) = (dir.join("a"), dir.join("b"));
    let report = invent(&demos, &a, "2");
    invent(&demos, &b, "1");

    assert_eq!(report["schema"], "ivntr.pool/5");
    assert!(report["wall_seconds"].as_f64().unwrap() > 0.0);
    let candidates = report["candidates"].as_array().unwrap();
    assert!(!candidates.is_empty());
    for c in candidates {
        for key in ["name", "types", "effects", "val_loss", "formula"] {
            assert!(!c[key].is_null(), "{key} in {c}");
        }
        let effects = c["effects"].as_object().unwrap();
        assert_eq!(effects.len(), 8, "one entry per Satellites controller");
        assert!(effects.values().any(|e| e != "none"));
    }
    let calibrated = candidates
        .iter()
        .filter(|c| c["agreement"]["predicate"] == "IsCalibrated")
        .filter_map(|c| c["agreement"]["fraction"].as_f64())
        .fold(0.0, f64::max);
    assert!(
        calibrated >= 0.99,
        "IsCalibrated best {calibrated}: {report}"
    );

    // Same seed, same files, whatever the thread count.
    for f in ["pool.json", "pool.safetensors"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    // The safetensors header lists exactly the tensors the manifest names.
    let bytes = std::fs::read(a.join("pool.safetensors")).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("pool.json")).unwrap()).unwrap();
    let mut named: Vec<String> = manifest["bases"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|b| b["tensors"].as_array().unwrap().clone())
        .map(|t| t.as_str().unwrap().to_string())
        .collect();
    let mut stored: Vec<String> = header
        .as_object()
        .unwrap()
        .keys()
        .filter(|k| *k != "__metadata__")
        .cloned()
        .collect();
    named.sort();
    stored.sort();
    assert_eq!(named, stored);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn invent_rejects_bad_inputs_with_a_message() {
    let dir = std::env::temp_dir().join(format!("ivntr-invent-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    let o = ivntr(&[
        "invent",
        "satellites",
        "--demos",
        "/nonexistent/demos.json",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot read"));
    // Demonstrations of another domain.
    let demos = dir.join("blocks.json");
    ok(&ivntr(&[
        "demos",
        "blocks",
        "-n",
        "2",
        "--quiet",
        "-o",
        demos.to_str().unwrap(),
    ]));
    let o = ivntr(&[
        "invent",
        "satellites",
        "--demos",
        demos.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("blocks"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!out.exists(), "nothing written on failure");
    // No pretraining at all is not a setting.
    let engrave = dir.join("engrave.json");
    ok(&ivntr(&[
        "demos",
        "engrave",
        "-n",
        "2",
        "--quiet",
        "-o",
        engrave.to_str().unwrap(),
    ]));
    let o = ivntr(&[
        "invent",
        "engrave",
        "--demos",
        engrave.to_str().unwrap(),
        "--encoder-steps",
        "0",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--encoder-steps must be at least 1"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!out.exists(), "nothing written on failure");
    std::fs::remove_dir_all(&dir).ok();
}
