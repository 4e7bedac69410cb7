//! `ivntr learn` tells an author what to act on: a controller the demonstrations never use, one
//! used in a handful of steps, a predicate no learned operator mentions.

use crate::support::{SMALL, run_ok as ivntr};

#[test]
fn learn_warns_about_controllers_and_predicates_the_data_cannot_support() {
    let spec = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/advice/satellites-unused.ivn"
    );
    let dir = std::env::temp_dir().join(format!("ivntr-advice-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demos = dir.join("demos.json");
    let d = demos.to_str().unwrap();
    ivntr(&["demos", spec, "-n", "8", "--quiet", "-o", d]);
    let model = dir.join("model");
    let mut args = vec![
        "learn",
        spec,
        "--demos",
        d,
        "-o",
        model.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(&SMALL);
    let out = ivntr(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning: controller `Spin` never occurs in the demonstrations"),
        "{err}"
    );
    // Eight demonstrations: every controller they use has fewer than 20 steps.
    assert!(
        err.contains("warning: controller `Calibrate` is demonstrated in only"),
        "{err}"
    );
    assert!(
        err.contains("warning: predicate `Far` is in the model but no operator"),
        "{err}"
    );
    // The bundled spec with enough demonstrations has none of these.
    let bundled = dir.join("bundled.json");
    let b = bundled.to_str().unwrap();
    ivntr(&["demos", "satellites", "-n", "60", "--quiet", "-o", b]);
    let model = dir.join("bundled-model");
    let mut args = vec![
        "learn",
        "satellites",
        "--demos",
        b,
        "-o",
        model.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(&SMALL);
    let out = ivntr(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("never occurs") && !err.contains("is in the model but"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
