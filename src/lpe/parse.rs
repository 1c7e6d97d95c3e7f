//! The parser of one light path expression (README "Path classes"):
//!
//! ```text
//! alt  := seq ('|' seq)*
//! seq  := post post*
//! post := atom ('*' | '+' | '?')*
//! atom := 'L' | 'D' | 'G' | 'S' | 'E' | '.' | '(' alt ')'
//! ```
//!
//! Spaces are ignored. Errors give the 1-based column (in characters) of
//! the offending character, or one past the end for a truncated expression.

use anyhow::{bail, Result};

use super::Symbol;

/// The syntax tree of an expression.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Ast {
    /// One of a set of symbols (a bit per `Symbol`): a letter, or `.` (all).
    Set(u8),
    Concat(Vec<Ast>),
    Alt(Vec<Ast>),
    /// `*`
    Star(Box<Ast>),
    /// `+`
    Plus(Box<Ast>),
    /// `?`
    Opt(Box<Ast>),
}

struct Parser<'a> {
    /// (column, character) of the non-space characters.
    chars: Vec<(usize, char)>,
    pos: usize,
    text: &'a str,
}

/// Parses `text`; the error names the column.
pub(super) fn parse(text: &str) -> Result<Ast> {
    let chars: Vec<(usize, char)> = text
        .chars()
        .enumerate()
        .filter(|(_, c)| !c.is_whitespace())
        .map(|(k, c)| (k + 1, c))
        .collect();
    let mut p = Parser {
        chars,
        pos: 0,
        text,
    };
    if p.chars.is_empty() {
        bail!("empty path expression '{text}'");
    }
    let ast = p.alt()?;
    if let Some(&(col, c)) = p.chars.get(p.pos) {
        // only an unmatched ')' can stop `alt` early
        bail!("path expression '{text}', column {col}: unmatched '{c}'");
    }
    Ok(ast)
}

impl Parser<'_> {
    fn peek(&self) -> Option<(usize, char)> {
        self.chars.get(self.pos).copied()
    }

    /// Column one past the last character (for "expected … at the end").
    fn end_column(&self) -> usize {
        self.text.chars().count() + 1
    }

    fn alt(&mut self) -> Result<Ast> {
        let mut arms = vec![self.seq()?];
        while let Some((_, '|')) = self.peek() {
            self.pos += 1;
            arms.push(self.seq()?);
        }
        Ok(if arms.len() == 1 {
            arms.pop().expect("one arm")
        } else {
            Ast::Alt(arms)
        })
    }

    fn seq(&mut self) -> Result<Ast> {
        let mut items = Vec::new();
        while let Some((_, c)) = self.peek() {
            if c == '|' || c == ')' {
                break;
            }
            items.push(self.post()?);
        }
        if items.is_empty() {
            let (col, what) = match self.peek() {
                Some((col, c)) => (col, format!("'{c}'")),
                None => (self.end_column(), "the end".into()),
            };
            bail!(
                "path expression '{}', column {col}: expected a symbol (L, D, G, S, E, '.') or '(' before {what}",
                self.text
            );
        }
        Ok(if items.len() == 1 {
            items.pop().expect("one item")
        } else {
            Ast::Concat(items)
        })
    }

    fn post(&mut self) -> Result<Ast> {
        let mut a = self.atom()?;
        while let Some((_, c)) = self.peek() {
            a = match c {
                '*' => Ast::Star(Box::new(a)),
                '+' => Ast::Plus(Box::new(a)),
                '?' => Ast::Opt(Box::new(a)),
                _ => break,
            };
            self.pos += 1;
        }
        Ok(a)
    }

    fn atom(&mut self) -> Result<Ast> {
        let (col, c) = self.peek().expect("seq checked");
        self.pos += 1;
        if let Some(s) = Symbol::from_char(c) {
            return Ok(Ast::Set(1 << s as u8));
        }
        match c {
            '.' => Ok(Ast::Set((1 << Symbol::ALL.len()) - 1)),
            '(' => {
                let inner = self.alt()?;
                match self.peek() {
                    Some((_, ')')) => {
                        self.pos += 1;
                        Ok(inner)
                    }
                    _ => bail!(
                        "path expression '{}', column {col}: '(' is never closed",
                        self.text
                    ),
                }
            }
            '*' | '+' | '?' => bail!(
                "path expression '{}', column {col}: '{c}' follows nothing",
                self.text
            ),
            _ => bail!(
                "path expression '{}', column {col}: unknown character '{c}' (the alphabet is L, D, G, S, E; operators | * + ? . and parentheses)",
                self.text
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(t: &str) -> String {
        parse(t).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_the_column() {
        assert!(err("L D X E").contains("column 5: unknown character 'X'"));
        assert!(err("L (D E").contains("column 3: '(' is never closed"));
        assert!(err("L D) E").contains("column 4: unmatched ')'"));
        assert!(err("L | | E").contains("column 5: expected a symbol"));
        assert!(err("L D |").contains("column 6: expected a symbol"));
        assert!(err("*L").contains("column 1: '*' follows nothing"));
        assert!(err("L ()").contains("column 4"));
        assert!(err("   ").contains("empty"));
    }

    #[test]
    fn spaces_are_ignored() {
        assert_eq!(parse("L D+ E").unwrap(), parse("LD+E").unwrap());
        assert_eq!(parse("L (D|G)* E").unwrap(), parse(" L(D | G)*E ").unwrap());
    }
}
