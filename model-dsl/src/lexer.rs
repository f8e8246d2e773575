//! Tokens of the model format. Newlines are plain whitespace: every item and
//! block entry starts with a name, so no separator is needed.

use crate::ast::Span;

#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Tok {
    Ident(String),
    /// Value and the text as written (messages quote what the user wrote).
    Number(f64, String),
    Str(String),
    /// A `[unit]`, kept as free text (`[kg m^2]`).
    Unit(String),
    LParen,
    RParen,
    LBrace,
    RBrace,
    Comma,
    Eq,
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    Eof,
    /// Lexing stopped here; the parser reports the message when it gets here,
    /// so an earlier syntax error still comes first.
    Error(String),
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Token {
    pub tok: Tok,
    pub span: Span,
}

/// How a token is named in "found ..." messages.
pub(crate) fn describe(tok: &Tok) -> String {
    match tok {
        Tok::Ident(s) => format!("name `{s}`"),
        Tok::Number(_, text) => format!("number {text}"),
        Tok::Str(s) => format!("string \"{}\"", shorten(s)),
        Tok::Unit(s) => format!("unit [{}]", shorten(s)),
        Tok::LParen => "'('".into(),
        Tok::RParen => "')'".into(),
        Tok::LBrace => "'{'".into(),
        Tok::RBrace => "'}'".into(),
        Tok::Comma => "','".into(),
        Tok::Eq => "'='".into(),
        Tok::Plus => "'+'".into(),
        Tok::Minus => "'-'".into(),
        Tok::Star => "'*'".into(),
        Tok::Slash => "'/'".into(),
        Tok::Caret => "'^'".into(),
        Tok::Eof => "end of file".into(),
        Tok::Error(m) => m.clone(),
    }
}

/// Long strings are cut in messages so a headline stays one readable line.
fn shorten(s: &str) -> String {
    const MAX: usize = 40;
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        let head: String = s.chars().take(MAX).collect();
        format!("{head}...")
    }
}

struct Cursor {
    chars: Vec<char>,
    pos: usize,
    line: usize,
    col: usize,
}

impl Cursor {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.pos).copied()
    }

    fn peek_at(&self, k: usize) -> Option<char> {
        self.chars.get(self.pos + k).copied()
    }

    fn span(&self) -> Span {
        Span {
            line: self.line,
            col: self.col,
        }
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.pos += 1;
        if c == '\n' {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    /// Consumes characters while `f` holds and returns them.
    fn take_while(&mut self, f: impl Fn(char) -> bool) -> String {
        let mut s = String::new();
        while let Some(c) = self.peek().filter(|&c| f(c)) {
            s.push(c);
            self.bump();
        }
        s
    }
}

/// Splits `src` into tokens. The list always ends with `Eof` or `Error`.
pub(crate) fn lex(src: &str) -> Vec<Token> {
    let mut cur = Cursor {
        chars: src.chars().collect(),
        pos: 0,
        line: 1,
        col: 1,
    };
    let mut out = Vec::new();
    loop {
        skip_blank(&mut cur);
        let span = cur.span();
        let tok = match next_token(&mut cur) {
            Ok(t) => t,
            Err(m) => Tok::Error(m),
        };
        let last = matches!(tok, Tok::Eof | Tok::Error(_));
        out.push(Token { tok, span });
        if last {
            return out;
        }
    }
}

/// Whitespace and `#` comments.
fn skip_blank(cur: &mut Cursor) {
    while let Some(c) = cur.peek() {
        if c == '#' {
            cur.take_while(|c| c != '\n');
        } else if c.is_whitespace() {
            cur.bump();
        } else {
            break;
        }
    }
}

fn next_token(cur: &mut Cursor) -> Result<Tok, String> {
    let Some(c) = cur.peek() else {
        return Ok(Tok::Eof);
    };
    if c.is_ascii_alphabetic() || c == '_' {
        return Ok(Tok::Ident(
            cur.take_while(|c| c.is_ascii_alphanumeric() || c == '_'),
        ));
    }
    if c.is_ascii_digit() || (c == '.' && cur.peek_at(1).is_some_and(|d| d.is_ascii_digit())) {
        return number(cur);
    }
    match c {
        '"' => return string(cur),
        '[' => return unit(cur),
        _ => {}
    }
    let tok = match c {
        '(' => Tok::LParen,
        ')' => Tok::RParen,
        '{' => Tok::LBrace,
        '}' => Tok::RBrace,
        ',' => Tok::Comma,
        '=' => Tok::Eq,
        '+' => Tok::Plus,
        '-' => Tok::Minus,
        '*' => Tok::Star,
        '/' => Tok::Slash,
        '^' => Tok::Caret,
        ']' => return Err("unexpected ']' without a matching '['".into()),
        _ => return Err(format!("unexpected character {c:?}")),
    };
    cur.bump();
    Ok(tok)
}

/// `12`, `0.5`, `.5`, `1e-3`, `2.5E+4`. An `e` not followed by digits is left
/// for the next token (and then reported by the parser).
fn number(cur: &mut Cursor) -> Result<Tok, String> {
    let mut text = cur.take_while(|c| c.is_ascii_digit());
    if cur.peek() == Some('.') {
        cur.bump();
        text.push('.');
        text.push_str(&cur.take_while(|c| c.is_ascii_digit()));
    }
    if matches!(cur.peek(), Some('e' | 'E')) {
        let signed = matches!(cur.peek_at(1), Some('+' | '-'));
        let digit_at = if signed { 2 } else { 1 };
        if cur.peek_at(digit_at).is_some_and(|d| d.is_ascii_digit()) {
            for _ in 0..digit_at {
                text.extend(cur.bump());
            }
            text.push_str(&cur.take_while(|c| c.is_ascii_digit()));
        }
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Tok::Number(v, text)),
        _ => Err(format!("number {text} is out of range")),
    }
}

