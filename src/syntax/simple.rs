//! The statement a large model is made of, read without pest.
//!
//! A chain of 100,000 masses is 200,000 statements of the form
//! `KIND NAME = NUMBER [UNIT] [between P and Q | on P | at P]`, P being `ground` or a name.
//! pest spends a few microseconds on each (a parser state, its queue and stacks, every
//! reserved word tried at every name), which made parsing the larger part of such a run.
//! This module recognizes exactly that form, byte by byte, and builds the AST the grammar
//! would; anything else (a block, an expression, a port with `.` or `@`, any doubt) returns
//! `None` and goes to pest, which also owns every error. So the grammar stays the one
//! definition of the language: in debug builds (the tests) every statement read here is
//! read by pest as well and the two ASTs must be equal (`parser::parse`).

use super::ast::*;
use super::parser::ELEMENT_KINDS;

/// The grammar's `reserved` words. A word is refused as a name or a unit's first word when
/// it is one of these whole (`reserved ~ !ident_char`: no reserved word is a prefix of one
/// tried before it, so "starts with a reserved word followed by a non-word character" and
/// "is a reserved word" agree on a maximal word).
use super::parser::RESERVED;

struct Scan<'t> {
    b: &'t [u8],
    text: &'t str,
    i: usize,
    offset: usize,
}

fn ident_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

impl Scan<'_> {
    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    /// The grammar's implicit WHITESPACE between tokens: space, tab, carriage return.
    fn ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\r')) {
            self.i += 1;
        }
    }

    fn span(&self, start: usize, end: usize) -> Span {
        Span::new(start + self.offset, end + self.offset)
    }

    /// A maximal `ident` at the cursor: (start, end) in the statement.
    fn word(&mut self) -> Option<(usize, usize)> {
        let start = self.i;
        match self.peek() {
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => self.i += 1,
            _ => return None,
        }
        while self.peek().is_some_and(ident_char) {
            self.i += 1;
        }
        Some((start, self.i))
    }

    fn ident(&self, (start, end): (usize, usize)) -> Ident {
        Ident {
            text: self.text[start..end].to_string(),
            span: self.span(start, end),
        }
    }

    fn digits(&mut self) -> bool {
        let start = self.i;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.i += 1;
        }
        self.i > start
    }

    /// `quantity = ${ number ~ (inline_ws* ~ unit)? }` with a unit of letters, `*`, `/`
    /// and `%` that starts with a letter; an exponent or a `1/` rate goes to pest.
    fn quantity(&mut self) -> Option<Expr> {
        let start = self.i;
        if !self.digits() {
            return None;
        }
        if self.peek() == Some(b'.') && self.b.get(self.i + 1).is_some_and(u8::is_ascii_digit) {
            self.i += 1;
            self.digits();
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            let back = self.i;
            self.i += 1;
            if matches!(self.peek(), Some(b'+' | b'-')) {
                self.i += 1;
            }
            if !self.digits() {
                self.i = back;
            }
        }
        let number_end = self.i;
        let text = &self.text[start..number_end];
        let value: f64 = match text.parse() {
            Ok(v) if f64::is_finite(v) => v,
            // pest's path reports the bad number.
            _ => return None,
        };
        while matches!(self.peek(), Some(b' ' | b'\t')) {
            self.i += 1;
        }
        let mut unit = None;
        match self.peek() {
            Some(c) if c.is_ascii_alphabetic() => {
                let unit_start = self.i;
                let mut w = self.i;
                while self.b.get(w).copied().is_some_and(ident_char) {
                    w += 1;
                }
                let word = &self.text[unit_start..w];
                // The grammar's `unit` refuses a reserved word and the range words `for`,
                // `from`, `to` (`5 for w in ...`, `from 0 to 1`) as its first word.
                if RESERVED.contains(&word) || matches!(word, "for" | "from" | "to") {
                    // Not a unit (`5 between ...`): the quantity ends at its number.
                    self.i = number_end;
                } else {
                    while let Some(c) = self.peek() {
                        match c {
                            b'a'..=b'z' | b'A'..=b'Z' | b'*' | b'/' | b'%' => self.i += 1,
                            b'^' => return None,
                            _ => break,
                        }
                    }
                    unit = Some(self.ident((unit_start, self.i)));
                }
            }
            // A `%` or `1/` unit, or whatever else follows: pest decides.
            Some(b'%' | b'0'..=b'9') => return None,
            _ => self.i = number_end,
        }
        Some(Expr {
            kind: ExprKind::Number {
                value,
                text: text.to_string(),
                unit,
            },
            span: self.span(start, self.i),
        })
    }

    /// `ground` or a name, with nothing attached (`.`, `@` go to pest).
    fn port(&mut self) -> Option<Port> {
        let w = self.word()?;
        if matches!(self.peek(), Some(b'.' | b'@')) {
            return None;
        }
        let word = &self.text[w.0..w.1];
        let base = if word == "ground" {
            PortBase::Ground
        } else if RESERVED.contains(&word) {
            return None;
        } else {
            PortBase::Named(self.ident(w))
        };
        Some(Port {
            base,
            access: PortAccess::Whole,
            span: self.span(w.0, w.1),
        })
    }
}

