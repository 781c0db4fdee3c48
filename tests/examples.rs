//! What a new user reads works: every subcommand's help shows the default
//! of each of its options and at least one example; every example in the
//! help and in the README runs as written (shortened where it would take
//! minutes, see [`shortened`]); the renamed flags' old names still work and
//! are hidden.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::text;

const MANIFEST: &str = env!("CARGO_MANIFEST_DIR");

/// The top-level help's subcommands, with `sweep` expanded into its own.
fn subcommands() -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for name in listed_commands(&[]) {
        if name == "sweep" {
            for sub in listed_commands(&["sweep"]) {
                out.push(vec![name.clone(), sub]);
            }
        } else {
            out.push(vec![name]);
        }
    }
    out
}

/// The names under "Commands:" in `wildtwin PARENT --help` (less `help`).
fn listed_commands(parent: &[&str]) -> Vec<String> {
    let help = help_of(parent);
    let section = help.split("Commands:").nth(1).expect("a Commands: section");
    section
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|n| *n != "help")
        .map(str::to_string)
        .collect()
}

fn help_of(command: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args(command)
        .arg("--help")
        .output()
        .expect("the binary runs");
    assert!(o.status.success(), "{command:?} --help: {}", text(&o.stderr));
    text(&o.stdout)
}

/// One option or argument of a help page: its spec (`--out <OUT>`,
/// `[SITE]`) and its text.
struct Item {
    spec: String,
    text: String,
}

/// The items of the help's `Arguments:` and `Options:` sections.
fn items(help: &str) -> Vec<Item> {
    let mut out: Vec<Item> = Vec::new();
    let mut inside = false;
    for line in help.lines() {
        if line == "Arguments:" || line == "Options:" {
            inside = true;
            continue;
        }
        if !line.starts_with(' ') {
            inside = false;
            continue;
        }
        if !inside {
            continue;
        }
        let indent = line.len() - line.trim_start().len();
        let body = line.trim_start();
        let starts_item =
            indent <= 6 && (body.starts_with('-') || body.starts_with('[') || body.starts_with('<'));
        if starts_item {
            let (spec, rest) = body.split_once("  ").unwrap_or((body, ""));
            out.push(Item {
                spec: spec.to_string(),
                text: rest.trim().to_string(),
            });
        } else if let Some(item) = out.last_mut() {
            item.text.push(' ');
            item.text.push_str(body);
        }
    }
    out
}

/// The example command lines of a help page (after `Examples`), without
/// their comments.
fn help_examples(help: &str) -> Vec<String> {
    let Some(section) = help.split("\nExamples").nth(1) else {
        return Vec::new();
    };
    section
        .lines()
        .skip(1)
        .filter_map(|l| l.trim_start().strip_prefix("wildtwin "))
        .map(|l| without_comment(l).to_string())
        .collect()
}

fn without_comment(line: &str) -> &str {
    line.split(" #").next().unwrap_or(line).trim()
}

#[test]
fn every_help_shows_its_defaults_and_examples() {
    let commands = subcommands();
    assert!(commands.len() >= 12, "{commands:?}");
    for command in &commands {
        let args: Vec<&str> = command.iter().map(String::as_str).collect();
        let help = help_of(&args);
        let items = items(&help);
        let usage = help.lines().find(|l| l.starts_with("Usage:")).unwrap_or("");
        let required: Vec<&str> = usage.split_whitespace().filter(|w| w.starts_with("--")).collect();
        assert!(
            items.iter().any(|i| i.spec.starts_with("-h")),
            "{command:?}: no options parsed:\n{help}"
        );
        for item in &items {
            // a switch has no value; a required option or argument has no default
            let flag = item
                .spec
                .split([' ', '='])
                .find(|w| w.starts_with("--"))
                .unwrap_or("");
            let takes_value =
                item.spec.contains('<') && item.spec.starts_with('-') && !required.contains(&flag);
            let optional_argument = item.spec.starts_with('[');
            if (takes_value || optional_argument) && !item.text.contains("[default: ") {
                panic!("{command:?}: `{}` shows no default: {}", item.spec, item.text);
            }
        }
        let examples = help_examples(&help);
        assert!(
            !examples.is_empty(),
            "{command:?}: no example in its help:\n{help}"
        );
        let own = command.join(" ");
        assert!(
            examples.iter().any(|e| e.starts_with(&own)),
            "{command:?}: no example of `wildtwin {own}` itself: {examples:?}"
        );
    }
}

