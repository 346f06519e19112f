//! Text: the statement runs printed by the scheduler, spliced into the formatted skeleton of a
//! module ([`Splices`]) and wrapped at 100 columns the way prettyplease breaks binary expressions.

use proc_macro2::TokenStream;
use quote::quote;

use crate::GenError;

/// Lexes an expression printed by the scheduler (the skeleton is parsed once, by syn, before
/// formatting).
pub(super) fn parse_expr(s: &str) -> Result<TokenStream, GenError> {
    s.parse()
        .map_err(|e| GenError::Internal(format!("unlexable expression `{s}`: {e}")))
}

/// Lexes a run of outputs.
pub(super) fn parse_all(v: &[String]) -> Result<Vec<TokenStream>, GenError> {
    v.iter().map(|s| parse_expr(s)).collect()
}

/// Statement runs printed as text, stood in for in the token skeleton by
/// `__quadcable_splice!(k);` and put back after formatting ([`Splices::apply`]).
#[derive(Default)]
pub(super) struct Splices(Vec<Vec<String>>);

/// The widest line the splicer aims for (rustfmt's default `max_width`).
const MARGIN: usize = 100;

impl Splices {
    /// Stores `lines` and returns the marker statement that stands for them.
    pub fn marker(&mut self, lines: Vec<String>) -> TokenStream {
        let k = proc_macro2::Literal::usize_unsuffixed(self.0.len());
        self.0.push(lines);
        quote! { __quadcable_splice!(#k); }
    }

    /// Replaces every marker line of the formatted `source` by its statements, at the marker's
    /// indentation.
    pub fn apply(&self, source: &str) -> Result<String, GenError> {
        let mut out = String::with_capacity(
            source.len() + self.0.iter().flatten().map(|l| l.len() + 12).sum::<usize>(),
        );
        let mut used = vec![false; self.0.len()];
        for line in source.lines() {
            let trimmed = line.trim_start();
            let index = trimmed
                .strip_prefix("__quadcable_splice!(")
                .and_then(|r| r.strip_suffix(");"))
                .map(|k| k.parse::<usize>());
            match index {
                Some(Ok(k)) if k < self.0.len() && !used[k] => {
                    used[k] = true;
                    let indent = line.len() - trimmed.len();
                    for stmt in &self.0[k] {
                        push_wrapped(&mut out, indent, stmt);
                    }
                }
                Some(_) => {
                    return Err(GenError::Internal(format!("bad splice marker `{trimmed}`")));
                }
                None => {
                    out.push_str(line);
                    out.push('\n');
                }
            }
        }
        if let Some(k) = used.iter().position(|u| !u) {
            return Err(GenError::Internal(format!("splice {k} lost in formatting")));
        }
        Ok(out)
    }
}

/// Byte offsets of the binary operators (` + `, ` - `, ` * `, ` / `) outside any bracket in `e`,
/// with their precedence (1 additive, 2 multiplicative).
fn top_level_ops(e: &str) -> Vec<(usize, u8)> {
    let b = e.as_bytes();
    let mut depth = 0i32;
    let mut ops = Vec::new();
    for i in 0..b.len() {
        match b[i] {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth -= 1,
            b'+' | b'-' | b'*' | b'/'
                if depth == 0 && i > 0 && b[i - 1] == b' ' && b.get(i + 1) == Some(&b' ') =>
            {
                ops.push((i, if matches!(b[i], b'+' | b'-') { 1 } else { 2 }));
            }
            _ => {}
        }
    }
    ops
}

/// Appends the statement `stmt` (`head = expr;`) at `indent`, broken before top-level operators
/// of the lowest precedence present when it is wider than [`MARGIN`] (continuation lines indented
/// four more), the way prettyplease breaks binary expressions.
fn push_wrapped(out: &mut String, indent: usize, stmt: &str) {
    if indent + stmt.len() <= MARGIN {
        return push_line(out, indent, &[stmt]);
    }
    match stmt.find(" = ") {
        Some(eq) => {
            let expr = stmt[eq + 3..].strip_suffix(';').unwrap_or(&stmt[eq + 3..]);
            wrap_expr(out, indent, &stmt[..eq + 3], expr, ";");
        }
        _ => push_line(out, indent, &[stmt]),
    }
}

/// Appends the concatenation of `parts` as one line at `indent`.
fn push_line(out: &mut String, indent: usize, parts: &[&str]) {
    out.extend(std::iter::repeat_n(' ', indent));
    for p in parts {
        out.push_str(p);
    }
    out.push('\n');
}

/// Appends `head expr tail`, `expr` broken as [`push_wrapped`] describes; a top-level
/// `if c >= 0.0 { a } else { b }` (the only bracketed form the scheduler prints) becomes a block.
fn wrap_expr(out: &mut String, indent: usize, head: &str, expr: &str, tail: &str) {
    if indent + head.len() + expr.len() + tail.len() <= MARGIN {
        return push_line(out, indent, &[head, expr, tail]);
    }
    if let Some(rest) = expr.strip_prefix("if ") {
        if let (Some(open), Some(mid)) = (rest.find(" { "), rest.find(" } else { ")) {
            let (cond, a) = (&rest[..open], &rest[open + 3..mid]);
            let b = rest[mid + 10..]
                .strip_suffix(" }")
                .unwrap_or(&rest[mid + 10..]);
            push_line(out, indent, &[head, "if ", cond, " {"]);
            wrap_expr(out, indent + 4, "", a, "");
            push_line(out, indent, &["} else {"]);
            wrap_expr(out, indent + 4, "", b, "");
            return push_line(out, indent, &["}", tail]);
        }
    }
    let ops = top_level_ops(expr);
    let Some(low) = ops.iter().map(|&(_, p)| p).min() else {
        return push_line(out, indent, &[head, expr, tail]);
    };
    let mut pieces = Vec::new();
    let mut start = 0;
    for &(at, p) in &ops {
        if p == low {
            pieces.push(&expr[start..at - 1]);
            start = at;
        }
    }
    pieces.push(&expr[start..]);
    // Greedy fill: the first line holds `head` and as many pieces as fit, then the rest.
    let mut line = head.to_string();
    let mut line_indent = indent;
    for (i, piece) in pieces.iter().enumerate() {
        let sep = if i == 0 { "" } else { " " };
        if i > 0 && line_indent + line.len() + 1 + piece.len() > MARGIN {
            push_line(out, line_indent, &[&line]);
            line_indent = indent + 4;
            line = piece.to_string();
        } else {
            line.push_str(sep);
            line.push_str(piece);
        }
    }
    push_line(out, line_indent, &[&line, tail]);
}

/// `\r\n` and `\r` as `\n`, and exactly one newline at the end.
pub(crate) fn normalize_newlines(text: &str) -> String {
    let mut out = text.replace("\r\n", "\n").replace('\r', "\n");
    out.truncate(out.trim_end_matches('\n').len());
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn squeeze(s: &str) -> String {
        s.split_whitespace().collect::<Vec<_>>().join(" ")
    }

    /// Wrapping changes only whitespace, keeps to the margin where an operator allows it, and
    /// breaks before operators of the lowest precedence.
    #[test]
    fn wrapping_keeps_the_statement_and_the_margin() {
        let long_sum = format!(
            "let t1: f64 = {};",
            (0..12)
                .map(|i| format!("s.q[{i}][0] * k[{i}]"))
                .collect::<Vec<_>>()
                .join(" + ")
        );
        let product = format!(
            "out.a[3][4] = t7 * ({}) * t9;",
            "a + b ".repeat(30).trim_end()
        );
        let select = format!(
            "let t2: f64 = if s.q[2][2] >= 0.0 {{ {} }} else {{ 1.0 - t5 }};",
            "t3 * t4 - ".repeat(12) + "t6"
        );
        for stmt in [
            long_sum.as_str(),
            &product,
            &select,
            "let t3: f64 = t1 * t2;",
        ] {
            let mut out = String::new();
            push_wrapped(&mut out, 8, stmt);
            assert_eq!(squeeze(&out), squeeze(stmt), "{out}");
            if stmt != product {
                assert!(out.lines().all(|l| l.len() <= MARGIN), "{out}");
            }
            assert!(out.lines().all(|l| l.starts_with("        ")), "{out}");
        }
        let mut out = String::new();
        push_wrapped(&mut out, 8, &long_sum);
        assert!(out
            .lines()
            .skip(1)
            .all(|l| l.trim_start().starts_with("+ ")));
        let mut out = String::new();
        push_wrapped(&mut out, 8, &select);
        assert!(out.lines().any(|l| l.trim() == "} else {"), "{out}");
    }

    #[test]
    fn top_level_operators_skip_brackets_and_unary_minus() {
        let ops = top_level_ops("-a * (b + c) - f(d - e) / -g[1 + 2]");
        assert_eq!(ops, vec![(3, 2), (13, 1), (24, 2)]);
    }

    /// Every marker comes back exactly once, at the marker's indentation.
    #[test]
    fn splices_return_at_their_markers() {
        let mut sp = Splices::default();
        let a = sp.marker(vec!["let a: f64 = 1.0;".into()]);
        let b = sp.marker(vec!["let b: f64 = a;".into(), "out.x = b;".into()]);
        let file: syn::File = syn::parse2(quote! { fn f() { #a if true { #b } } }).unwrap();
        let text = sp.apply(&prettyplease::unparse(&file)).unwrap();
        assert!(text.contains("\n    let a: f64 = 1.0;\n"), "{text}");
        assert!(
            text.contains("\n        let b: f64 = a;\n        out.x = b;\n"),
            "{text}"
        );
        assert!(!text.contains("__quadcable_splice"));
        let mut lost = Splices::default();
        let _ = lost.marker(vec!["x;".into()]);
        assert!(lost.apply("fn f() {}\n").is_err());
    }

    #[test]
    fn newlines_become_one_kind_and_one_at_the_end() {
        assert_eq!(normalize_newlines("a\r\nb\rc\n\n\n"), "a\nb\nc\n");
        assert_eq!(normalize_newlines("a"), "a\n");
    }
}
