//! Errors reported to the model author: `file:line:col: error: message` plus
//! the offending source line with a caret under the column, like rustc.

use crate::ast::Span;
use std::fmt;

/// One problem found in a model file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// Where it is; `None` for problems with the file as a whole (IO).
    pub span: Option<Span>,
    /// What was found and what was expected.
    pub message: String,
    /// The source line `span` points into (without its newline), if known.
    pub source_line: Option<String>,
}

/// Everything wrong with a model file: the first problem (in file order) and
/// any others found alongside it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelError {
    /// The file name used in messages.
    pub file: String,
    pub first: Diagnostic,
    pub others: Vec<Diagnostic>,
}

/// A located message before it is attached to a file (internal).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Diag {
    pub span: Span,
    pub message: String,
}

impl Diag {
    pub(crate) fn new(span: Span, message: impl Into<String>) -> Diag {
        Diag {
            span,
            message: message.into(),
        }
    }
}

impl ModelError {
    /// Builds an error from located messages, sorted into file order. An
    /// empty list cannot happen in practice; it still yields an error.
    pub(crate) fn from_diags(file: &str, source: &str, mut diags: Vec<Diag>) -> ModelError {
        diags.sort_by_key(|d| (d.span.line, d.span.col));
        diags.dedup();
        let mut all = diags.into_iter().map(|d| Diagnostic {
            span: Some(d.span),
            source_line: source_line(source, d.span.line),
            message: d.message,
        });
        let first = all.next().unwrap_or_else(|| Diagnostic {
            span: None,
            message: "invalid model (no details available)".to_string(),
            source_line: None,
        });
        ModelError {
            file: file.to_string(),
            first,
            others: all.collect(),
        }
    }

    /// An error about the file as a whole, e.g. that it cannot be read.
    pub fn whole_file(file: &str, message: impl Into<String>) -> ModelError {
        ModelError {
            file: file.to_string(),
            first: Diagnostic {
                span: None,
                message: message.into(),
                source_line: None,
            },
            others: Vec::new(),
        }
    }

    /// The first problem's message, without location.
    pub fn message(&self) -> &str {
        &self.first.message
    }

    /// The first problem's location.
    pub fn span(&self) -> Option<Span> {
        self.first.span
    }

    /// All problems, first one first.
    pub fn diagnostics(&self) -> impl Iterator<Item = &Diagnostic> {
        std::iter::once(&self.first).chain(self.others.iter())
    }

    /// The first problem as one line: `file:line:col: error: message`.
    pub fn headline(&self) -> String {
        headline(&self.file, &self.first)
    }
}

fn headline(file: &str, d: &Diagnostic) -> String {
    match d.span {
        Some(s) => format!("{file}:{}:{}: error: {}", s.line, s.col, d.message),
        None => format!("{file}: error: {}", d.message),
    }
}

/// Line `line` (1-based) of `source`, if it exists.
fn source_line(source: &str, line: usize) -> Option<String> {
    let text = source.lines().nth(line.checked_sub(1)?)?;
    Some(text.to_string())
}

/// The excerpt under a headline: gutter, source line, caret under the column.
/// Tabs before the column are kept so the caret lines up.
fn excerpt(d: &Diagnostic) -> Option<String> {
    let span = d.span?;
    let text = d.source_line.as_ref()?;
    let gutter = span.line.to_string();
    let pad = " ".repeat(gutter.len());
    let under: String = text
        .chars()
        .take(span.col.saturating_sub(1))
        .map(|c| if c == '\t' { '\t' } else { ' ' })
        .collect();
    Some(format!(
        "{pad} |\n{gutter} | {text}\n{pad} | {under}^",
        text = text.trim_end()
    ))
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics().enumerate() {
            if i > 0 {
                writeln!(f)?;
                writeln!(f)?;
            }
            write!(f, "{}", headline(&self.file, d))?;
            if let Some(x) = excerpt(d) {
                write!(f, "\n{x}")?;
            }
        }
        let n = 1 + self.others.len();
        if n > 1 {
            write!(f, "\n\n{n} errors in {}", self.file)?;
        }
        Ok(())
    }
}

impl std::error::Error for ModelError {}
