//! The documentation a user reads holds: the README stays short and links every page, every
//! link and anchor in README.md and docs/ leads somewhere, every pointer from the code into
//! docs/ finds its heading, every flag `--help` offers is on docs/cli.md, and the command with no
//! display says so in a line instead of panicking.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
#[cfg(feature = "render")]
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn doc_pages() -> Vec<PathBuf> {
    let mut pages: Vec<PathBuf> = std::fs::read_dir(Path::new(ROOT).join("docs"))
        .expect("docs/ exists")
        .map(|e| e.expect("readable").path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    pages.sort();
    pages
}

/// GitHub's anchor of a heading: lower case, punctuation but `-` and `_` dropped, spaces as `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The lines of `markdown` outside its fenced code blocks.
fn prose_lines(markdown: &str) -> impl Iterator<Item = &str> {
    let mut in_code = false;
    markdown.lines().filter(move |line| {
        if line.starts_with("```") {
            in_code = !in_code;
            return false;
        }
        !in_code
    })
}

fn anchors(markdown: &str) -> BTreeSet<String> {
    prose_lines(markdown)
        .filter(|l| l.starts_with('#'))
        .map(|l| slug(l.trim_start_matches('#')))
        .collect()
}

/// The targets of the Markdown links `[text](target)` outside code blocks.
fn links(markdown: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in prose_lines(markdown) {
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            out.push(after[..end].to_string());
            rest = &after[end..];
        }
    }
    out
}

/// Every relative link of `file` names a file that exists and, with `#anchor`, a heading in it.
fn check_links(file: &Path) -> Vec<String> {
    let text = read(file);
    let dir = file.parent().expect("a folder");
    let mut broken = Vec::new();
    for target in links(&text) {
        if target.starts_with("http://") || target.starts_with("https://") {
            continue;
        }
        let (path, anchor) = match target.split_once('#') {
            Some((p, a)) => (p, Some(a)),
            None => (target.as_str(), None),
        };
        let linked = if path.is_empty() {
            file.to_path_buf()
        } else {
            dir.join(path)
        };
        if !linked.exists() {
            broken.push(format!("{}: {target}: no such file", file.display()));
            continue;
        }
        if let Some(anchor) = anchor
            && !anchors(&read(&linked)).contains(anchor)
        {
            broken.push(format!("{}: {target}: no such heading", file.display()));
        }
    }
    broken
}

#[test]
fn the_readme_is_short_and_links_every_page() {
    let readme = read(&Path::new(ROOT).join("README.md"));
    assert!(
        readme.lines().count() <= 300,
        "README.md has {} lines",
        readme.lines().count()
    );
    for page in [
        "cli",
        "results",
        "simulation",
        "estimation",
        "vision",
        "lwpr",
        "real-board",
        "file-formats",
        "architecture",
        "tuning",
    ] {
        assert!(
            readme.contains(&format!("](docs/{page}.md")),
            "README.md does not link docs/{page}.md"
        );
    }
    let first_screen: String = readme.lines().take(50).collect::<Vec<_>>().join("\n");
    assert!(
        first_screen.contains("## Play") && first_screen.contains("arrow keys"),
        "the README's first screen does not say how to play"
    );
}

