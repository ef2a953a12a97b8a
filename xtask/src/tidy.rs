//! Repository checks that run as ordinary tests (`cargo test -p xtask`).

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use crate::root;

    fn crates_on_disk() -> BTreeSet<String> {
        std::fs::read_dir(root().join("crates"))
            .expect("crates/")
            .filter_map(|e| e.ok())
            .filter(|e| e.path().join("Cargo.toml").exists())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn architecture_page_lists_exactly_the_crates_that_exist() {
        let text = std::fs::read_to_string(root().join("docs/architecture.md"))
            .expect("docs/architecture.md");
        // Crates are listed as headings `### crate-name`.
        let listed: BTreeSet<String> = text
            .lines()
            .filter_map(|l| l.strip_prefix("### "))
            .map(|l| l.trim().trim_matches('`').to_string())
            .filter(|l| l.starts_with("fmc"))
            .collect();
        assert_eq!(
            listed,
            crates_on_disk(),
            "docs/architecture.md and crates/ disagree"
        );
    }

    #[test]
    fn workspace_members_are_exactly_the_crates_on_disk() {
        let manifest = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
        let members: BTreeSet<String> = manifest
            .lines()
            .filter_map(|l| l.trim().strip_prefix("\"crates/"))
            .filter_map(|l| l.split('"').next())
            .map(str::to_string)
            .collect();
        assert_eq!(
            members,
            crates_on_disk(),
            "[workspace] members and crates/ disagree"
        );
    }

    #[test]
    fn every_crate_warns_on_missing_docs() {
        for name in crates_on_disk() {
            let dir = root().join("crates").join(&name).join("src");
            let file = ["lib.rs", "main.rs"]
                .iter()
                .map(|f| dir.join(f))
                .find(|p| p.exists())
                .unwrap_or_else(|| panic!("{name} has no lib.rs or main.rs"));
            let text = std::fs::read_to_string(&file).unwrap();
            assert!(
                text.contains("#![warn(missing_docs)]"),
                "{} lacks #![warn(missing_docs)]",
                file.display()
            );
        }
    }

    #[test]
    fn ci_runs_the_readme_test_command() {
        let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
        let ci = std::fs::read_to_string(root().join(".ci/run")).unwrap();
        assert!(
            readme.contains("cargo xtask ci"),
            "README must name the test command"
        );
        assert!(
            ci.contains("cargo xtask ci"),
            ".ci/run must call the README's test command"
        );
    }

    #[test]
    fn libraries_do_not_print() {
        // Libraries log through `tracing`; only the CLI and xtask write to stdout/stderr.
        for name in crates_on_disk() {
            if name == "fmc-cli" {
                continue;
            }
            let src = root().join("crates").join(&name).join("src");
            for entry in walk(&src) {
                let text = std::fs::read_to_string(&entry).unwrap();
                for (i, line) in text.lines().enumerate() {
                    let code = line.split("//").next().unwrap_or("");
                    assert!(
                        !(code.contains("println!") || code.contains("eprintln!")),
                        "{}:{}: libraries must not print",
                        entry.display(),
                        i + 1
                    );
                }
            }
        }
    }

    fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
        let mut out = Vec::new();
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    out.extend(walk(&p));
                } else if p.extension().is_some_and(|x| x == "rs") {
                    out.push(p);
                }
            }
        }
        out
    }
}
