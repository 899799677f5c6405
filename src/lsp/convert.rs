//! opq's [`Diagnostic`](crate::diag::Diagnostic) to LSP's: the same values the terminal
//! shows, placed in UTF-16 positions.

use super::position::LineIndex;
use crate::diag::{self, Code, Severity};
use lsp_types::{
    DiagnosticRelatedInformation, DiagnosticSeverity, DiagnosticTag, Location, NumberOrString, Position, Range, Uri,
};

/// Converts one diagnostic. Diagnostics with no place in the file go on the first line.
/// Control characters from the source are escaped (`\u{1b}`), as on the terminal.
pub fn diagnostic(d: &diag::Diagnostic, uri: &Uri, text: &str, lines: &LineIndex) -> lsp_types::Diagnostic {
    let range = match &d.primary {
        Some((span, _)) => lines.range(text, *span),
        None => Range::new(Position::new(0, 0), Position::new(0, 0)),
    };
    let mut message = d.message.clone();
    if let Some((_, label)) = &d.primary {
        // The label says what is wrong right here; skip it when the message says it already.
        if !label.is_empty() && !message.to_lowercase().contains(&label.to_lowercase()) {
            message.push_str(&format!("\n{label}"));
        }
    }
    if let Some(help) = &d.help {
        message.push_str(&format!("\nhelp: {help}"));
    }
    let message = diag::escape_controls(&message).into_owned();
    let related: Vec<DiagnosticRelatedInformation> = d
        .secondary
        .iter()
        .map(|(span, label)| DiagnosticRelatedInformation {
            location: Location { uri: uri.clone(), range: lines.range(text, *span) },
            message: diag::escape_controls(label).into_owned(),
        })
        .collect();
    let unnecessary = matches!(
        d.code,
        Code::Unreachable | Code::UnusedLabel | Code::UnusedRegion | Code::UnusedSensor | Code::TrivialThreshold
    );
    lsp_types::Diagnostic {
        range,
        severity: Some(match d.severity {
            Severity::Error => DiagnosticSeverity::ERROR,
            Severity::Warning => DiagnosticSeverity::WARNING,
        }),
        code: Some(NumberOrString::String(d.code.as_str().to_string())),
        code_description: None,
        source: Some("opq".to_string()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        tags: unnecessary.then(|| vec![DiagnosticTag::UNNECESSARY]),
        data: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::{Diagnostic, Span};

    #[test]
    fn every_part_of_a_diagnostic_is_carried_over() {
        let text = "// é😀\nstates a a\n";
        let lines = LineIndex::new(text);
        let uri: Uri = "file:///tmp/x.opq".parse().unwrap();
        let second = text.rfind('a').unwrap();
        let first = second - 2;
        let d = Diagnostic::error(Code::DuplicateName, "state `a` is declared twice")
            .at(Span::new(second, second + 1), "declared again here")
            .also(Span::new(first, first + 1), "first declared here")
            .help("each state needs a distinct name");
        let l = diagnostic(&d, &uri, text, &lines);
        assert_eq!(l.range, Range::new(Position::new(1, 9), Position::new(1, 10)));
        assert_eq!(l.severity, Some(DiagnosticSeverity::ERROR));
        assert_eq!(l.code, Some(NumberOrString::String("opq::duplicate-name".into())));
        assert_eq!(l.source.as_deref(), Some("opq"));
        assert_eq!(
            l.message,
            "state `a` is declared twice\ndeclared again here\nhelp: each state needs a distinct name"
        );
        let rel = l.related_information.unwrap();
        assert_eq!(rel[0].location.range.start, Position::new(1, 7));
        assert_eq!(rel[0].message, "first declared here");
        let w = Diagnostic::warning(Code::Objective, "no objective");
        let l = diagnostic(&w, &uri, text, &lines);
        assert_eq!(l.range.start, Position::new(0, 0));
        assert_eq!(l.severity, Some(DiagnosticSeverity::WARNING));
        assert!(l.related_information.is_none());
    }

    #[test]
    fn control_characters_are_escaped() {
        let text = "scenario \u{1b}]0;x\u{7}\n";
        let lines = LineIndex::new(text);
        let uri: Uri = "file:///tmp/x.opq".parse().unwrap();
        let d = Diagnostic::error(Code::Syntax, "found `\u{1b}]0;x\u{7}`")
            .at(Span::new(9, 10), "bad \u{1b}")
            .also(Span::new(0, 1), "\u{9b}");
        let l = diagnostic(&d, &uri, text, &lines);
        assert_eq!(l.message, "found `\\u{1b}]0;x\\u{7}`\nbad \\u{1b}");
        assert_eq!(l.related_information.unwrap()[0].message, "\\u{9b}");
    }
}
