//! The README's tour of the CLI (and docs/cli.md) stays true: every `$B ...` command line of their `sh` blocks names
//! a subcommand that exists, and every flag it shows is one that subcommand's `--help` lists.

use std::process::Command;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_granbub")
}

fn help(chain: &[String]) -> String {
    let o = Command::new(exe())
        .args(chain)
        .arg("--help")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "granbub {} --help exits {:?}: {}",
        chain.join(" "),
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The subcommand names of a `--help` text (its `Commands:` section).
fn subcommands(help: &str) -> Vec<String> {
    let Some(i) = help.find("Commands:") else {
        return Vec::new();
    };
    help[i..]
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

/// The `$B ...` commands of the README's `sh` blocks, each split into words (comments and `&&`
/// chains split off).
fn tour_commands(readme: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut in_sh = false;
    for line in readme.lines() {
        if line.starts_with("```") {
            in_sh = line.trim() == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let code = line.split(" #").next().unwrap_or("");
        for part in code.split("&&") {
            let words: Vec<String> = part.split_whitespace().map(str::to_string).collect();
            if words.first().is_some_and(|w| w == "$B") {
                out.push(words[1..].to_vec());
            }
        }
    }
    out
}

#[test]
fn every_tour_command_and_flag_exists() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../");
    let readme = std::fs::read_to_string(format!("{root}README.md")).unwrap();
    assert!(
        tour_commands(&readme).len() >= 15,
        "the tour lost its commands"
    );
    // the README's tour and the reference of docs/cli.md
    let cli = std::fs::read_to_string(format!("{root}docs/cli.md")).unwrap();
    let commands: Vec<Vec<String>> = tour_commands(&readme)
        .into_iter()
        .chain(tour_commands(&cli))
        .collect();
    let top = subcommands(&help(&[]));
    for words in commands {
        if words[0].starts_with('-') {
            // `$B --help`: the top level's own flags
            let top_help = help(&[]);
            assert!(top_help.contains(words[0].as_str()), "{words:?}");
            continue;
        }
        let mut chain = vec![words[0].clone()];
        assert!(
            top.contains(&chain[0]),
            "README: `granbub {}` is no command",
            words.join(" ")
        );
        let mut text = help(&chain);
        for w in &words[1..] {
            if subcommands(&text).contains(w) {
                chain.push(w.clone());
                text = help(&chain);
            } else {
                break;
            }
        }
        for w in words.iter().filter(|w| w.starts_with("--")) {
            let flag = w.split('=').next().unwrap();
            assert!(
                text.contains(flag),
                "README: `granbub {}` shows {flag}, which `granbub {} --help` does not list",
                words.join(" "),
                chain.join(" ")
            );
        }
    }
}

#[test]
fn the_check_sees_a_stale_flag() {
    let readme = "```sh\n$B model --d-star 1 --no-such-flag\n```\n";
    let c = tour_commands(readme);
    assert_eq!(c, vec![vec!["model", "--d-star", "1", "--no-such-flag"]]);
    let text = help(&["model".to_string()]);
    assert!(text.contains("--d-star") && !text.contains("--no-such-flag"));
}
