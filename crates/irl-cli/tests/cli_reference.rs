//! The command-line reference, rendered from the clap tree the binary parses with
//! (`irl_cli::cli::Cli`), so that it cannot drift from `irl … --help`.
//!
//! - `docs/reference/cli.md` is committed: the site shows it and a change of a flag's help
//!   shows in review as a change of the page. This test fails when the page differs from the
//!   tree; `IRL_BLESS=1` rewrites it.
//! - The man pages (clap_mangen) are build output, not committed: they are the same text in
//!   roff, and their bytes also change with clap_mangen's releases. Every page is rendered on
//!   every run, so a tree that cannot be rendered fails here; with `IRL_MAN_DIR=DIR` they are
//!   written to DIR (`irl.1`, `irl-learn-gail.1`, …), which is how the site publishes them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::{Arg, Command, CommandFactory};
use irl_cli::cli::Cli;

const PAGE: &str = "docs/reference/cli.md";
const BLESS: &str = "IRL_BLESS=1 cargo test -p irl-cli --test cli_reference";

/// The binary's tree, built (bin names, propagated globals, help flags), without clap's
/// `help` pseudo-verb, which is not part of the interface (`-h`/`--help` are).
fn tree() -> Command {
    let mut cmd = Cli::command().disable_help_subcommand(true);
    cmd.build();
    cmd
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every command of the tree, parents before children, with its depth (`irl` is 0).
fn commands(cmd: &Command, depth: usize, out: &mut Vec<(Command, usize)>) {
    out.push((cmd.clone(), depth));
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()) {
        commands(sub, depth + 1, out);
    }
}

/// `irl learn gail`: the name the user types (clap's bin name after `build`).
fn full_name(cmd: &Command) -> String {
    cmd.get_bin_name().unwrap_or(cmd.get_name()).to_string()
}

/// The section's anchor: `irl-learn-gail` (what other pages link to).
fn anchor(cmd: &Command) -> String {
    full_name(cmd).replace(' ', "-")
}

/// Markdown-escape text outside its code spans (help texts quote flags and keys in
/// backticks, which stay code): emphasis, brackets, HTML and table characters.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    for (i, part) in text.split('`').enumerate() {
        if i > 0 {
            out.push('`');
        }
        if i % 2 == 1 {
            out.push_str(part);
            continue;
        }
        for c in part.chars() {
            match c {
                '\\' | '*' | '_' | '[' | ']' | '{' | '}' | '|' | '#' | '>' => {
                    out.push('\\');
                    out.push(c);
                }
                '<' => out.push_str("&lt;"),
                _ => out.push(c),
            }
        }
    }
    out
}

/// Indent every non-empty line after the first by four spaces: a definition's or list
/// item's continuation.
fn indent(text: &str) -> String {
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        if i > 0 {
            out.push('\n');
            if !line.is_empty() {
                out.push_str("    ");
            }
        }
        out.push_str(line);
    }
    out
}

/// A help text as Markdown paragraphs (clap keeps the doc comment's paragraphs).
fn paragraphs(text: &str) -> String {
    text.trim()
        .split("\n\n")
        .map(|p| escape(p.trim()))
        .collect::<Vec<_>>()
        .join("\n\n")
}

/// `-V, --version` / `--size <SIZE>` / `<ALGO>`, as `--help` shows it.
fn spec(arg: &Arg) -> String {
    match (arg.get_short(), arg.get_long()) {
        (Some(s), Some(_)) => format!("-{s}, {arg}"),
        _ => arg.to_string(),
    }
}

