//! Re-reads every exported run under docs/reproduction with the current classifier and prints
//! the verdict each shipped summary.json holds beside the verdict of the current rules, as the
//! Markdown table of docs/reproduction/verdicts.md.
//!
//! `cargo run --release -p granbub-sim --example reread_verdicts -- docs/reproduction`

fn main() {
    let root = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "docs/reproduction".to_string());
    let rows = granbub_sim::output::reread_exports(std::path::Path::new(&root));
    print!("{}", granbub_sim::output::reread_table(&rows));
}