/// A double-quoted description on one line; `\"` and `\\` are escapes.
fn string(cur: &mut Cursor) -> Result<Tok, String> {
    cur.bump();
    let mut s = String::new();
    loop {
        match cur.bump() {
            Some('"') => return Ok(Tok::Str(s)),
            Some('\\') if matches!(cur.peek(), Some('"' | '\\')) => s.extend(cur.bump()),
            Some('\n') | None => return Err("unterminated string: expected '\"'".into()),
            Some(c) => s.push(c),
        }
    }
}

/// A `[unit]` on one line, content trimmed.
fn unit(cur: &mut Cursor) -> Result<Tok, String> {
    cur.bump();
    let s = cur.take_while(|c| c != ']' && c != '\n');
    if cur.bump() == Some(']') {
        Ok(Tok::Unit(s.trim().to_string()))
    } else {
        Err("unterminated unit: expected ']'".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(s: &str) -> Vec<Tok> {
        lex(s).into_iter().map(|t| t.tok).collect()
    }

    #[test]
    fn numbers_and_names() {
        assert_eq!(
            toks("a1 1e-3 .5 2."),
            vec![
                Tok::Ident("a1".into()),
                Tok::Number(1e-3, "1e-3".into()),
                Tok::Number(0.5, ".5".into()),
                Tok::Number(2.0, "2.".into()),
                Tok::Eof
            ]
        );
    }

    #[test]
    fn exponent_without_digits_is_not_consumed() {
        assert_eq!(
            toks("1e"),
            vec![
                Tok::Number(1.0, "1".into()),
                Tok::Ident("e".into()),
                Tok::Eof
            ]
        );
    }

    #[test]
    fn units_strings_comments_and_spans() {
        let t = lex("x [kg m^2] \"a \\\"b\\\"\" # c\n  =");
        assert_eq!(t[1].tok, Tok::Unit("kg m^2".into()));
        assert_eq!(t[2].tok, Tok::Str("a \"b\"".into()));
        assert_eq!(t[3].tok, Tok::Eq);
        assert_eq!(t[3].span, Span { line: 2, col: 3 });
    }

    #[test]
    fn errors_stop_the_stream() {
        let t = lex("a @ b");
        assert_eq!(t.len(), 2);
        assert_eq!(t[1].tok, Tok::Error("unexpected character '@'".into()));
        assert_eq!(t[1].span, Span { line: 1, col: 3 });
    }
}
