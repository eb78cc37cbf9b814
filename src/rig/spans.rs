//! Byte spans of a rig file → `file line N: field: reason` errors (issue 4 item 9). The field of
//! a TOML parser error is read off the text: the `[table]` in force at that line and the key on
//! it.

use crate::rig::file::RigError;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// A rig file's name and text, for errors and relative paths.
pub(crate) struct Source<'a> {
    path: &'a Path,
    text: &'a str,
}

impl<'a> Source<'a> {
    /// The file at `path` with `text`.
    pub(crate) fn new(path: &'a Path, text: &'a str) -> Self {
        Self { path, text }
    }

    /// 1-based line of byte offset `at`.
    fn line_of(&self, at: usize) -> usize {
        let at = at.min(self.text.len());
        self.text.as_bytes()[..at]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    }

    /// An error at `span` about `field`.
    pub(crate) fn error(&self, span: Range<usize>, field: &str, reason: String) -> RigError {
        RigError::Field {
            file: self.path.display().to_string(),
            line: self.line_of(span.start),
            field: field.to_string(),
            reason,
        }
    }

    /// A TOML syntax or shape error, at its span (line 1 when it has none).
    pub(crate) fn toml_error(&self, e: &toml::de::Error) -> RigError {
        let line = e.span().map_or(1, |s| self.line_of(s.start));
        RigError::Field {
            file: self.path.display().to_string(),
            line,
            field: self.field_at(line),
            reason: e.message().trim().to_string(),
        }
    }

    /// The dotted field on 1-based `line`: the table header in force there and the key on the
    /// line, if any ("(top level)" outside every table).
    fn field_at(&self, line: usize) -> String {
        let mut table = String::new();
        let mut key = None;
        for (n, text) in self.text.lines().enumerate().take(line) {
            let text = text.split('#').next().unwrap_or("").trim();
            key = None;
            if let Some(header) = text.strip_prefix('[') {
                table = header
                    .trim_matches(|c| c == '[' || c == ']' || c == ' ')
                    .to_string();
            } else if let Some((k, _)) = text.split_once('=') {
                key = (n + 1 == line).then(|| k.trim().to_string());
            }
        }
        match (table.is_empty(), key) {
            (true, None) => "(top level)".into(),
            (true, Some(k)) => k,
            (false, None) => table,
            (false, Some(k)) => format!("{table}.{k}"),
        }
    }

    /// `p` as given when absolute, else relative to the rig file's folder.
    pub(crate) fn resolve(&self, p: &str) -> PathBuf {
        let p = Path::new(p);
        match self.path.parent() {
            Some(dir) if p.is_relative() => dir.join(p),
            _ => p.to_path_buf(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_is_the_table_and_key_on_the_line() {
        let text = "a = 1\n[stage]\ndriver = \"x\" # c\n\n[stage.x]\nmin_um = 1\n";
        let s = Source::new(Path::new("r.toml"), text);
        assert_eq!(s.field_at(1), "a");
        assert_eq!(s.field_at(2), "stage");
        assert_eq!(s.field_at(3), "stage.driver");
        assert_eq!(s.field_at(4), "stage");
        assert_eq!(s.field_at(6), "stage.x.min_um");
        assert_eq!(s.line_of(text.find("min_um").unwrap()), 6);
        assert_eq!(s.resolve("f"), PathBuf::from("f"));
        let s = Source::new(Path::new("layouts/r.toml"), text);
        assert_eq!(s.resolve("../a"), PathBuf::from("layouts/../a"));
        assert_eq!(s.resolve("/a"), PathBuf::from("/a"));
    }
}