/// One argument as a definition-list item: its long help, possible values, default.
fn argument(arg: &Arg, md: &mut String) {
    let mut term = format!("`{}`", spec(arg));
    if arg.is_required_set() {
        term.push_str(" (required)");
    }
    let help = arg
        .get_long_help()
        .or(arg.get_help())
        .map(|h| h.to_string());
    let mut body = vec![paragraphs(help.as_deref().unwrap_or(""))];
    let takes_values = arg.get_action().takes_values();
    let values: Vec<_> = arg
        .get_possible_values()
        .into_iter()
        .filter(|v| !v.is_hide_set())
        .collect();
    if takes_values && !values.is_empty() && !arg.is_hide_possible_values_set() {
        if values.iter().any(|v| v.get_help().is_some()) {
            let mut list = String::from("Possible values:\n");
            for v in &values {
                let _ = write!(list, "\n- `{}`", v.get_name());
                if let Some(h) = v.get_help() {
                    let _ = write!(list, ": {}", escape(&h.to_string()));
                }
            }
            body.push(list);
        } else {
            let names: Vec<_> = values
                .iter()
                .map(|v| format!("`{}`", v.get_name()))
                .collect();
            body.push(format!("Possible values: {}.", names.join(", ")));
        }
    }
    let defaults = arg.get_default_values();
    if takes_values && !defaults.is_empty() && !arg.is_hide_default_value_set() {
        let d: Vec<_> = defaults
            .iter()
            .map(|d| format!("`{}`", d.to_string_lossy()))
            .collect();
        body.push(format!("Default: {}.", d.join(", ")));
    }
    let body: Vec<_> = body.into_iter().filter(|b| !b.is_empty()).collect();
    let _ = write!(md, "{term}\n:   {}\n\n", indent(&body.join("\n\n")));
}

/// One command's section: heading, description, usage, sub-verbs, arguments, options.
fn section(cmd: &Command, depth: usize, md: &mut String) {
    let level = if depth < 2 { "##" } else { "###" };
    let _ = write!(
        md,
        "{level} `{}` {{ #{} }}\n\n",
        full_name(cmd),
        anchor(cmd)
    );
    if let Some(about) = cmd.get_long_about().or(cmd.get_about()) {
        let _ = write!(md, "{}\n\n", paragraphs(&about.to_string()));
    }
    let usage = cmd.clone().render_usage().to_string();
    let _ = write!(md, "```text\n{}\n```\n\n", usage.trim_end());

    let subs: Vec<_> = cmd.get_subcommands().filter(|s| !s.is_hide_set()).collect();
    if !subs.is_empty() {
        md.push_str("**Commands**\n\n| command | what |\n|---|---|\n");
        for s in &subs {
            let about = s.get_about().map(|a| a.to_string()).unwrap_or_default();
            let _ = writeln!(
                md,
                "| [`{}`](#{}) | {} |",
                full_name(s),
                anchor(s),
                escape(about.trim())
            );
        }
        md.push('\n');
    }

    // The root shows its global flags; a verb names them and links there.
    let own =
        |a: &&Arg| !a.is_hide_set() && a.get_id() != "help" && (depth == 0 || !a.is_global_set());
    let mut args: Vec<&Arg> = cmd.get_arguments().filter(own).collect();
    args.sort_by_key(|a| a.get_display_order());
    let (positional, options): (Vec<&Arg>, Vec<&Arg>) =
        args.into_iter().partition(|a| a.is_positional());
    for (title, group) in [("Arguments", positional), ("Options", options)] {
        if group.is_empty() {
            continue;
        }
        let _ = write!(md, "**{title}**\n\n");
        for a in group {
            argument(a, md);
        }
    }
    if depth > 0 {
        let globals: Vec<_> = cmd
            .get_arguments()
            .filter(|a| a.is_global_set() && !a.is_hide_set())
            .map(|a| format!("`{}`", spec(a)))
            .collect();
        if !globals.is_empty() {
            let _ = write!(
                md,
                "Global options: {} (see [`irl`](#irl)).\n\n",
                globals.join(", ")
            );
        }
    }
}

/// The whole page.
fn markdown(root: &Command) -> String {
    let mut md = String::from(
        "# Command line\n\n\
         <!-- Generated from the clap tree of `irl` by crates/irl-cli/tests/cli_reference.rs;\n\
         do not edit: `IRL_BLESS=1 cargo test -p irl-cli --test cli_reference` rewrites it. -->\n\n\
         Every verb and sub-verb of `irl`, with the text that its `--help` prints (`-h` prints\n\
         a summary). The files the verbs read and write, and their exit\n\
         status, are described in [File formats and verbs](../interfaces.md#7-verbs).\n\n\
         The same text as man pages: `IRL_MAN_DIR=DIR cargo test -p irl-cli --test cli_reference`\n\
         writes `DIR/irl.1`, `DIR/irl-learn-gail.1` and so on, one page per command.\n\n",
    );
    let mut all = Vec::new();
    commands(root, 0, &mut all);
    for (cmd, depth) in &all {
        section(cmd, *depth, &mut md);
    }
    while md.ends_with("\n\n") {
        md.pop();
    }
    md
}

