//! A self-contained HTML report: sections with figures and captions, and tables.
//!
//! The page has no scripts, no external style sheets and no network
//! references: figures are relative links to PNG/SVG files written next to
//! `index.html`, and the favicon is an empty `data:` URL so that a browser
//! opening the page from `file://` requests nothing that could fail.
//! [`Report::write`] writes the page atomically ([`crate::io::write_atomic`]).

use std::fmt::Write as _;
use std::path::Path;

use crate::io::{self, IoError};

/// A table: a caption, a header row and data rows (all plain text, escaped on output).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Caption above the table.
    pub caption: String,
    /// Column headings.
    pub header: Vec<String>,
    /// Data rows (each as long as the header).
    pub rows: Vec<Vec<String>>,
}

/// One figure of the report: a heading, a caption and one or more images.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FigureSection {
    /// HTML id of the section (an anchor for the table of contents).
    pub id: String,
    /// Heading.
    pub title: String,
    /// Caption (plain text, escaped on output).
    pub caption: String,
    /// Image stems relative to the page: `stem.png` is shown, `stem.svg` linked.
    pub stems: Vec<String>,
}

/// A report page.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Report {
    /// Page title and top heading.
    pub title: String,
    /// Introductory paragraphs.
    pub intro: Vec<String>,
    /// Highlighted notes (e.g. "reduced configuration").
    pub notes: Vec<String>,
    /// Tables, shown before the figures.
    pub tables: Vec<Table>,
    /// Figure sections, in order.
    pub figures: Vec<FigureSection>,
}

/// Escapes `&`, `<`, `>`, `"` and `'` for HTML text and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1240px;margin:1em auto;padding:0 1em;color:#222}\
h1{font-size:1.6em}h2{font-size:1.25em;margin-top:1.6em;border-bottom:1px solid #ccc}\
.note{background:#fff4d6;border-left:4px solid #e0a800;padding:.5em 1em;margin:.6em 0}\
table{border-collapse:collapse;margin:.6em 0 1.2em 0}caption{text-align:left;font-weight:bold;padding:.3em 0}\
td,th{border:1px solid #bbb;padding:.25em .6em;text-align:left;vertical-align:top}th{background:#eee}\
figure{margin:0 0 1em 0}img{max-width:100%;height:auto;border:1px solid #ddd}\
figcaption{margin:.3em 0 .8em 0}nav li{margin:.1em 0}";

impl Report {
    /// The page as an HTML5 string.
    pub fn render(&self) -> String {
        let mut h = String::new();
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <link rel=\"icon\" href=\"data:,\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
            escape(&self.title),
            escape(&self.title)
        );
        for p in &self.intro {
            let _ = writeln!(h, "<p>{}</p>", escape(p));
        }
        for n in &self.notes {
            let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(n));
        }
        if !self.figures.is_empty() {
            h.push_str("<nav><h2>Figures</h2><ul>\n");
            for f in &self.figures {
                let _ = writeln!(
                    h,
                    "<li><a href=\"#{}\">{}</a></li>",
                    escape(&f.id),
                    escape(&f.title)
                );
            }
            h.push_str("</ul></nav>\n");
        }
        for t in &self.tables {
            h.push_str("<table>\n");
            let _ = writeln!(h, "<caption>{}</caption>", escape(&t.caption));
            h.push_str("<tr>");
            for c in &t.header {
                let _ = write!(h, "<th>{}</th>", escape(c));
            }
            h.push_str("</tr>\n");
            for r in &t.rows {
                h.push_str("<tr>");
                for c in r {
                    let _ = write!(h, "<td>{}</td>", escape(c));
                }
                h.push_str("</tr>\n");
            }
            h.push_str("</table>\n");
        }
        for f in &self.figures {
            let _ = writeln!(
                h,
                "<section id=\"{}\">\n<h2>{}</h2>",
                escape(&f.id),
                escape(&f.title)
            );
            for s in &f.stems {
                let _ = writeln!(
                    h,
                    "<figure><img src=\"{0}.png\" alt=\"{1}\"><figcaption><a href=\"{0}.svg\">SVG</a></figcaption></figure>",
                    escape(s),
                    escape(&f.title)
                );
            }
            let _ = writeln!(h, "<p>{}</p>\n</section>", escape(&f.caption));
        }
        h.push_str("</body>\n</html>\n");
        h
    }

    /// Writes the page to `path` atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), IoError> {
        io::write_atomic(path, self.render().as_bytes())
    }
}

/// The values of every `src="…"` and `href="…"` attribute of `html`, in order
/// (for checking that a page references only files that exist).
pub fn referenced_urls(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            let after = &rest[i + attr.len()..];
            match after.find('"') {
                Some(j) => {
                    out.push(after[..j].to_string());
                    rest = &after[j..];
                }
                None => break,
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_text_and_lists_references() {
        let r = Report {
            title: "a <b> & c".into(),
            intro: vec!["x \"y\"".into()],
            notes: vec![],
            tables: vec![Table {
                caption: "t".into(),
                header: vec!["h1".into()],
                rows: vec![vec!["<td>".into()]],
            }],
            figures: vec![FigureSection {
                id: "fig1".into(),
                title: "Fig 1".into(),
                caption: "c".into(),
                stems: vec!["fig01_tiling".into()],
            }],
        };
        let h = r.render();
        assert!(h.contains("<title>a &lt;b&gt; &amp; c</title>"));
        assert!(h.contains("<td>&lt;td&gt;</td>"));
        assert!(!h.contains("<script"));
        let refs = referenced_urls(&h);
        assert_eq!(
            refs,
            ["fig01_tiling.png", "data:,", "#fig1", "fig01_tiling.svg"]
        );
    }
}
