//! A self-contained report (HTML with inline SVG figures, and the same as Markdown) built from
//! blocks. Formats what it is given; the caller decides the content.

use super::OutputError;
use std::path::Path;

/// One piece of a report.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A heading of level 1–3.
    Heading(u8, String),
    /// A paragraph of plain text.
    Paragraph(String),
    /// A table: header and rows of cells.
    Table(Vec<String>, Vec<Vec<String>>),
    /// A figure: the SVG file (relative to the report's directory) and a caption.
    Figure(String, String),
    /// Links to files (relative paths) with labels.
    Links(Vec<(String, String)>),
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Renders the blocks as one HTML page; figures are read from `dir` and inlined, so the page
/// needs no other file and no network. A figure whose file is missing is shown as an error box
/// (`class="figure-missing"`), which the browser check looks for.
pub fn to_html(title: &str, blocks: &[Block], dir: &Path) -> String {
    let mut body = String::new();
    let mut figures = 0;
    for b in blocks {
        match b {
            Block::Heading(level, text) => {
                body.push_str(&format!("<h{level}>{}</h{level}>\n", escape(text)))
            }
            Block::Paragraph(text) => body.push_str(&format!("<p>{}</p>\n", escape(text))),
            Block::Table(header, rows) => {
                body.push_str("<table>\n<tr>");
                for h in header {
                    body.push_str(&format!("<th>{}</th>", escape(h)));
                }
                body.push_str("</tr>\n");
                for r in rows {
                    body.push_str("<tr>");
                    for c in r {
                        body.push_str(&format!("<td>{}</td>", escape(c)));
                    }
                    body.push_str("</tr>\n");
                }
                body.push_str("</table>\n");
            }
            Block::Figure(path, caption) => {
                figures += 1;
                match std::fs::read_to_string(dir.join(path)) {
                    Ok(svg) => {
                        let start = svg.find("<svg").unwrap_or(0);
                        body.push_str(&format!(
                            "<figure class=\"figure\">{}<figcaption>{}</figcaption></figure>\n",
                            &svg[start..],
                            escape(caption)
                        ));
                    }
                    Err(_) => body.push_str(&format!(
                        "<figure class=\"figure-missing\"><p>missing figure: {}</p><figcaption>{}</figcaption></figure>\n",
                        escape(path),
                        escape(caption)
                    )),
                }
            }
            Block::Links(links) => {
                body.push_str("<ul>\n");
                for (label, path) in links {
                    body.push_str(&format!(
                        "<li><a href=\"{}\">{}</a></li>\n",
                        escape(path),
                        escape(label)
                    ));
                }
                body.push_str("</ul>\n");
            }
        }
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{t}</title>\n<style>\n\
body {{ font-family: sans-serif; max-width: 1250px; margin: 2em auto; padding: 0 1em; color: #222; }}\n\
table {{ border-collapse: collapse; margin: 1em 0; }}\n\
th, td {{ border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }}\n\
th:first-child, td:first-child {{ text-align: left; }}\n\
figure {{ margin: 1.5em 0; }} figure svg {{ max-width: 100%; height: auto; }}\n\
figcaption {{ font-style: italic; }}\n.figure-missing {{ border: 2px solid #c00; padding: 1em; }}\n\
</style>\n</head>\n<body data-figures=\"{figures}\">\n<h1>{t}</h1>\n{body}</body>\n</html>\n",
        t = escape(title)
    )
}

/// Renders the blocks as Markdown; figures are linked, not inlined.
pub fn to_markdown(title: &str, blocks: &[Block]) -> String {
    let mut out = format!("# {title}\n\n");
    for b in blocks {
        match b {
            Block::Heading(level, text) => {
                out.push_str(&format!("{} {text}\n\n", "#".repeat(*level as usize + 1)))
            }
            Block::Paragraph(text) => out.push_str(&format!("{text}\n\n")),
            Block::Table(header, rows) => {
                out.push_str(&format!(
                    "| {} |\n|{}\n",
                    header.join(" | "),
                    "---|".repeat(header.len())
                ));
                for r in rows {
                    out.push_str(&format!("| {} |\n", r.join(" | ")));
                }
                out.push('\n');
            }
            Block::Figure(path, caption) => {
                out.push_str(&format!("![{caption}]({path})\n\n*{caption}*\n\n"))
            }
            Block::Links(links) => {
                for (label, path) in links {
                    out.push_str(&format!("- [{label}]({path})\n"));
                }
                out.push('\n');
            }
        }
    }
    out
}

/// Writes `index.html` and `index.md` into `dir`.
pub fn write(dir: &Path, title: &str, blocks: &[Block]) -> Result<(), OutputError> {
    // Figure paths are relative to `dir` (`../simulate/…`), which must exist to resolve them.
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    super::write_atomic(
        &dir.join("index.html"),
        to_html(title, blocks, dir).as_bytes(),
    )?;
    super::write_atomic(&dir.join("index.md"), to_markdown(title, blocks).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_inlines_svg_escapes_text_and_marks_missing_figures() {
        let dir = std::env::temp_dir().join(format!("rocs-report-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("a.svg"),
            "<?xml version=\"1.0\"?>\n<svg width=\"10\"><rect/></svg>",
        )
        .unwrap();
        let blocks = vec![
            Block::Paragraph("σ < 5 N & rising".into()),
            Block::Figure("a.svg".into(), "A".into()),
            Block::Figure("b.svg".into(), "B".into()),
        ];
        let html = to_html("T", &blocks, &dir);
        assert!(html.contains("σ &lt; 5 N &amp; rising"));
        assert!(html.contains("<svg width=\"10\"><rect/></svg>") && !html.contains("<?xml"));
        assert!(html.contains("figure-missing") && html.contains("data-figures=\"2\""));
        assert!(!html.contains("http"), "no network resources");
        let md = to_markdown("T", &blocks);
        assert!(md.contains("![A](a.svg)"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
