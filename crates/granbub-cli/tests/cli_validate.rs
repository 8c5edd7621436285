//! `granbub validate`: exit codes and JSON of a small case.

use assert_cmd::Command;

#[test]
fn validate_packed_bed_at_test_size_passes_with_json() {
    let out = Command::cargo_bin("granbub")
        .unwrap()
        .args(["validate", "packed-bed", "--size", "test", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["case"], "packed-bed");
    assert_eq!(v["pass"], true);
    assert_eq!(v["checks"].as_array().unwrap().len(), 6);
}

#[test]
fn validate_unknown_case_is_a_usage_error() {
    let out = Command::cargo_bin("granbub")
        .unwrap()
        .args(["validate", "bogus"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("fluidization") && err.contains("all"), "{err}");
}
