//! The layout pass: comments, bracket newlines and statement boundaries.
//!
//! The language's lexical rules say a newline ends a statement except inside `( )`, `[ ]` or
//! `{ }`, and that inside `( )` and `[ ]` a newline is plain whitespace. A PEG cannot switch
//! its whitespace by context, so this pass does it: it returns a copy of the source of the
//! same byte length where comments are blanked and bracket newlines are spaces, and the byte
//! ranges of the statements. Keeping the length keeps every span exact. Cutting the file into
//! statements here is also what lets the parser report several syntax errors in one run.

use super::ast::Span;
use super::error::SyntaxError;

// Deeper bracket nesting than this is refused before the parser sees it, so a file of
// `((((...` is a clean error instead of a stack overflow.
pub use crate::limits::MAX_NESTING;

pub struct Layout {
    /// The source with comments blanked and newlines inside `( )`/`[ ]` turned into spaces.
    pub text: String,
    /// Each statement's byte range in `text` (and in the original source).
    pub statements: Vec<Span>,
    pub errors: Vec<SyntaxError>,
}

pub fn layout(source: &str) -> Layout {
    let bytes = source.as_bytes();
    let mut out: Vec<u8> = bytes.to_vec();
    let mut statements = Vec::new();
    let mut errors = Vec::new();

    // Open brackets: (byte, offset).
    let mut stack: Vec<(u8, usize)> = Vec::new();
    let mut start = 0usize;
    let mut bad = false;
    let mut i = 0usize;
    let mut in_string = false;
    let mut string_start = 0usize;
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            match b {
                b'\\' if i + 1 < bytes.len() && bytes[i + 1] != b'\n' => i += 1,
                b'"' => in_string = false,
                b'\n' => {
                    errors.push(SyntaxError::UnterminatedString {
                        span: Span::new(string_start, i),
                    });
                    in_string = false;
                    bad = true;
                    continue; // let the newline be seen as a newline
                }
                _ => {}
            }
            i += 1;
            continue;
        }
        match b {
            b'"' => {
                in_string = true;
                string_start = i;
            }
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    out[i] = b' ';
                    i += 1;
                }
                continue;
            }
            b'(' | b'[' | b'{' => {
                stack.push((b, i));
                if stack.len() == MAX_NESTING + 1 {
                    errors.push(SyntaxError::TooDeep {
                        span: Span::new(i, i + 1),
                        limit: MAX_NESTING,
                    });
                    bad = true;
                }
            }
            b')' | b']' | b'}' => {
                let want = match b {
                    b')' => b'(',
                    b']' => b'[',
                    _ => b'{',
                };
                match stack.last() {
                    Some(&(open, _)) if open == want => {
                        stack.pop();
                    }
                    Some(&(open, at)) => {
                        errors.push(SyntaxError::MismatchedBracket {
                            span: Span::new(i, i + 1),
                            found: b as char,
                            open: open as char,
                            open_span: Span::new(at, at + 1),
                        });
                        bad = true;
                        stack.pop();
                    }
                    None => {
                        errors.push(SyntaxError::UnmatchedClose {
                            span: Span::new(i, i + 1),
                            found: b as char,
                        });
                        bad = true;
                    }
                }
            }
            b'\n' => match stack.last() {
                None => {
                    finish(&out, start, i, bad, &mut statements);
                    start = i + 1;
                    bad = false;
                }
                Some(&(b'{', _)) => {}
                Some(_) => out[i] = b' ',
            },
            b if b >= 0x80 => {
                // Outside strings and comments the language is ASCII; report the whole
                // character once.
                let mut j = i + 1;
                while j < bytes.len() && (bytes[j] & 0xC0) == 0x80 {
                    j += 1;
                }
                errors.push(SyntaxError::NonAscii {
                    span: Span::new(i, j),
                });
                bad = true;
                i = j;
                continue;
            }
            _ => {}
        }
        i += 1;

        if i == bytes.len() && !stack.is_empty() && !in_string {
            // An unclosed bracket would swallow the rest of the file. Report the outermost
            // opener still open, and resume on the line after it.
            let &(open, at) = stack.first().unwrap_or(&(b'(', start));
            errors.push(SyntaxError::Unclosed {
                span: Span::new(at, at + 1),
                open: open as char,
            });
            stack.clear();
            let resume = source[at..].find('\n').map(|n| at + n + 1);
            // Undo the newline rewriting we did since the opener.
            for k in at..bytes.len() {
                if bytes[k] == b'\n' {
                    out[k] = b'\n';
                }
            }
            match resume {
                Some(r) => {
                    start = r;
                    i = r;
                    bad = false;
                    // Re-blank comments from here on is done by the loop itself.
                }
                None => {
                    start = bytes.len();
                }
            }
        }
    }
    if in_string {
        errors.push(SyntaxError::UnterminatedString {
            span: Span::new(string_start, bytes.len()),
        });
        bad = true;
    }
    finish(&out, start, bytes.len(), bad, &mut statements);

    // Only ASCII bytes were rewritten, and only to ASCII, so the text stays valid UTF-8.
    let text = String::from_utf8(out).unwrap_or_else(|_| source.to_string());
    Layout {
        text,
        statements,
        errors,
    }
}

fn finish(out: &[u8], start: usize, end: usize, bad: bool, statements: &mut Vec<Span>) {
    if bad || start >= end {
        return;
    }
    let slice = &out[start..end];
    let first = slice.iter().position(|b| !b.is_ascii_whitespace());
    let last = slice.iter().rposition(|b| !b.is_ascii_whitespace());
    if let (Some(f), Some(l)) = (first, last) {
        statements.push(Span::new(start + f, start + l + 1));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cut(src: &str) -> Vec<String> {
        let l = layout(src);
        assert!(l.errors.is_empty(), "{:?}", l.errors);
        l.statements
            .iter()
            .map(|s| l.text[s.start..s.end].to_string())
            .collect()
    }

    #[test]
    fn statements_are_lines() {
        assert_eq!(
            cut("let a = 1\n\nlet b = 2 # c\n"),
            ["let a = 1", "let b = 2"]
        );
    }

    #[test]
    fn brackets_join_lines_but_blocks_keep_newlines() {
        assert_eq!(cut("let a = (1 +\n 2)\n"), ["let a = (1 +  2)"]);
        assert_eq!(
            cut("damping {\n zeta = 1\n}\n"),
            ["damping {\n zeta = 1\n}"]
        );
        assert_eq!(
            cut("analysis x {\n a = [1,\n 2]\n}"),
            ["analysis x {\n a = [1,  2]\n}"]
        );
    }

    #[test]
    fn hash_in_string_is_not_a_comment() {
        assert_eq!(cut("model \"a # b\" # c"), ["model \"a # b\""]);
    }

    #[test]
    fn unclosed_bracket_is_reported_and_the_rest_recovers() {
        let l = layout("let a = (1 +\nlet b = 2\n");
        assert_eq!(l.errors.len(), 1);
        assert_eq!(l.statements.len(), 1);
        assert_eq!(
            &l.text[l.statements[0].start..l.statements[0].end],
            "let b = 2"
        );
    }

    #[test]
    fn deep_nesting_is_refused() {
        let src = format!("let a = {}1{}", "(".repeat(100_000), ")".repeat(100_000));
        let l = layout(&src);
        assert!(matches!(l.errors[0], SyntaxError::TooDeep { .. }));
        assert!(l.statements.is_empty());
    }
}
