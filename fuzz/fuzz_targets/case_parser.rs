//! Fuzz target of the case parser: any bytes as a case file (and as a `--set` override) either
//! give a clean error or a valid case whose TOML parses back to the same case. Never a panic.
#![no_main]

use granbub_sim::case::Case;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    // the whole input as a case file
    if let Ok(case) = Case::from_toml_str(&text, &[]) {
        case.validate().expect("a parsed case is valid");
        let again = Case::from_toml_str(&case.to_toml(), &[]).expect("its TOML parses back");
        assert_eq!(again, case);
    }
    // the first line as a --set override of the demo case
    let first = text.lines().next().unwrap_or("").to_string();
    let _ = Case::builtin_with("demo", &[first]);
});