#[test]
fn the_renamed_flags_keep_their_old_names_hidden() {
    let help = help_of(&["simulate"]);
    for old in [
        "--dt <",
        "--at <",
        "--window <",
        "--rail <",
        "--tie <",
        "--gauge <",
    ] {
        assert!(!help.contains(old), "`{old}` is shown: {help}");
    }
    for new in [
        "--dt-s <",
        "--at-m <",
        "--window-ties <",
        "--rail-defect <",
        "--record-tie <",
        "--record-shear-at-m <",
    ] {
        assert!(help.contains(new), "`{new}` is not shown: {help}");
    }
    let dir = workspace("aliases");
    let old = run_in(
        &dir,
        "simulate --preset br-haversine --dt 5e-5 --tie 10 --gauge 8.2 --window 15 --rail dip:6:100:1 --json --duration-s 0.02",
    );
    let new = run_in(
        &dir,
        "simulate --preset br-haversine --dt-s 5e-5 --record-tie 10 --record-shear-at-m 8.2 --window-ties 15 \
         --rail-defect dip:6:100:1 --json --duration-s 0.02",
    );
    let wheels = |out: &str| serde_json::from_str::<serde_json::Value>(out).unwrap()["wheels"].clone();
    assert_eq!(wheels(&old), wheels(&new), "the old names mean the new ones");
}

/// A folder with copies of the inputs the examples name (sites, consists,
/// sweeps, the detector's configuration, measurements), so that they run as a user's
/// would in a clone, writing beside them.
fn workspace(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wildtwin-examples-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for folder in ["sites", "consists", "sweeps", "detector/config", "measurements"] {
        copy_tree(&Path::new(MANIFEST).join(folder), &dir.join(folder));
    }
    dir
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// An example made short enough for a test, changing nothing of what it
/// shows: a simulation without a length runs 0.1 s (the main job's 1.2 s
/// is run whole by `tests/recording.rs`), a sweep run does one run of its
/// shard.
fn shortened(example: &str) -> String {
    let words: Vec<&str> = example.split_whitespace().collect();
    let has = |flag: &str| words.contains(&flag);
    let mut out = example.to_string();
    if words[0] == "simulate" && !has("--duration-s") && !has("--distance-m") {
        out.push_str(" --duration-s 0.1");
    }
    if words.starts_with(&["sweep", "run"]) && !has("--limit") {
        out.push_str(" --limit 1");
    }
    out
}

/// Run `wildtwin ARGS` (split on spaces; `> FILE` at the end sends stdout
/// there, as the shell would) in `dir`; its stdout.
fn run_in(dir: &Path, command: &str) -> String {
    let (args, redirect) = match command.split_once(" > ") {
        Some((a, file)) => (a, Some(file.trim())),
        None => (command, None),
    };
    let o = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args(args.split_whitespace())
        .current_dir(dir)
        .output()
        .expect("the binary runs");
    if let Some(file) = redirect {
        std::fs::write(dir.join(file), &o.stdout).unwrap();
    }
    assert!(
        o.status.success(),
        "`wildtwin {command}` failed ({}): {}{}",
        o.status,
        text(&o.stdout),
        text(&o.stderr)
    );
    text(&o.stdout)
}

/// Whether this build can run `example` (`export-rrd` needs the `rerun`
/// feature; `tests/rerun_export.rs` runs it there).
fn runnable(example: &str) -> bool {
    cfg!(feature = "rerun") || !example.starts_with("export-rrd")
}

#[test]
fn every_help_example_runs() {
    let dir = workspace("help");
    let mut commands = subcommands();
    // the simulations first: later examples read their recordings
    commands.sort_by_key(|c| c[0] != "simulate");
    let mut ran = 0;
    for command in &commands {
        let args: Vec<&str> = command.iter().map(String::as_str).collect();
        for example in help_examples(&help_of(&args)).iter().filter(|e| runnable(e)) {
            run_in(&dir, &shortened(example));
            ran += 1;
        }
    }
    assert!(ran >= 30, "{ran} examples ran");
}

/// The `wildtwin` command lines of the README's shell blocks, in order,
/// continuation lines joined, comments dropped.
fn readme_examples() -> Vec<String> {
    let readme = std::fs::read_to_string(Path::new(MANIFEST).join("README.md")).unwrap();
    let mut out = Vec::new();
    let mut in_shell = false;
    let mut pending = String::new();
    for line in readme.lines() {
        if line.starts_with("```") {
            in_shell = line == "```sh";
            continue;
        }
        if !in_shell {
            continue;
        }
        let line = without_comment(line);
        let (line, continues) = match line.strip_suffix('\\') {
            Some(l) => (l.trim(), true),
            None => (line, false),
        };
        if !pending.is_empty() {
            pending.push(' ');
        }
        pending.push_str(line);
        if !continues {
            if let Some(example) = pending.strip_prefix("wildtwin ") {
                out.push(example.to_string());
            }
            pending.clear();
        }
    }
    out
}

#[test]
fn every_readme_example_runs() {
    let dir = workspace("readme");
    let examples = readme_examples();
    assert!(examples.len() >= 25, "{examples:?}");
    for example in examples.iter().filter(|e| runnable(e)) {
        run_in(&dir, &shortened(example));
    }
}
