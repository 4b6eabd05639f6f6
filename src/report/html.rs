//! A minimal HTML page builder: inline CSS, a navigation bar, headings, paragraphs, tables
//! and figures (inline SVG with a link to the PNG beside the page).

use super::Stamp;
use crate::check::Row;

const CSS: &str = "body{font-family:DejaVu Sans,Verdana,sans-serif;max-width:1100px;margin:1.5em auto;padding:0 1em;color:#222}\
nav a{margin-right:1.2em}header{border-bottom:1px solid #ccc;margin-bottom:1em}\
.stamp{color:#666;font-size:0.85em}table{border-collapse:collapse;margin:0.8em 0;font-size:0.85em;display:block;max-width:100%;overflow-x:auto}details summary{cursor:pointer;margin:0.4em 0}\
td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}th{background:#f3f3f3}td:first-child,td:nth-child(2){text-align:left}\
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}figure{margin:1em 0}\
figure svg{max-width:100%;height:auto}figcaption{color:#555;font-size:0.9em}code{background:#f5f5f5;padding:0 3px}";

/// Escapes text for HTML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

pub struct Page {
    body: String,
}

impl Page {
    pub fn new(title: &str, stamp: &Stamp, nav: &[(&str, &str)]) -> Page {
        let links: String = nav.iter().map(|(href, name)| format!("<a href=\"{href}\">{}</a>", esc(name))).collect();
        let body = format!(
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{t}</title><style>{CSS}</style></head><body>\n\
<header><nav>{links}</nav><h1>{t}</h1><p class=stamp>Made {} · revision {} · {}</p></header>\n",
            esc(&stamp.date),
            esc(&stamp.revision),
            esc(&stamp.machine),
            t = esc(title)
        );
        Page { body }
    }

    pub fn heading(&mut self, text: &str) {
        self.body.push_str(&format!("<h2>{}</h2>\n", esc(text)));
    }

    /// A paragraph of trusted HTML (callers escape any data they insert).
    pub fn para(&mut self, html: &str) {
        self.body.push_str(&format!("<p>{html}</p>\n"));
    }

    /// Trusted HTML as it is (a `<details>` around a long table, say).
    pub fn raw(&mut self, html: &str) {
        self.body.push_str(html);
    }

    /// A bulleted list of trusted HTML items.
    pub fn list(&mut self, items: &[String]) {
        self.body.push_str("<ul>");
        for i in items {
            self.body.push_str(&format!("<li>{i}</li>"));
        }
        self.body.push_str(
            "</ul>
",
        );
    }

    /// A table of trusted HTML cells.
    pub fn table(&mut self, header: &[&str], rows: &[Vec<String>]) {
        self.body.push_str("<table><tr>");
        for h in header {
            self.body.push_str(&format!("<th>{}</th>", esc(h)));
        }
        self.body.push_str("</tr>\n");
        for r in rows {
            self.body.push_str("<tr>");
            for c in r {
                self.body.push_str(&format!("<td>{c}</td>"));
            }
            self.body.push_str("</tr>\n");
        }
        self.body.push_str("</table>\n");
    }

    pub fn check_table(&mut self, rows: &[&Row]) {
        let cells: Vec<Vec<String>> = rows
            .iter()
            .map(|r| {
                vec![
                    esc(&r.case),
                    esc(&r.quantity),
                    format!("{:.6e}", r.value),
                    esc(&r.cells()[0]),
                    esc(&r.cells()[1]),
                    format!("<span title=\"{}\">{}</span>", esc(&r.why), esc(&r.cells()[2])),
                    esc(&r.unit),
                    esc(&r.source.to_string()),
                    if r.pass { "<span class=pass>pass</span>".into() } else { "<span class=fail>FAIL</span>".into() },
                ]
            })
            .collect();
        self.table(
            &["case", "quantity", "value", "reference", "error", "tolerance", "unit", "reference from", "verdict"],
            &cells,
        );
    }

    /// An inline SVG figure with a caption and a link to its PNG.
    pub fn figure(&mut self, svg: &str, png: &str, caption: &str) {
        let svg = svg.trim_start_matches(|c| c != '<');
        let svg = svg.strip_prefix("<?xml version=\"1.0\" encoding=\"UTF-8\"?>").unwrap_or(svg);
        self.body
            .push_str(&format!("<figure>{svg}<figcaption>{} (<a href=\"{png}\">PNG</a>)</figcaption></figure>\n", esc(caption)));
    }

    pub fn finish(mut self) -> String {
        self.body.push_str("</body></html>\n");
        self.body
    }
}
