//! Recursive-descent parser from tokens to an unvalidated model ([`Parsed`]),
//! which keeps the location of every block entry for the validator's messages.
//!
//! Syntax errors stop parsing (the first one is exact). Well-formed but wrong
//! values (unknown key, missing key, bad sign, unknown output, ...) are
//! collected and parsing goes on, so one run can report several.

use crate::ast::*;
use crate::error::Diag;
use crate::lexer::{Tok, Token, describe, lex};

/// Expressions nested deeper than this are rejected (keeps the recursion, and
/// so the stack, bounded on hostile input).
const MAX_DEPTH: usize = 64;

/// Where each entry of a `{ }` block was written: the span of its value.
#[derive(Debug, Clone, Default)]
pub(crate) struct Keys(Vec<(&'static str, Span)>);

impl Keys {
    /// Where `key`'s value was written, if it was given.
    pub(crate) fn get(&self, key: &str) -> Option<Span> {
        self.0.iter().find(|(k, _)| *k == key).map(|(_, s)| *s)
    }
}

/// A parsed block item with the locations of its entries.
#[derive(Debug, Clone)]
pub(crate) struct Item<T> {
    pub value: T,
    pub keys: Keys,
}

impl<T> Item<T> {
    /// Where `key`'s value was written, or else `fallback`.
    pub(crate) fn at(&self, key: &str, fallback: Span) -> Span {
        self.keys.get(key).unwrap_or(fallback)
    }
}

/// The file's content before name resolution and checks.
#[derive(Debug, Clone, Default)]
pub(crate) struct Parsed {
    pub name: String,
    pub name_span: Span,
    pub dimension: Dimension,
    pub parameters: Vec<Parameter>,
    pub gravity: Option<(Vec2, Span)>,
    pub bodies: Vec<Item<Body>>,
    pub joints: Vec<Item<Joint>>,
    pub actuators: Vec<Item<Actuator>>,
    pub points: Vec<Item<Point>>,
    pub outputs: Outputs,
    /// Where the first `output` item is.
    pub output_span: Option<Span>,
    /// Whether the joint's `speed` was derived from its coordinate name.
    pub derived_speed: Vec<bool>,
}

/// Parses `src`; on failure returns every problem found (at least one).
pub(crate) fn parse(src: &str) -> Result<Parsed, Vec<Diag>> {
    let mut p = Parser {
        toks: lex(src),
        pos: 0,
        errors: Vec::new(),
        depth: 0,
    };
    match p.file() {
        Ok(parsed) if p.errors.is_empty() => Ok(parsed),
        Ok(_) => Err(p.errors),
        Err(d) => {
            p.errors.push(d);
            Err(p.errors)
        }
    }
}

type PResult<T> = Result<T, Diag>;

const ITEMS: &str = "parameter, gravity, body, joint, actuator, point or output";

/// Units a model file might be written in that are not SI, with what one
/// of each is in SI. A `[unit]` is for the reader and never converted, so
/// `48.5 [cm]` would be 48.5 m.
const NON_SI_UNITS: [(&str, f64, &str); 13] = [
    ("cm", 0.01, "m"),
    ("mm", 0.001, "m"),
    ("km", 1000.0, "m"),
    ("in", 0.0254, "m"),
    ("ft", 0.3048, "m"),
    ("g", 0.001, "kg"),
    ("lb", 0.453_592_37, "kg"),
    ("lbs", 0.453_592_37, "kg"),
    ("deg", std::f64::consts::PI / 180.0, "rad"),
    ("degree", std::f64::consts::PI / 180.0, "rad"),
    ("degrees", std::f64::consts::PI / 180.0, "rad"),
    ("min", 60.0, "s"),
    ("ms", 0.001, "s"),
];

/// The first word of `unit` that is a non-SI unit, if any (`kg m^2`: none;
/// `g cm^2`: `g`), with its SI factor and unit.
fn non_si_word(unit: &str) -> Option<(&'static str, f64, &'static str)> {
    unit.split(|c: char| !c.is_ascii_alphabetic())
        .find_map(|w| NON_SI_UNITS.iter().find(|(n, _, _)| *n == w).copied())
}

/// How `default` in the non-SI `unit` reads in SI: the number itself when
/// the unit is that one word (`48.5 cm is 0.485 [m]`), else one of the word.
fn si_hint(default: f64, unit: &str, (word, factor, si): (&str, f64, &str)) -> String {
    // Six significant digits, never rounded to 0 (0.0001 mm is 1e-7 m).
    let number = |x: f64| format!("{}", format!("{x:.5e}").parse::<f64>().unwrap_or(x));
    let x = if unit.trim() == word { default } else { 1.0 };
    format!("{} {word} is {} [{si}]", number(x), number(x * factor))
}

/// The words that begin an item: inside a block, one not followed by `=`
/// means the block's `}` is missing.
const ITEM_WORDS: [&str; 9] = [
    "model",
    "planar",
    "parameter",
    "gravity",
    "body",
    "joint",
    "actuator",
    "point",
    "output",
];

struct Parser {
    toks: Vec<Token>,
    pos: usize,
    /// Non-fatal problems found so far.
    errors: Vec<Diag>,
    /// Current expression nesting.
    depth: usize,
}

/// `a, b or c` for "expected one of" messages.
fn one_of(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

impl Parser {
    fn peek(&self) -> &Token {
        // `lex` always ends with Eof/Error and `bump` never passes it.
        let last = self.toks.len().saturating_sub(1);
        &self.toks[self.pos.min(last)]
    }

    fn peek_tok(&self) -> &Tok {
        &self.peek().tok
    }

    fn peek2_tok(&self) -> Option<&Tok> {
        self.toks.get(self.pos + 1).map(|t| &t.tok)
    }

    fn span(&self) -> Span {
        self.peek().span
    }

    fn bump(&mut self) -> Token {
        let t = self.peek().clone();
        if !matches!(t.tok, Tok::Eof | Tok::Error(_)) {
            self.pos += 1;
        }
        t
    }

    /// A "expected X, found Y" error at the current token. A lexing error
    /// here is reported as itself, since it is the real problem.
    fn expected(&self, what: &str) -> Diag {
        let t = self.peek();
        match &t.tok {
            Tok::Error(m) => Diag::new(t.span, m.clone()),
            tok => Diag::new(t.span, format!("expected {what}, found {}", describe(tok))),
        }
    }

    fn eat(&mut self, tok: &Tok) -> bool {
        if self.peek_tok() == tok {
            self.bump();
            true
        } else {
            false
        }
    }

    fn expect(&mut self, tok: &Tok, what: &str) -> PResult<Span> {
        let span = self.span();
        if self.eat(tok) {
            Ok(span)
        } else {
            Err(self.expected(what))
        }
    }

    fn ident(&mut self, what: &str) -> PResult<(String, Span)> {
        if let Tok::Ident(s) = self.peek_tok() {
            let s = s.clone();
            let span = self.bump().span;
            Ok((s, span))
        } else {
            Err(self.expected(what))
        }
    }

    fn soft(&mut self, span: Span, message: impl Into<String>) {
        self.errors.push(Diag::new(span, message));
    }

    // ---- items ----

    fn file(&mut self) -> PResult<Parsed> {
        let mut m = Parsed::default();
        if self.peek_tok() != &Tok::Ident("model".into()) {
            return Err(self.expected("`model NAME` at the start of the file"));
        }
        self.bump();
        (m.name, m.name_span) = self.ident("a model name after `model`")?;
        let mut dimension_at: Option<Span> = None;
        loop {
            let span = self.span();
            let word = match self.peek_tok() {
                Tok::Eof => return Ok(m),
                Tok::Ident(w) => w.clone(),
                _ => return Err(self.expected(&format!("an item ({ITEMS})"))),
            };
            match word.as_str() {
                "model" => {
                    let first = m.name_span;
                    return Err(Diag::new(
                        span,
                        format!(
                            "duplicate `model` declaration (the model was named at {}:{})",
                            first.line, first.col
                        ),
                    ));
                }
                "planar" | "spatial" => {
                    self.bump();
                    if word == "spatial" {
                        self.soft(span, "spatial models are not supported yet (only planar)");
                    }
                    if let Some(first) = dimension_at {
                        self.soft(
                            span,
                            format!(
                                "duplicate dimension (first given at {}:{})",
                                first.line, first.col
                            ),
                        );
                    }
                    dimension_at = Some(span);
                    m.dimension = Dimension::Planar;
                }
                "parameter" => {
                    self.bump();
                    let p = self.parameter()?;
                    m.parameters.push(p);
                }
                "gravity" => {
                    self.bump();
                    self.expect(&Tok::Eq, "'=' after `gravity`")?;
                    let at = self.span();
                    let g = self.vec2("gravity")?;
                    if let Some((_, first)) = &m.gravity {
                        let msg = format!(
                            "duplicate gravity (first given at {}:{})",
                            first.line, first.col
                        );
                        self.soft(span, msg);
                    }
                    m.gravity = Some((g, at));
                }
                "body" => {
                    self.bump();
                    let b = self.body()?;
                    m.bodies.push(b);
                }
                "joint" => {
                    self.bump();
                    let (j, derived) = self.joint()?;
                    m.joints.push(j);
                    m.derived_speed.push(derived);
                }
                "actuator" => {
                    self.bump();
                    let a = self.actuator()?;
                    m.actuators.push(a);
                }
                "point" => {
                    self.bump();
                    let p = self.point()?;
                    m.points.push(p);
                }
                "output" => {
                    m.output_span.get_or_insert(self.span());
                    self.bump();
                    self.outputs(&mut m.outputs)?;
                }
                _ => return Err(self.expected(&format!("an item ({ITEMS})"))),
            }
        }
    }

    /// `parameter NAME = [+-]NUMBER [unit] "description"`.
    fn parameter(&mut self) -> PResult<Parameter> {
        let (name, span) = self.ident("a parameter name after `parameter`")?;
        self.expect(&Tok::Eq, "'=' after parameter name")?;
        let line = self.span().line;
        let default =
            self.signed_number(&format!("a number as the default of parameter `{name}`"))?;
        if matches!(
            self.peek_tok(),
            Tok::Plus | Tok::Minus | Tok::Star | Tok::Slash | Tok::Caret | Tok::LParen
        ) {
            let t = describe(self.peek_tok());
            return Err(Diag::new(
                self.span(),
                format!(
                    "the default of parameter `{name}` must be a plain number (no expressions), found {t}"
                ),
            ));
        }
        // Two slips that read as the next item otherwise: a decimal comma
        // (`16,944`) and a unit without its brackets (`16.944 kg`).
        match self.peek_tok() {
            Tok::Comma => {
                return Err(Diag::new(
                    self.span(),
                    format!(
                        "the default of parameter `{name}` is followed by ',': write decimals \
                         with a point (16.944, not 16,944)"
                    ),
                ));
            }
            // On the same line: a misspelt next item is the item's error.
            Tok::Ident(w) if self.span().line == line && !ITEM_WORDS.contains(&w.as_str()) => {
                let w = w.clone();
                return Err(Diag::new(
                    self.span(),
                    format!(
                        "`{w}` after the default of parameter `{name}`: a unit goes in brackets, \
                         [{w}]"
                    ),
                ));
            }
            _ => {}
        }
        let unit = match self.peek_tok() {
            Tok::Unit(u) => {
                let u = u.clone();
                let at = self.span();
                self.bump();
                if let Some(non_si) = non_si_word(&u) {
                    self.soft(
                        at,
                        format!(
                            "unit [{u}] of parameter `{name}` is not SI (`{}`): units are \
                             not converted, and every number is read in m, kg, s and rad \
                             ({})",
                            non_si.0,
                            si_hint(default, &u, non_si)
                        ),
                    );
                }
                Some(u)
            }
            _ => None,
        };
        let description = match self.peek_tok() {
            Tok::Str(s) => {
                let s = s.clone();
                self.bump();
                Some(s)
            }
            _ => None,
        };
        Ok(Parameter {
            name,
            default,
            unit,
            description,
            span,
        })
    }

    /// An optionally signed numeric literal.
    fn signed_number(&mut self, what: &str) -> PResult<f64> {
        let neg = if self.eat(&Tok::Minus) {
            true
        } else {
            self.eat(&Tok::Plus);
            false
        };
        match self.peek_tok() {
            Tok::Number(v, _) => {
                let v = *v;
                self.bump();
                Ok(if neg { -v } else { v })
            }
            _ => Err(self.expected(what)),
        }
    }

    /// `{ key = value ... }`. `value` parses the value of a known key (the
    /// key's name is passed); unknown keys are reported and their value
    /// skipped. Missing `required` keys are reported at the item's name.
    fn block(
        &mut self,
        kind: &str,
        name: &str,
        name_span: Span,
        allowed: &[&'static str],
        required: &[&str],
        mut value: impl FnMut(&mut Parser, &'static str) -> PResult<()>,
    ) -> PResult<Keys> {
        let open = self.expect(&Tok::LBrace, &format!("'{{' after {kind} name `{name}`"))?;
        let mut keys = Keys::default();
        // Keys that an unknown key was taken to be a typo of.
        let mut misspelt: Vec<&str> = Vec::new();
        loop {
            if self.eat(&Tok::RBrace) {
                break;
            }
            // The end of the file, or the next item (`body trunk {`, not a
            // key of this block such as a point's `body = foot`, even one
            // missing its `=`): a `}` is missing.
            let next_item = matches!(self.peek_tok(), Tok::Ident(w)
                    if ITEM_WORDS.contains(&w.as_str()) && !allowed.contains(&w.as_str()))
                && self.peek2_tok() != Some(&Tok::Eq);
            if self.peek_tok() == &Tok::Eof || next_item {
                return Err(self.expected(&format!(
                    "'}}' to close {kind} `{name}` (opened at {}:{})",
                    open.line, open.col
                )));
            }
            let (key, key_span) = self.ident(&format!("a key of {kind} `{name}` or '}}'"))?;
            self.expect(&Tok::Eq, &format!("'=' after key `{key}`"))?;
            let value_span = self.span();
            let Some(&key) = allowed.iter().find(|k| **k == key) else {
                let guess = crate::validate::closest(&key, allowed.iter().copied());
                misspelt.extend(guess);
                let hint = guess.map_or_else(String::new, |g| format!("; did you mean `{g}`?"));
                self.soft(
                    key_span,
                    format!(
                        "unknown key `{key}` in {kind} `{name}` (expected {}){hint}",
                        one_of(allowed)
                    ),
                );
                self.skip_value();
                continue;
            };
            if let Some(first) = keys.get(key) {
                self.soft(
                    key_span,
                    format!(
                        "duplicate key `{key}` in {kind} `{name}` (first given at {}:{})",
                        first.line, first.col
                    ),
                );
            }
            value(self, key)?;
            keys.0.push((key, value_span));
        }
        // A misspelt key is reported as unknown, with its name; not as
        // missing too.
        for key in required {
            if keys.get(key).is_none() && !misspelt.contains(key) {
                self.soft(
                    name_span,
                    format!("{kind} `{name}` is missing required key `{key}`"),
                );
            }
        }
        Ok(keys)
    }

    /// Skips an unknown key's value: up to the next `key =` or `}` outside
    /// parentheses.
    fn skip_value(&mut self) {
        let mut depth = 0usize;
        loop {
            match self.peek_tok() {
                Tok::Eof | Tok::Error(_) => return,
                Tok::RBrace if depth == 0 => return,
                Tok::Ident(_) if depth == 0 && self.peek2_tok() == Some(&Tok::Eq) => return,
                Tok::LParen => depth += 1,
                Tok::RParen => depth = depth.saturating_sub(1),
                _ => {}
            }
            self.bump();
        }
    }

    fn body(&mut self) -> PResult<Item<Body>> {
        let (name, span) = self.ident("a body name after `body`")?;
        let (mut mass, mut inertia, mut com) = (None, None, None);
        const KEYS: [&str; 3] = ["mass", "inertia", "com"];
        let keys = self.block("body", &name, span, &KEYS, &KEYS, |p, key| {
            match key {
                "mass" => mass = Some(p.expr()?),
                "inertia" => inertia = Some(p.expr()?),
                _ => com = Some(p.vec2(&format!("`com` of body `{name}`"))?),
            }
            Ok(())
        })?;
        Ok(Item {
            value: Body {
                mass: mass.unwrap_or(Expr::Number(1.0)),
                inertia: inertia.unwrap_or(Expr::Number(1.0)),
                com: com.unwrap_or_else(zero2),
                name,
                span,
            },
            keys,
        })
    }

    /// A joint, and whether its speed name was derived (not written).
    fn joint(&mut self) -> PResult<(Item<Joint>, bool)> {
        let (name, span) = self.ident("a joint name after `joint`")?;
        let mut kind = JointKind::Revolute;
        let (mut parent, mut child, mut coordinate, mut speed) = (None, None, None, None);
        let (mut at, mut offset, mut sign) = (None, None, None);
        const KEYS: [&str; 8] = [
            "type",
            "parent",
            "child",
            "at",
            "offset",
            "coordinate",
            "speed",
            "sign",
        ];
        const REQUIRED: [&str; 4] = ["parent", "child", "coordinate", "sign"];
        let keys = self.block("joint", &name, span, &KEYS, &REQUIRED, |p, key| {
            match key {
                "type" => kind = p.joint_kind()?,
                "parent" => parent = Some(p.ident("a body name or `ground` for `parent`")?.0),
                "child" => child = Some(p.ident("a body name for `child`")?.0),
                "at" => at = Some(p.vec2(&format!("`at` of joint `{name}`"))?),
                "offset" => offset = Some(p.expr()?),
                "coordinate" => coordinate = Some(p.ident("a coordinate name")?.0),
                "speed" => speed = Some(p.ident("a speed name")?.0),
                _ => sign = Some(p.sign()?),
            }
            Ok(())
        })?;
        let coordinate = coordinate.unwrap_or_default();
        let derived = speed.is_none();
        let speed = speed.unwrap_or_else(|| default_speed(&coordinate));
        let joint = Joint {
            name,
            kind,
            parent: parent.unwrap_or_default(),
            child: child.unwrap_or_default(),
            location: at.unwrap_or_else(zero2),
            offset: offset.unwrap_or(Expr::Number(0.0)),
            coordinate,
            speed,
            sign: sign.unwrap_or(1.0),
            span,
        };
        Ok((Item { value: joint, keys }, derived))
    }

    fn joint_kind(&mut self) -> PResult<JointKind> {
        let (kind, span) = self.ident("a joint type (revolute)")?;
        if kind != "revolute" {
            self.soft(
                span,
                format!("unsupported joint type `{kind}` (expected revolute)"),
            );
        }
        Ok(JointKind::Revolute)
    }

    /// `+1`, `1` or `-1`.
    fn sign(&mut self) -> PResult<f64> {
        let span = self.span();
        let neg = self.peek_tok() == &Tok::Minus;
        let plus = self.peek_tok() == &Tok::Plus;
        let v = self.signed_number("+1 or -1 for `sign`")?;
        if v != 1.0 && v != -1.0 {
            let written = match (neg, plus) {
                (true, _) => format!("{v}"),
                (_, true) => format!("+{v}"),
                _ => format!("{v}"),
            };
            self.soft(span, format!("sign must be +1 or -1, found {written}"));
        }
        Ok(if v < 0.0 { -1.0 } else { 1.0 })
    }

    fn actuator(&mut self) -> PResult<Item<Actuator>> {
        let (name, span) = self.ident("an actuator name after `actuator`")?;
        let (mut joint, mut positive) = (None, None);
        const KEYS: [&str; 2] = ["joint", "positive"];
        let keys = self.block("actuator", &name, span, &KEYS, &KEYS, |p, key| {
            match key {
                "joint" => joint = Some(p.ident("a joint name for `joint`")?.0),
                _ => positive = Some(p.positive()?),
            }
            Ok(())
        })?;
        Ok(Item {
            value: Actuator {
                name,
                joint: joint.unwrap_or_default(),
                positive: positive.unwrap_or(Positive::Extension),
                span,
            },
            keys,
        })
    }

    fn positive(&mut self) -> PResult<Positive> {
        let (word, span) = self.ident("extension or flexion for `positive`")?;
        match word.as_str() {
            "extension" => Ok(Positive::Extension),
            "flexion" => Ok(Positive::Flexion),
            _ => {
                self.soft(
                    span,
                    format!("expected extension or flexion for `positive`, found `{word}`"),
                );
                Ok(Positive::Extension)
            }
        }
    }

    fn point(&mut self) -> PResult<Item<Point>> {
        let (name, span) = self.ident("a point name after `point`")?;
        let (mut body, mut at) = (None, None);
        const KEYS: [&str; 2] = ["body", "at"];
        let keys = self.block("point", &name, span, &KEYS, &KEYS, |p, key| {
            match key {
                "body" => body = Some(p.ident("a body name or `ground` for `body`")?.0),
                _ => at = Some(p.vec2(&format!("`at` of point `{name}`"))?),
            }
            Ok(())
        })?;
        Ok(Item {
            value: Point {
                name,
                body: body.unwrap_or_default(),
                location: at.unwrap_or_else(zero2),
                span,
            },
            keys,
        })
    }

    /// `output a, b, c` (several `output` items add up).
    fn outputs(&mut self, out: &mut Outputs) -> PResult<()> {
        loop {
            let (name, span) = self.ident("an output name")?;
            match out.switch_mut(&name) {
                Some(on) => *on = true,
                None => {
                    let hint = crate::validate::suggestion(&name, Outputs::NAMES.iter().copied());
                    self.soft(
                        span,
                        format!(
                            "unknown output `{name}`{hint} (expected {})",
                            one_of(&Outputs::NAMES)
                        ),
                    );
                }
            }
            if !self.eat(&Tok::Comma) {
                return Ok(());
            }
        }
    }

    // ---- expressions ----

    /// `(EXPR, EXPR)`; `what` names the value for messages.
    fn vec2(&mut self, what: &str) -> PResult<Vec2> {
        let open = self.expect(&Tok::LParen, &format!("'(' to start {what} (x, y)"))?;
        let x = self.expr()?;
        self.expect(&Tok::Comma, &format!("',' between the x and y of {what}"))?;
        let y = self.expr()?;
        self.expect(
            &Tok::RParen,
            &format!(
                "')' to close {what} (x, y) (opened at {}:{})",
                open.line, open.col
            ),
        )?;
        Ok([x, y])
    }

    /// A constant expression: `+ -` below `* /` below unary minus below `^`.
    pub(crate) fn expr(&mut self) -> PResult<Expr> {
        self.depth += 1;
        let r = if self.depth > MAX_DEPTH {
            Err(Diag::new(
                self.span(),
                format!("expression nested too deeply (more than {MAX_DEPTH} levels)"),
            ))
        } else {
            self.sum()
        };
        self.depth -= 1;
        r
    }

    fn sum(&mut self) -> PResult<Expr> {
        let mut a = self.product()?;
        loop {
            if self.eat(&Tok::Plus) {
                a = Expr::Add(Box::new(a), Box::new(self.product()?));
            } else if self.eat(&Tok::Minus) {
                a = Expr::Sub(Box::new(a), Box::new(self.product()?));
            } else {
                return Ok(a);
            }
        }
    }

    fn product(&mut self) -> PResult<Expr> {
        let mut a = self.unary()?;
        loop {
            if self.eat(&Tok::Star) {
                a = Expr::Mul(Box::new(a), Box::new(self.unary()?));
            } else if self.eat(&Tok::Slash) {
                a = Expr::Div(Box::new(a), Box::new(self.unary()?));
            } else {
                return Ok(a);
            }
        }
    }

    /// Unary signs bind looser than `^`, so `-x^2` is `-(x^2)`. Chains of
    /// signs go through `expr`'s depth check via the loop count instead.
    fn unary(&mut self) -> PResult<Expr> {
        let mut negate = false;
        let mut count = 0usize;
        loop {
            if self.eat(&Tok::Minus) {
                negate = !negate;
            } else if !self.eat(&Tok::Plus) {
                break;
            }
            count += 1;
            if count > MAX_DEPTH {
                return Err(Diag::new(self.span(), "too many unary signs in a row"));
            }
        }
        let e = self.power()?;
        Ok(if negate { Expr::Neg(Box::new(e)) } else { e })
    }

    fn power(&mut self) -> PResult<Expr> {
        let base = self.primary()?;
        if !self.eat(&Tok::Caret) {
            return Ok(base);
        }
        let span = self.span();
        let v = self.signed_number("an integer exponent after '^'")?;
        if v.fract() != 0.0 || v.abs() > 1024.0 {
            return Err(Diag::new(
                span,
                format!("expected an integer exponent after '^', found number {v}"),
            ));
        }
        if self.peek_tok() == &Tok::Caret {
            return Err(Diag::new(
                self.span(),
                "chained '^' is ambiguous: use parentheses, e.g. (x^2)^3",
            ));
        }
        Ok(Expr::Pow(Box::new(base), v as i32))
    }

    fn primary(&mut self) -> PResult<Expr> {
        let span = self.span();
        match self.peek_tok().clone() {
            Tok::Number(v, _) => {
                self.bump();
                Ok(Expr::Number(v))
            }
            Tok::LParen => {
                self.bump();
                let e = self.expr()?;
                self.expect(
                    &Tok::RParen,
                    &format!("')' to close the '(' at {}:{}", span.line, span.col),
                )?;
                Ok(e)
            }
            // `name =` starts the next block entry: the value is incomplete.
            Tok::Ident(name) if self.peek2_tok() == Some(&Tok::Eq) => Err(Diag::new(
                span,
                format!("expected an expression, found key `{name}`"),
            )),
            Tok::Ident(name) => {
                self.bump();
                if self.peek_tok() != &Tok::LParen {
                    if func(&name).is_some() {
                        return Err(self.expected(&format!("'(' after function `{name}`")));
                    }
                    return Ok(Expr::Name(name, span));
                }
                let Some(f) = func(&name) else {
                    return Err(Diag::new(
                        span,
                        format!("unknown function `{name}` (expected sin, cos or sqrt)"),
                    ));
                };
                self.bump();
                let arg = self.expr()?;
                self.expect(&Tok::RParen, &format!("')' to close `{name}(`"))?;
                Ok(Expr::Call(f, Box::new(arg)))
            }
            _ => Err(self.expected("an expression")),
        }
    }
}

fn func(name: &str) -> Option<Func> {
    match name {
        "sin" => Some(Func::Sin),
        "cos" => Some(Func::Cos),
        "sqrt" => Some(Func::Sqrt),
        _ => None,
    }
}

fn zero2() -> Vec2 {
    [Expr::Number(0.0), Expr::Number(0.0)]
}

/// The speed name used when a joint gives none: `q<digits>` becomes
/// `u<digits>` (q1 -> u1), any other coordinate `c` becomes `u_c`.
pub fn default_speed(coordinate: &str) -> String {
    match coordinate.strip_prefix('q') {
        Some(d) if !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()) => format!("u{d}"),
        _ => format!("u_{coordinate}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses `src` as one expression and evaluates it with `x = 3`.
    fn value(src: &str) -> f64 {
        let mut p = Parser {
            toks: lex(src),
            pos: 0,
            errors: Vec::new(),
            depth: 0,
        };
        let e = p.expr().expect("parses");
        assert_eq!(p.peek_tok(), &Tok::Eof, "all of {src:?} is consumed");
        e.eval(&|n| (n == "x").then_some(3.0)).expect("evaluates")
    }

    /// Every word of `ITEM_WORDS` begins an item the parser knows (so a
    /// missing `}` before it is named as such), and a word that is not one
    /// is "an item" expected.
    #[test]
    fn every_item_word_is_an_item() {
        let not_an_item = |word: &str| match parse(&format!("model m\n{word}")) {
            Ok(_) => false,
            Err(diags) => diags.iter().any(|d| d.message.contains("an item (")),
        };
        for word in ITEM_WORDS {
            assert!(!not_an_item(word), "`{word}` is dispatched as an item");
        }
        assert!(not_an_item("bodies"));
    }

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(value("2*3+4"), 10.0);
        assert_eq!(value("2+3*4"), 14.0);
        assert_eq!(value("10-4-3"), 3.0);
        assert_eq!(value("12/2/3"), 2.0);
        assert_eq!(value("-x^2"), -9.0);
        assert_eq!(value("(-x)^2"), 9.0);
        assert_eq!(value("x^-1"), 1.0 / 3.0);
        assert_eq!(value("2*-x"), -6.0);
        assert_eq!(value("--x"), 3.0);
        assert_eq!(value("1e-3*1000"), 1.0);
        assert_eq!(value("sqrt(x*x + 16)"), 5.0);
        assert!((value("pi/2 - x") - (std::f64::consts::FRAC_PI_2 - 3.0)).abs() < 1e-15);
        assert!((value("sin(x)^2 + cos(x)^2") - 1.0).abs() < 1e-15);
    }

    #[test]
    fn default_speed_names() {
        assert_eq!(default_speed("q1"), "u1");
        assert_eq!(default_speed("q12"), "u12");
        assert_eq!(default_speed("q"), "u_q");
        assert_eq!(default_speed("theta"), "u_theta");
        assert_eq!(default_speed("qa"), "u_qa");
    }
}
