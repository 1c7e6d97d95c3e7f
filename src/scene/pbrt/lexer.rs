//! Tokenizer of the pbrt-v4 scene format: identifiers (directive names),
//! quoted strings, numbers, the bare booleans `true` / `false`, and
//! brackets; `#` starts a comment to the end of the line. Every token
//! carries its location (file, line, column; 1-based) for error messages.

use std::fmt;
use std::rc::Rc;

use anyhow::{bail, Result};

/// A position in a scene file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loc {
    pub file: Rc<str>,
    pub line: u32,
    pub col: u32,
}

impl fmt::Display for Loc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.col)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    Ident(String),
    Str(String),
    Num(f64),
    Bool(bool),
    Open,
    Close,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    pub tok: Tok,
    pub loc: Loc,
}

/// Splits `src` (the text of `file`) into tokens.
pub fn tokenize(src: &str, file: &Rc<str>) -> Result<Vec<Token>> {
    let chars: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line, mut col) = (0usize, 1u32, 1u32);
    while i < chars.len() {
        let c = chars[i];
        let loc = Loc {
            file: file.clone(),
            line,
            col,
        };
        if c == '\n' {
            i += 1;
            line += 1;
            col = 1;
            continue;
        }
        if c.is_whitespace() {
            i += 1;
            col += 1;
            continue;
        }
        if c == '#' {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
            continue;
        }
        let start = i;
        let tok = match c {
            '[' => {
                i += 1;
                Tok::Open
            }
            ']' => {
                i += 1;
                Tok::Close
            }
            '"' => {
                i += 1;
                let mut s = String::new();
                loop {
                    match chars.get(i) {
                        None | Some('\n') => bail!("{loc}: unterminated string"),
                        Some('"') => {
                            i += 1;
                            break;
                        }
                        Some('\\') => {
                            let e = match chars.get(i + 1) {
                                Some('n') => '\n',
                                Some('t') => '\t',
                                Some(&c @ ('\\' | '"' | '\'')) => c,
                                other => bail!(
                                    "{loc}: bad escape sequence \\{}",
                                    other.map(|c| c.to_string()).unwrap_or_default()
                                ),
                            };
                            s.push(e);
                            i += 2;
                        }
                        Some(&c) => {
                            s.push(c);
                            i += 1;
                        }
                    }
                }
                Tok::Str(s)
            }
            c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                while i < chars.len()
                    && (chars[i].is_ascii_alphanumeric() || "+-.".contains(chars[i]))
                {
                    i += 1;
                }
                let text: String = chars[start..i].iter().collect();
                match text.parse::<f64>() {
                    Ok(v) if v.is_finite() => Tok::Num(v),
                    _ => bail!("{loc}: bad number '{text}'"),
                }
            }
            c if c.is_ascii_alphabetic() || c == '_' => {
                while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                    i += 1;
                }
                let text: String = chars[start..i].iter().collect();
                match text.as_str() {
                    "true" => Tok::Bool(true),
                    "false" => Tok::Bool(false),
                    _ => Tok::Ident(text),
                }
            }
            other => bail!("{loc}: unexpected character '{other}'"),
        };
        col += (i - start) as u32;
        out.push(Token { tok, loc });
    }
    Ok(out)
}
