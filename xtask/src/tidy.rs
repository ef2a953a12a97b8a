//! Repository checks that run as ordinary tests (`cargo test -p xtask`).

#[cfg(test)]
mod tests {
    use std::collections::{BTreeMap, BTreeSet};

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

    /// The `fmc` CLI parses arguments and prints: the behaviour of every command lives in
    /// the libraries (so a Rust or Python user of them gets it too). Its size and the
    /// length of its functions are the measure that holds it there.
    #[test]
    fn the_cli_only_parses_and_prints() {
        const MAX_LINES: usize = 4_000;
        const MAX_FUNCTION_LINES: usize = 80;
        let src = root().join("crates/fmc-cli/src");
        let mut total = 0;
        let mut long = Vec::new();
        for file in walk(&src) {
            let text = std::fs::read_to_string(&file).unwrap();
            total += crate::rust_source::non_test_lines(&text);
            for (name, line, len) in crate::rust_source::functions(&text) {
                if len > MAX_FUNCTION_LINES {
                    let shown = file.strip_prefix(root()).unwrap_or(&file).display();
                    long.push(format!("{shown}:{line}: fn {name} is {len} lines"));
                }
            }
        }
        assert!(
            total < MAX_LINES,
            "crates/fmc-cli/src holds {total} lines outside tests (at most {MAX_LINES}): move behaviour into the libraries"
        );
        assert!(
            long.is_empty(),
            "CLI functions over {MAX_FUNCTION_LINES} lines:\n  {}",
            long.join("\n  ")
        );
    }

    /// One row of the table of allowed dependency edges in docs/architecture.md.
    struct Allowed {
        /// Index of the crate's layer, from the bottom.
        layer: usize,
        /// The crates it may name in `[dependencies]`.
        deps: BTreeSet<String>,
    }

    /// Reads the section "Allowed dependencies" of docs/architecture.md: a markdown table
    /// `| crate | layer | may depend on |`, layers in the order they first appear (from
    /// the bottom), `*` for every crate of a lower layer except fmc-testkit.
    fn allowed_edges() -> BTreeMap<String, Allowed> {
        let text = std::fs::read_to_string(root().join("docs/architecture.md"))
            .expect("docs/architecture.md");
        let section = text
            .split("\n## ")
            .find(|s| s.starts_with("Allowed dependencies"))
            .expect("docs/architecture.md has no section `## Allowed dependencies`");
        let cells = |line: &str| -> Vec<String> {
            line.trim()
                .trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        };
        let name = |c: &str| c.trim().trim_matches('`').to_string();
        let mut layers: Vec<String> = Vec::new();
        let mut rows: Vec<(String, usize, Vec<String>)> = Vec::new();
        for line in section.lines().filter(|l| l.trim_start().starts_with('|')) {
            let c = cells(line);
            if c.len() != 3 || c[0] == "crate" || c[0].starts_with("---") {
                continue;
            }
            let layer = match layers.iter().position(|l| *l == c[1]) {
                Some(i) => i,
                None => {
                    layers.push(c[1].clone());
                    layers.len() - 1
                }
            };
            let deps = c[2]
                .split(',')
                .map(name)
                .filter(|d| !d.is_empty() && d != "—")
                .collect();
            rows.push((name(&c[0]), layer, deps));
        }
        assert!(
            !rows.is_empty(),
            "the table of allowed dependencies is empty"
        );
        let mut out = BTreeMap::new();
        for (krate, layer, deps) in &rows {
            let mut set = BTreeSet::new();
            for d in deps.iter().filter(|d| !d.starts_with("not ")) {
                if d == "*" {
                    set.extend(
                        rows.iter()
                            .filter(|(k, l, _)| *l < *layer && k != "fmc-testkit")
                            .map(|(k, _, _)| k.clone()),
                    );
                } else {
                    set.insert(d.clone());
                }
            }
            // `not X` takes a crate out of what the row's `*` allowed.
            for d in deps.iter().filter_map(|d| d.strip_prefix("not ")) {
                set.remove(&name(d));
            }
            out.insert(
                krate.clone(),
                Allowed {
                    layer: *layer,
                    deps: set,
                },
            );
        }
        out
    }

    /// The fmc crates a manifest names, per kind (`dependencies`, `dev-dependencies`,
    /// `build-dependencies`, each also under `[target.*]`), by package name.
    fn fmc_dependencies(manifest: &toml::Table) -> Vec<(&'static str, String)> {
        const KINDS: [&str; 3] = ["dependencies", "dev-dependencies", "build-dependencies"];
        let mut scopes = vec![manifest];
        if let Some(targets) = manifest.get("target").and_then(toml::Value::as_table) {
            scopes.extend(targets.values().filter_map(toml::Value::as_table));
        }
        let tables = scopes.into_iter().flat_map(|t| {
            KINDS
                .iter()
                .filter_map(move |k| Some((*k, t.get(*k).and_then(toml::Value::as_table)?)))
        });
        let mut out = Vec::new();
        for (kind, deps) in tables {
            for (key, value) in deps {
                let package = value
                    .get("package")
                    .and_then(toml::Value::as_str)
                    .unwrap_or(key);
                if package.starts_with("fmc-") || package == "xtask" {
                    out.push((kind, package.to_string()));
                }
            }
        }
        out
    }