#[test]
fn every_link_in_the_readme_and_docs_leads_somewhere() {
    let mut files = vec![Path::new(ROOT).join("README.md")];
    files.extend(doc_pages());
    let broken: Vec<String> = files.iter().flat_map(|f| check_links(f)).collect();
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn every_pointer_from_the_code_into_docs_finds_its_heading() {
    let mut sources = Vec::new();
    let mut stack = vec![Path::new(ROOT).join("src")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("readable") {
            let path = entry.expect("readable").path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|x| x == "rs") {
                sources.push(path);
            }
        }
    }
    let mut pointers = 0;
    let mut broken = Vec::new();
    for file in sources {
        let text = read(&file);
        let mut rest = text.as_str();
        while let Some(i) = rest.find("docs/") {
            rest = &rest[i + 5..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | '.' | '#'))
                .collect();
            // A pointer made at run time (`docs/cli.md#{anchor}`) is checked by the CLI's test.
            let Some((page, anchor)) = name.split_once(".md#").filter(|(_, a)| !a.is_empty())
            else {
                continue;
            };
            pointers += 1;
            let page_path = Path::new(ROOT).join("docs").join(format!("{page}.md"));
            let anchor = anchor.trim_end_matches('.');
            if !page_path.exists() || !anchors(&read(&page_path)).contains(anchor) {
                broken.push(format!("{}: docs/{page}.md#{anchor}", file.display()));
            }
        }
    }
    assert!(pointers > 20, "only {pointers} pointers into docs/ found");
    assert!(
        broken.is_empty(),
        "pointers to nowhere:\n{}",
        broken.join("\n")
    );
}

/// The long flags a `--help` text offers.
fn flags(help: &str) -> BTreeSet<String> {
    help.split(|c: char| c.is_whitespace() || matches!(c, ',' | '[' | ']' | '=' | '<'))
        .filter(|w| w.starts_with("--") && w.len() > 2)
        .map(|w| {
            w.trim_end_matches(|c: char| !c.is_alphanumeric())
                .to_string()
        })
        // `--levels-dir` is global: the page names it once, at its top.
        .filter(|w| !matches!(w.as_str(), "--help" | "--version" | "--levels-dir"))
        .collect()
}

/// `docs/cli.md`'s section for `command` (from its `## command` heading to the next `## `).
fn cli_section<'a>(cli: &'a str, command: &str) -> &'a str {
    let heading = format!("\n## {command}\n");
    let start = cli
        .find(&heading)
        .unwrap_or_else(|| panic!("docs/cli.md has no section `## {command}`"));
    let body = &cli[start + heading.len()..];
    &body[..body.find("\n## ").unwrap_or(body.len())]
}

fn help(args: &[&str]) -> String {
    let mut all = args.to_vec();
    all.push("--help");
    common::labyrinth_ok(all)
}

#[test]
fn every_flag_of_every_command_is_on_the_cli_page() {
    let cli = read(&Path::new(ROOT).join("docs/cli.md"));
    let top = help(&[]);
    let commands: Vec<String> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect();
    assert!(commands.len() >= 10, "commands: {commands:?}");
    let mut missing = Vec::new();
    for command in &commands {
        let section = cli_section(&cli, command);
        let own = help(&[command]);
        let mut offered = flags(&own);
        // Subcommands of a command (`levels check`, `vision render`, `calibrate camera`).
        for sub in own
            .lines()
            .skip_while(|l| !l.starts_with("Commands:"))
            .skip(1)
            .take_while(|l| l.starts_with("  "))
            .filter_map(|l| l.split_whitespace().next())
            .filter(|s| *s != "help")
        {
            offered.extend(flags(&help(&[command, sub])));
        }
        for flag in offered {
            if !section.contains(&flag) {
                missing.push(format!("{command} {flag}"));
            }
        }
        assert!(
            own.contains(&format!("docs/cli.md#{command}")),
            "`labyrinth {command} --help` does not point to its page"
        );
    }
    assert!(
        missing.is_empty(),
        "flags missing from docs/cli.md:\n{}",
        missing.join("\n")
    );
}

#[cfg(feature = "render")]
#[test]
fn without_a_display_the_game_says_so_in_one_line() {
    for display in [None, Some(":64999")] {
        let mut command = Command::new(env!("CARGO_BIN_EXE_labyrinth"));
        command.current_dir(ROOT).env_remove("WAYLAND_DISPLAY");
        match display {
            Some(d) => command.env("DISPLAY", d),
            None => command.env_remove("DISPLAY"),
        };
        let out = command.output().expect("the binary runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{display:?}: {stderr}");
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{display:?}: {stderr}");
        assert!(
            lines[0].contains("needs a display") && lines[0].contains("labyrinth train"),
            "{display:?}: {stderr}"
        );
    }
}