/// The AST of `text` (one statement from the layout pass, at `offset` in the file) if it
/// is a plain element statement, or `None` for pest to parse.
pub fn element(text: &str, offset: usize) -> Option<Statement> {
    let mut s = Scan {
        b: text.as_bytes(),
        text,
        i: 0,
        offset,
    };
    let kind_w = s.word()?;
    if !ELEMENT_KINDS.contains(&&text[kind_w.0..kind_w.1]) {
        return None;
    }
    s.ws();
    let name_w = s.word()?;
    if RESERVED.contains(&&text[name_w.0..name_w.1]) {
        return None;
    }
    s.ws();
    if s.peek() != Some(b'=') {
        return None;
    }
    s.i += 1;
    s.ws();
    let mut value = s.quantity()?;
    // The grammar's `expr` ends after the whitespace that follows its last operand (pest
    // skips it looking for a postfix or an operator), and its span with it.
    s.ws();
    value.span.end = s.i + offset;
    let mut end = s.i;
    let connection = match s.peek() {
        None => None,
        Some(_) => {
            let kw = s.word()?;
            s.ws();
            let conn = match &text[kw.0..kw.1] {
                "between" => {
                    let from = s.port()?;
                    s.ws();
                    let and = s.word()?;
                    if &text[and.0..and.1] != "and" {
                        return None;
                    }
                    s.ws();
                    let to = s.port()?;
                    Connection::Between {
                        from,
                        to,
                        span: s.span(kw.0, s.i),
                    }
                }
                "on" => Connection::On {
                    port: s.port()?,
                    range: None,
                    span: s.span(kw.0, s.i),
                },
                "at" => Connection::At {
                    port: s.port()?,
                    span: s.span(kw.0, s.i),
                },
                _ => return None,
            };
            end = s.i;
            s.ws();
            Some(conn)
        }
    };
    if s.i != text.len() {
        return None;
    }
    Some(Statement {
        kind: StatementKind::Element(Element {
            kind: s.ident(kind_w),
            name: s.ident(name_w),
            value: Some(value),
            connection,
            block: Block::default(),
        }),
        span: s.span(0, end),
    })
}

#[cfg(test)]
mod tests {
    use super::super::parser::parse_with_pest;
    use super::*;

    /// Every statement the fast path takes, pest reads to the same AST; and what pest
    /// refuses, the fast path does not take.
    #[test]
    fn agrees_with_the_grammar() {
        let cases = [
            "mass m1 = 1 kg",
            "spring k1 = 1000 N/m between ground and m1",
            "spring k1=1000N/m between ground and m1",
            "spring k2 = 1e3 N/m between m1 and m2",
            "spring k2 = 1.5e-3 kN/mm between m1\tand  m2",
            "spring k = 5 between a and b",
            "spring k = 5between a and b",
            "mass m = 1em",
            "mass m = 1e+m",
            "mass m = 1.5.3",
            "mass m = 1. kg",
            "mass m = 2 t",
            "mass m = 2 at/s",
            "mass m = 2 kg2",
            "mass m = 2 kg^2",
            "mass m = 2 %",
            "mass m = 2 1/s",
            "force f = 3 N on m1",
            "mass c = 3 kg at AB",
            "mass c = 3 kg at AB@0.2 m",
            "spring k = 1 N/m between m1.x and m2",
            "spring k = 1 N/m between ground and and",
            "spring k = 1 N/m between groundx and m2",
            "spring k = 1 N/m between m1 and m2 { loss = 0.1 }",
            "spring k = 1 N/m between m1 or m2",
            "spring let = 1 N/m",
            "rod r = 1 kg",
            "massm = 1 kg",
            "mass m = 1e999 kg",
            "mass m = 1 kg foo",
            "mass m = 1 kg between",
            "mass m = 1 kg\r",
            "mass _m9 = 007 kg",
            "damper c = 50 N*s/m between m1 and ground",
            // A range word is no unit (found by the mutation test).
            "damper c = 77 for between ground and block",
            "damper c = 77 from between ground and block",
            "damper c = 77 tons between ground and block",
        ];
        let mut taken = 0;
        for text in cases {
            let fast = element(text, 7);
            let pest = parse_with_pest(text, 7);
            if let Some(s) = fast {
                taken += 1;
                assert_eq!(pest, Ok(s), "{text:?}");
            }
        }
        assert!(taken >= 12, "{taken}");
    }
}
