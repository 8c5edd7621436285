//! Hostile input: mutated case files (random keys, types, values, truncation, garbage) and mutated
//! `--set` overrides never panic; each gives either a valid case (whose derived numbers are finite)
//! or a one-line error. 10 000 mutated inputs per property.

use granbub_sim::case::Case;
use proptest::prelude::*;

fn demo_text() -> String {
    Case::demo().to_toml()
}

/// Values of every TOML type, sensible and not.
fn any_value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| if v.is_finite() {
            format!("{v:?}")
        } else {
            "nan".into()
        }),
        Just("-1".to_string()),
        Just("0".to_string()),
        Just("1e308".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("true".to_string()),
        Just("\"\"".to_string()),
        "\"[a-z_]{0,12}\"",
        Just("[1, 2, 3]".to_string()),
        Just("[[0.6, 1.0]]".to_string()),
        Just("{ a = 1 }".to_string()),
        (0.0f64..3.0).prop_map(|v| format!("{v}")),
    ]
}

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    ReplaceValue(usize, String),
    InsertKey(usize, String, String),
    DeleteLine(usize),
    Garbage(usize, Vec<u8>),
    RenameKey(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any_value()).prop_map(|(l, v)| Mutation::ReplaceValue(l, v)),
        (any::<usize>(), "[a-z_]{1,14}", any_value())
            .prop_map(|(l, k, v)| Mutation::InsertKey(l, k, v)),
        any::<usize>().prop_map(Mutation::DeleteLine),
        (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(p, b)| Mutation::Garbage(p, b)),
        (any::<usize>(), "[a-z_]{1,14}").prop_map(|(l, k)| Mutation::RenameKey(l, k)),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let n = lines.len().max(1);
    match m {
        Mutation::Truncate(p) => {
            let mut cut = p % (text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
        Mutation::ReplaceValue(l, v) => {
            let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            let k = l % n;
            if let Some((key, _)) = lines.get(k).and_then(|s| s.split_once('=')) {
                out[k] = format!("{key}= {v}");
            }
            out.join("\n")
        }
        Mutation::InsertKey(l, key, v) => {
            let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            out.insert(l % (lines.len() + 1), format!("{key} = {v}"));
            out.join("\n")
        }
        Mutation::DeleteLine(l) => {
            let mut out: Vec<&str> = lines.clone();
            if !out.is_empty() {
                out.remove(l % n);
            }
            out.join("\n")
        }
        Mutation::Garbage(p, bytes) => {
            let mut b = text.as_bytes().to_vec();
            let at = p % (b.len() + 1);
            b.splice(at..at, bytes.iter().copied());
            String::from_utf8_lossy(&b).into_owned()
        }
        Mutation::RenameKey(l, key) => {
            let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            let k = l % n;
            if let Some((_, val)) = lines.get(k).and_then(|s| s.split_once('=')) {
                out[k] = format!("{key} ={val}");
            }
            out.join("\n")
        }
    }
}

fn check(result: Result<Case, granbub_sim::case::CaseError>) -> Result<(), TestCaseError> {
    match result {
        Ok(case) => {
            let d = case.derived();
            prop_assert!(
                d.dt.is_finite() && d.dt > 0.0,
                "valid case with dt {}",
                d.dt
            );
            prop_assert!(case.d_star().is_finite() && case.drho_star().is_finite());
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(!msg.trim().is_empty(), "empty error message");
            prop_assert!(!msg.contains('\n'), "error is not one line: {msg}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_case_files_never_panic(ms in proptest::collection::vec(mutation(), 1..4)) {
        let mut text = demo_text();
        for m in &ms {
            text = apply(&text, m);
        }
        check(Case::from_toml_str(&text, &[]))?;
    }

    #[test]
    fn mutated_set_overrides_never_panic(
        key in prop_oneof![
            Just("cluster.d_star".to_string()), Just("cluster.drho_star".to_string()),
            Just("cluster.width".to_string()), Just("geometry.width".to_string()),
            Just("time.end_time".to_string()), Just("gas.velocity".to_string()),
            Just("seed".to_string()), "[a-z_.]{1,20}"
        ],
        value in any_value(),
        eq in prop_oneof![Just("="), Just(""), Just("=="), Just(" = ")],
    ) {
        let set = format!("{key}{eq}{value}");
        check(Case::builtin_with("demo", &[set]))?;
    }
}

/// Inputs the mutation tests found: each must be a clean error, not a case with an unusable number.
#[test]
fn found_by_mutation_are_clean_errors() {
    for set in [
        "cluster.drho_star=1e308",
        "material.youngs_modulus=7.318805039147057e-309",
        "bulk.diameter=7.318805039147057e-309",
    ] {
        let e = Case::builtin_with("demo", &[set.to_string()])
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\n') && !e.is_empty(), "{set}: {e}");
    }
}