    #[test]
    fn dependencies_follow_the_table_of_allowed_edges() {
        let allowed = allowed_edges();
        let mut manifests: Vec<(String, std::path::PathBuf)> = crates_on_disk()
            .into_iter()
            .map(|c| {
                let p = root().join("crates").join(&c).join("Cargo.toml");
                (c, p)
            })
            .collect();
        manifests.push(("xtask".into(), root().join("xtask/Cargo.toml")));
        let mut failures = Vec::new();
        for (krate, path) in &manifests {
            let Some(row) = allowed.get(krate) else {
                failures.push(format!(
                    "{krate}: no row in the table of allowed dependencies"
                ));
                continue;
            };
            let text = std::fs::read_to_string(path).expect("Cargo.toml");
            let manifest: toml::Table = text
                .parse()
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            for (kind, dep) in fmc_dependencies(&manifest) {
                let lower = allowed.get(&dep).is_some_and(|d| d.layer < row.layer);
                let ok = match kind {
                    "dev-dependencies" => row.deps.contains(&dep) || dep == "fmc-testkit" || lower,
                    _ => row.deps.contains(&dep),
                };
                if !ok {
                    failures.push(format!("{krate}: [{kind}] {krate} -> {dep} is not allowed"));
                }
            }
        }
        for krate in allowed.keys() {
            if !manifests.iter().any(|(k, _)| k == krate) {
                failures.push(format!("{krate}: in the table but not a crate"));
            }
        }
        assert!(
            failures.is_empty(),
            "dependency edges that docs/architecture.md (Allowed dependencies) does not allow:\n  {}",
            failures.join("\n  ")
        );
    }

    #[test]
    fn the_table_of_allowed_edges_reads_layers_and_wildcards() {
        let allowed = allowed_edges();
        let sim = &allowed["fmc-sim"];
        assert!(!sim.deps.contains("fmc-control") && !sim.deps.contains("fmc-task"));
        let cli = &allowed["fmc-cli"];
        assert!(cli.deps.contains("fmc-repro") && cli.deps.contains("fmc-math"));
        assert!(!cli.deps.contains("fmc-control") && !cli.deps.contains("fmc-sim"));
        assert!(!cli.deps.contains("fmc-testkit"));
        assert!(allowed["fmc-math"].deps.is_empty());
        assert!(allowed["fmc-math"].layer < allowed["fmc-sim"].layer);
        assert!(allowed["fmc-repro"].deps.contains("fmc-cell"));
        assert!(!allowed["fmc-cell"].deps.contains("fmc-repro"));
    }

    #[test]
    fn manifests_name_their_fmc_dependencies_in_every_section() {
        let manifest: toml::Table = r#"
            [dependencies]
            fmc-math.workspace = true
            serde = "1"
            bus = { package = "fmc-can", path = "../fmc-can" }
            [dev-dependencies]
            fmc-testkit.workspace = true
            [target.'cfg(target_os = "linux")'.dependencies]
            fmc-devices = { workspace = true }
        "#
        .parse()
        .unwrap();
        let mut deps = fmc_dependencies(&manifest);
        deps.sort();
        assert_eq!(
            deps,
            [
                ("dependencies", "fmc-can".to_string()),
                ("dependencies", "fmc-devices".to_string()),
                ("dependencies", "fmc-math".to_string()),
                ("dev-dependencies", "fmc-testkit".to_string()),
            ]
        );
    }

    /// The packages of the hardware-only `fmc` (`-p fmc-cli --no-default-features
    /// --features hardware`, normal dependencies, as cargo resolves them for that package
    /// alone) with each one's enabled features.
    fn hardware_build_packages() -> BTreeMap<String, BTreeSet<String>> {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
        let out = std::process::Command::new(cargo)
            .current_dir(root())
            .args([
                "tree",
                "-p",
                "fmc-cli",
                "--no-default-features",
                "--features",
                "hardware",
                "-e",
                "normal",
                "--prefix",
                "none",
                "-f",
                "{p} [{f}]",
            ])
            .output()
            .expect("running cargo tree");
        assert!(
            out.status.success(),
            "cargo tree failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut packages: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let (Some(name), Some(features)) = (
                line.split_whitespace().next(),
                line.rsplit_once('[').and_then(|(_, f)| f.split_once(']')),
            ) else {
                continue;
            };
            packages.entry(name.to_string()).or_default().extend(
                features
                    .0
                    .split(',')
                    .filter(|f| !f.is_empty())
                    .map(str::to_string),
            );
        }
        packages
    }

    /// docs/architecture.md, "Features": a hardware build compiles no simulator.
    #[test]
    fn the_hardware_build_compiles_no_simulator() {
        let packages = hardware_build_packages();
        assert!(
            packages.contains_key("fmc-cli") && packages.contains_key("fmc-cell"),
            "the hardware build's graph lists fmc-cli and fmc-cell: {packages:?}"
        );
        for sim in ["fmc-sim", "fmc-repro", "fmc-fma"] {
            assert!(
                !packages.contains_key(sim),
                "the hardware build of fmc-cli depends on {sim}"
            );
        }
        for device in ["fmc-powercube", "fmc-ati", "fmc-cell"] {
            let features = packages.get(device);
            assert!(
                features.is_some_and(|f| !f.contains("sim")),
                "the hardware build of fmc-cli has {device} with features {features:?}"
            );
        }
        // The hardware backend's real bus is there.
        assert!(
            packages["fmc-powercube"].contains("socketcan"),
            "the hardware build has no SocketCAN backend"
        );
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
