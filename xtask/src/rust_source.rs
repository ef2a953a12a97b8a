//! Just enough of Rust's lexical structure for the tidy checks on the CLI's size: the code
//! of a source file with comments and literals blanked (lines kept), the lines outside
//! `#[cfg(test)]` items, and the length of every function.

/// The source with the contents of comments, string literals and character literals
/// replaced by spaces, newlines kept, so that braces and keywords left are code.
pub fn code_only(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |ch: char| if ch == '\n' { '\n' } else { ' ' };
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0usize;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
        } else if c[i] == 'r' && matches!(next, Some('#') | Some('"')) && !ident_before(&c, i) {
            // A raw string r"…", r#"…"#: ends at a quote followed by as many #.
            let mut j = i + 1;
            let mut hashes = 0;
            while c.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if c.get(j) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            out.push('"');
            for _ in i + 1..=j {
                out.push(' ');
            }
            i = j + 1;
            while i < c.len() {
                if c[i] == '"' && (0..hashes).all(|k| c.get(i + 1 + k) == Some(&'#')) {
                    out.push('"');
                    i += 1 + hashes;
                    out.extend(std::iter::repeat_n(' ', hashes));
                    break;
                }
                out.push(blank(c[i]));
                i += 1;
            }
        } else if c[i] == '"' {
            out.push('"');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < c.len() {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
            out.push('"');
            i += 1;
        } else if c[i] == '\'' {
            // A character literal ('x', '\n', '\u{..}') or a lifetime ('a).
            let literal_end = if next == Some('\\') {
                (i + 2..c.len()).find(|&j| c[j] == '\'')
            } else if c.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match literal_end {
                Some(end) => {
                    out.push('\'');
                    out.extend(std::iter::repeat_n(' ', end - i - 1));
                    out.push('\'');
                    i = end + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// Whether the character before `i` continues an identifier (so `r` at `i` is not a
/// raw-string prefix but the end of a name such as `for`).
fn ident_before(c: &[char], i: usize) -> bool {
    i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_')
}

/// The line index (0-based) of the brace that closes the one opened at `(line, col)`
/// of `code` (lines of [`code_only`]'s output).
fn closing_line(code: &[&str], line: usize, col: usize) -> usize {
    let mut depth = 0i64;
    for (l, text) in code.iter().enumerate().skip(line) {
        let from = if l == line { col } else { 0 };
        for ch in text[from..].chars() {
            match ch {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        return l;
                    }
                }
                _ => {}
            }
        }
    }
    code.len().saturating_sub(1)
}

/// The number of lines outside `#[cfg(test)]` items (a test module or function: the
/// attribute's line to the item's closing brace).
pub fn non_test_lines(text: &str) -> usize {
    let code = code_only(text);
    let lines: Vec<&str> = code.lines().collect();
    let mut count = 0;
    let mut l = 0;
    while l < lines.len() {
        if lines[l].trim() == "#[cfg(test)]" {
            // Skip to the item's opening brace, then to its closing one.
            let open = (l..lines.len()).find_map(|k| lines[k].find('{').map(|c| (k, c)));
            match open {
                Some((k, c)) => l = closing_line(&lines, k, c) + 1,
                None => l = lines.len(),
            }
            continue;
        }
        count += 1;
        l += 1;
    }
    count
}

/// Every function with a body: its name, its first line (1-based) and its length in lines
/// from the `fn` line to the closing brace.
pub fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let code = code_only(text);
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (l, line) in lines.iter().enumerate() {
        let mut search = 0;
        while let Some(at) = line[search..].find("fn ") {
            let at = search + at;
            search = at + 3;
            let starts_word = at == 0 || !ident_before(&line.chars().collect::<Vec<_>>(), at);
            let name: String = line[at + 3..]
                .chars()
                .take_while(|ch| ch.is_alphanumeric() || *ch == '_')
                .collect();
            if !starts_word || name.is_empty() {
                continue;
            }
            // The body opens at the first `{` after the signature, unless a `;` (a
            // declaration without a body) comes first.
            let mut body = None;
            'find: for (k, text) in lines.iter().enumerate().skip(l) {
                let from = if k == l { at } else { 0 };
                for (c, ch) in text[from..].char_indices() {
                    match ch {
                        '{' => {
                            body = Some((k, from + c));
                            break 'find;
                        }
                        ';' => break 'find,
                        _ => {}
                    }
                }
            }
            if let Some((k, c)) = body {
                let end = closing_line(&lines, k, c);
                out.push((name, l + 1, end - l + 1));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comments_and_literals_are_blanked_and_lines_kept() {
        let src = "let a = \"{ // }\"; // {\nlet b = '{'; /* { */ let c: &'a str = r#\"}\"#;\n";
        let code = code_only(src);
        assert_eq!(code.lines().count(), 2);
        assert!(!code.contains('{') && !code.contains('}'), "{code}");
        assert!(code.contains("let c: &'a str"));
    }

    #[test]
    fn function_lengths_count_from_fn_to_the_closing_brace() {
        let src = "fn a() {\n    let s = \"}\";\n}\n\nfn b(x: u8) -> u8 { x }\ntrait T { fn c(&self); }\n";
        let f = functions(src);
        assert_eq!(
            f,
            vec![("a".to_string(), 1, 3), ("b".to_string(), 5, 1)],
            "{f:?}"
        );
    }

    #[test]
    fn test_items_are_not_counted() {
        let src = "fn a() {}\n#[cfg(test)]\nmod tests {\n    #[test]\n    fn t() { let x = \"}\"; }\n}\nfn b() {}\n";
        assert_eq!(non_test_lines(src), 2);
    }
}