/// Write `bytes` to `path` through a temporary file beside it, renamed into place.
fn write_atomic(path: &Path, bytes: &[u8]) {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).unwrap_or_else(|e| panic!("writing {}: {e}", tmp.display()));
    std::fs::rename(&tmp, path)
        .unwrap_or_else(|e| panic!("renaming {} to {}: {e}", tmp.display(), path.display()));
}

/// The first line where two texts differ, for the failure message.
fn first_difference(old: &str, new: &str) -> String {
    let (mut o, mut n) = (old.lines(), new.lines());
    for i in 1.. {
        match (o.next(), n.next()) {
            (Some(a), Some(b)) if a == b => continue,
            (None, None) => break,
            (a, b) => {
                return format!(
                    "line {i}: the page has {:?}, the tree gives {:?}",
                    a.unwrap_or("(end of file)"),
                    b.unwrap_or("(end of file)")
                );
            }
        }
    }
    "only in line endings".to_string()
}

#[test]
fn cli_md_is_current() {
    let want = markdown(&tree());
    let path = repo_root().join(PAGE);
    if std::env::var_os("IRL_BLESS").is_some_and(|v| v == "1") {
        write_atomic(&path, want.as_bytes());
        return;
    }
    let have = match std::fs::read_to_string(&path) {
        Ok(s) => s,
        Err(e) => panic!("{PAGE}: cannot read it ({e}): run `{BLESS}`"),
    };
    assert!(
        have == want,
        "{PAGE} is stale: run `{BLESS}` (first difference: {})",
        first_difference(&have, &want)
    );
}

/// Each verb and sub-verb has its section, in the page as generated (a guard on the
/// walk itself: a sub-verb the walk missed would leave a hole no diff would show).
#[test]
fn every_command_has_a_section() {
    let root = tree();
    let md = markdown(&root);
    let mut all = Vec::new();
    commands(&root, 0, &mut all);
    assert!(all.len() > 20, "the walk found only {} commands", all.len());
    for (cmd, _) in &all {
        let heading = format!("` {{ #{} }}\n", anchor(cmd));
        assert!(md.contains(&heading), "no section for `{}`", full_name(cmd));
        for a in cmd
            .get_arguments()
            .filter(|a| !a.is_hide_set() && !a.is_global_set())
        {
            if let Some(long) = a.get_long().filter(|l| *l != "help") {
                let entry = |end: char| md.contains(&format!("--{long}{end}"));
                assert!(
                    entry('`') || entry(' '),
                    "`{}`: no entry for --{long}",
                    full_name(cmd)
                );
            }
        }
    }
}

#[test]
fn man_pages_render() {
    let mut all = Vec::new();
    commands(&tree(), 0, &mut all);
    let dir = std::env::var_os("IRL_MAN_DIR").map(PathBuf::from);
    if let Some(d) = &dir {
        std::fs::create_dir_all(d).unwrap_or_else(|e| panic!("IRL_MAN_DIR {}: {e}", d.display()));
    }
    for (cmd, _) in all {
        let name = full_name(&cmd);
        let man = clap_mangen::Man::new(cmd);
        let mut roff = Vec::new();
        man.render(&mut roff)
            .unwrap_or_else(|e| panic!("man page of `{name}`: {e}"));
        let text = String::from_utf8(roff).unwrap_or_else(|e| panic!("man page of `{name}`: {e}"));
        assert!(
            text.contains(".SH NAME") && text.contains(".SH SYNOPSIS"),
            "man page of `{name}`: no NAME or SYNOPSIS section"
        );
        if let Some(d) = &dir {
            write_atomic(&d.join(man.get_filename()), text.as_bytes());
        }
    }
}
