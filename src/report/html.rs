//! The page: a fixed skeleton, the inline stylesheet and script (`report.css`, `report.js`) and
//! the data as one JSON block. Nothing is fetched when the page opens.

use super::model::ReportData;

const CSS: &str = include_str!("report.css");
const JS: &str = include_str!("report.js");

/// Text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// JSON that is safe inside `<script>`: every `<` (only possible inside JSON strings) becomes
/// `\u003c`, so no `</script>` or `<!--` can end or change the block.
pub fn script_json(data: &ReportData) -> String {
    serde_json::to_string(data)
        .expect("report data serialises")
        .replace('<', "\\u003c")
}

/// The whole page.
pub fn page(data: &ReportData) -> String {
    let title = escape(&format!("riskroute — {}", data.name));
    let json = script_json(data);
    let mut s = String::with_capacity(json.len() + CSS.len() + JS.len() + 4096);
    s.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    s.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    // No network: forbid every fetch but the page's own inline parts and data: images.
    s.push_str("<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data: blob:; style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\n");
    s.push_str(&format!(
        "<title>{title}</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n"
    ));
    s.push_str(&format!(
        r#"<header><h1>{title}</h1><p id="subtitle"></p><div id="safety"></div></header>
<main>
<section id="map-panel"><div id="map"></div><div id="legend"></div></section>
<aside id="side">
<div id="layers"></div>
<div id="info"><p class="hint">Hover or click a waypoint, or hover the map.</p></div>
<table id="summary"></table>
</aside>
<section id="profile-panel"><h2>Altitude profile along the flight</h2><div id="profile"></div></section>
<section id="items-panel"><h2>Mission items</h2><table id="items"></table></section>
</main>
<noscript><p>This report draws itself with JavaScript; the data is in the block below.</p></noscript>
"#
    ));
    s.push_str("<script type=\"application/json\" id=\"report-data\">");
    s.push_str(&json);
    s.push_str("</script>\n<script>\n");
    s.push_str(JS);
    s.push_str("</script>\n</body>\n</html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping() {
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
        // A name that tries to close the data block stays inside the JSON string.
        let v = serde_json::json!({"name": "</script><!--"});
        let s = serde_json::to_string(&v).unwrap().replace('<', "\\u003c");
        assert!(!s.contains("</") && !s.contains("<!"));
        let back: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(back["name"], "</script><!--");
    }
}
